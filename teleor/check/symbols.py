"""Names: what each name in a program is, and every use of a name checked against it.

One pass collects the declarations and definitions (relations, functions, QuLog actions,
TeleoR procedures, percepts, robot actions, types, globals); a second walks every use:
calls in conditions must be relations, items of a rule's right-hand side procedures or
robot actions, calls after ``++`` and in action rules QuLog actions.  Unknown names and
wrong arities are errors naming what does exist; duplicate declarations and undeclared or
undefined procedures are errors; singleton variables are warnings.  The results are
diagnostics only: the AST is not touched.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Iterable, assert_never, cast

from teleor import diagnostics as d
from teleor.check.parts import term_parts
from teleor.diagnostics import Diagnostic, Span
from teleor.lang import ast as A
from teleor.model import BUILTIN_TYPE_NAMES, BUILTINS, Key, condition_atoms, key_of
from teleor.model.lattice import builtin_types
from teleor.model.registry import UNSUPPORTED
from teleor.model import NUMERIC_FUNCTIONS as MODEL_NUMERIC_FUNCTIONS

__all__ = ["BUILTIN_ACTIONS", "BUILTIN_FUNCTIONS", "BUILTIN_RELATIONS", "BUILTIN_TYPES",
           "HOOKS", "NUMERIC_FUNCTIONS", "Symbols", "check_names", "check_unused", "collect",
           "key_of"]

BUILTIN_RELATIONS: frozenset[Key] = BUILTINS.relations
"""Built-in relations (the model's registry)."""
NUMERIC_FUNCTIONS: frozenset[Key] = MODEL_NUMERIC_FUNCTIONS
"""Built-in functions from numbers to numbers (the others have declared signatures)."""
BUILTIN_FUNCTIONS: frozenset[Key] = BUILTINS.functions
BUILTIN_ACTIONS: frozenset[Key] = BUILTINS.actions
BUILTIN_TYPES = BUILTIN_TYPE_NAMES
STREAM_READS = frozenset({"get_line", "read_term", "read_op_term", "peek"})
"""The stream actions that read (from ``stdin`` by default)."""


@dataclass
class Symbols:
    relations: dict[Key, Span] = field(default_factory=dict)   # defined or declared
    functions: dict[Key, Span] = field(default_factory=dict)
    actions: dict[Key, Span] = field(default_factory=dict)     # QuLog action rules
    procedures: dict[Key, Span] = field(default_factory=dict)  # defined
    proc_decls: dict[Key, Span] = field(default_factory=dict)
    robot: dict[Key, Span] = field(default_factory=dict)       # durative / discrete
    types: set[str] = field(default_factory=set)

    def names(self, table: dict[Key, Span], name: str) -> list[int]:
        return sorted(k[1] for k in table if k[0] == name)


def collect(prog: A.Program, file: str) -> tuple[Symbols, list[Diagnostic]]:
    sym = Symbols()
    diags: list[Diagnostic] = []
    seen_decl: dict[tuple[str, Key], Span] = {}
    for it in prog.items:
        if isinstance(it, A.TypeDef):
            sym.types.add(it.name)
        elif isinstance(it, A.GlobalDecl):
            # a global reads as a dynamic relation with one fact: `count(C)`
            sym.relations.setdefault((it.name, 1), it.span)
    for it in prog.items:
        match it:
            case A.Decl() if it.params is not None:
                _declare(it, it.params, sym, seen_decl, diags, file)
            case A.RelRule():
                sym.relations.setdefault(key_of(it.head), it.span)
            case A.FunRule():
                sym.functions.setdefault(key_of(it.head), it.span)
            case A.ActRule():
                sym.actions.setdefault(key_of(it.head), it.span)
            case A.Procedure():
                key = key_of(it.head)
                if key in sym.procedures:
                    diags.append(Diagnostic.error(
                        d.DUPLICATE_DECLARATION, it.head.span,
                        f"procedure `{key[0]}/{key[1]}` is defined twice (first at "
                        f"{sym.procedures[key]})", file))
                sym.procedures.setdefault(key, it.head.span)
            case A.Decl() | A.TypeDef() | A.GlobalDecl() | A.Directive() | A.Consult():
                pass                  # (a declaration without parameters: a type's own)
            case _:
                assert_never(it)
    return sym, diags


def _declare(it: A.Decl, params: tuple[A.ArgType, ...], sym: Symbols,
             seen_decl: dict[tuple[str, Key], Span], diags: list[Diagnostic],
             file: str) -> None:
    key = (it.name, len(params))
    group = {"percept": "rel", "dyn": "rel", "rel": "rel", "tel": "tel",
             "tel_start": "tel", "tel_atomic": "tel"}.get(it.kind, it.kind)
    if (group, key) in seen_decl:
        diags.append(Diagnostic.error(
            d.DUPLICATE_DECLARATION, it.span,
            f"`{it.name}/{key[1]}` is declared twice (first at "
            f"{seen_decl[(group, key)]})", file))
    seen_decl.setdefault((group, key), it.span)
    if it.kind in ("percept", "dyn", "rel"):
        sym.relations.setdefault(key, it.span)
    elif it.kind == "fun":
        sym.functions.setdefault(key, it.span)
    elif it.kind == "act":
        sym.actions.setdefault(key, it.span)
    elif it.kind in ("durative", "discrete"):
        sym.robot.setdefault(key, it.span)
    else:
        sym.proc_decls.setdefault(key, it.span)
    for p in params:
        diags.extend(_check_type(p.type, sym, file))
    if it.result is not None:
        diags.extend(_check_type(it.result, sym, file))


def _check_type(t: A.TypeExpr, sym: Symbols, file: str) -> list[Diagnostic]:
    out = []
    stack: list[A.TypeExpr] = [t]
    while stack:
        x = stack.pop()
        match x:
            case A.TypeName():
                if x.name not in BUILTIN_TYPES and x.name not in sym.types \
                        and x.name not in builtin_types().defs:
                    out.append(Diagnostic.error(d.UNDEFINED_TYPE, x.span,
                                                f"type `{x.name}` is not defined", file))
            case A.TypeApp():
                stack.extend(x.args)
            case A.TupleType():
                stack.extend(x.items)
            case A.CodeType():
                stack.extend(p.type for p in x.params)
                if x.result is not None:
                    stack.append(x.result)
            case A.TypeVar() | A.TypeConst():
                pass
            case _:
                assert_never(x)
    return out


class _Uses:
    def __init__(self, sym: Symbols, file: str) -> None:
        self.sym = sym
        self.file = file
        self.diags: list[Diagnostic] = []

    def unknown(self, code: d.ErrorCode, what: str, node: A.Call | A.Atom,
                tables: Iterable[dict[Key, Span]],
                builtin_keys: frozenset[Key] = frozenset()) -> None:
        key = key_of(node)
        arities = sorted({a for t in tables for a in self.sym.names(t, key[0])}
                         | {k[1] for k in builtin_keys if k[0] == key[0]})
        if arities:
            took = " or ".join(str(a) for a in arities)
            msg = (f"`{key[0]}` takes {took} argument{'s' if arities != [1] else ''}, "
                   f"not {key[1]}")
            self.diags.append(Diagnostic.error(d.ARITY_MISMATCH, node.span, msg, self.file))
        else:
            self.diags.append(Diagnostic.error(code, node.span,
                                               f"{what} `{key[0]}/{key[1]}` is not defined "
                                               "or declared", self.file))

    def unsupported(self, node: A.Call | A.Atom, what: str) -> None:
        """An ``unsupported-builtin`` warning for a call of a 1.0 built-in this runtime
        does not provide (or a stream action given ``stdin``, which it cannot read)."""
        key = key_of(node)
        why = UNSUPPORTED.get(key)
        if why is None and key[0] in STREAM_READS and isinstance(node, A.Call) and \
                isinstance(node.args[-1], A.Atom) and node.args[-1].name == "stdin":
            why = UNSUPPORTED[(key[0], key[1] - 1)]
        if why is not None:
            self.diags.append(Diagnostic.warning(
                d.UNSUPPORTED_BUILTIN, node.span, f"`{key[0]}/{key[1]}` is a TeleoR 1.0 "
                f"{what} this runtime does not provide ({why}): running it raises an "
                "`unsupported` error", self.file))

    # -- conditions and terms
    def cond(self, c: A.Cond) -> None:
        for x in condition_atoms(c):
            match x:
                case A.Compare():
                    self.term(x.left)
                    self.term(x.right)
                case A.Call() | A.Atom():
                    key = key_of(x)
                    if key not in self.sym.relations and key not in BUILTIN_RELATIONS:
                        self.unknown(d.UNDEFINED_RELATION, "relation", x, [self.sym.relations],
                                     BUILTIN_RELATIONS)
                    elif key not in self.sym.relations:
                        self.unsupported(x, "relation")
                    if isinstance(x, A.Call):
                        for a in x.args:
                            self.term(a)
                case A.PatternMatch():
                    self.term(x.subject)
                    for s in x.segments:
                        self.term(s.term)
                        if s.regex is not None:
                            self.term(s.regex)
                case A.Apply():
                    self.term(x)
                case A.Var() | A.QueryAt():
                    pass              # bound to a query; another agent's condition
                case _:
                    assert_never(x)

    def term(self, e: A.Expr) -> None:
        stack = [e]
        while stack:
            x = stack.pop()
            match x:
                case A.Comprehension() | A.SetComprehension():
                    self.cond(x.cond)
                    stack.append(x.template)
                case A.Call() | A.ListExpr() | A.TupleExpr() | A.SetExpr():
                    stack.extend(term_parts(x))
                case A.BinOp():
                    stack.extend([x.left, x.right])
                case A.Neg() | A.UnOp():
                    stack.append(x.operand)
                case A.Apply():
                    stack.append(x.fn)
                    stack.extend(x.args)
                case A.Var() | A.Atom() | A.Num() | A.Str() | A.GlobalRef() | A.Handle():
                    pass
                case _:
                    assert_never(x)

    # -- actions
    def robot_or_call(self, items: tuple[A.Expr, ...]) -> None:
        for x in items:
            if isinstance(x, (A.Call, A.Atom)):
                key = key_of(x)
                if key in self.sym.procedures:
                    if len(items) > 1:
                        self.diags.append(Diagnostic.error(
                            d.BAD_ACTION, x.span, f"procedure call `{key[0]}/{key[1]}` must "
                            "be a rule's only action, not part of a tuple", self.file))
                elif key not in self.sym.robot:
                    self.unknown(d.UNDEFINED_ACTION, "robot action or procedure", x,
                                 [self.sym.robot, self.sym.procedures])
                if isinstance(x, A.Call):
                    for a in x.args:
                        self.term(a)

    def qulog_actions(self, acts: Iterable[A.Action]) -> None:
        for a in acts:
            self.qulog_action(a)

    def qulog_action(self, a: A.Action) -> None:
        match a:
            case A.Send():
                self.term(a.message)
            case A.GlobalUpdate():
                self.term(a.value)
            case A.ForallAct():
                self.cond(a.cond)
                self.qulog_actions(a.actions)
            case A.Block():
                self.qulog_actions(a.actions)
            case A.AtomicAction():
                self.qulog_action(a.action)
            case A.Repeat():
                self.qulog_action(a.action)
                if a.until is not None:
                    self.cond(a.until)
            case A.Try():
                self.qulog_action(a.action)
                for h in a.handlers:
                    self.term(cast(A.Expr, h.cond))      # an exception pattern
                    if h.test is not None:
                        self.cond(h.test)
                    self.qulog_actions(h.actions)
            case A.WaitCond() | A.QueryAct():
                self.cond(a.cond)
            case A.ReceiveOne():
                self.term(a.message)
                if a.test is not None:
                    self.cond(a.test)
            case A.Case():
                for alt in a.alts:
                    if a.kind == "receive":
                        self.term(cast(A.Expr, alt.cond))
                    else:
                        self.cond(cast(A.Cond, alt.cond))
                    if alt.test is not None:
                        self.cond(alt.test)
                    self.qulog_actions(alt.actions)
                if a.timeout is not None:
                    self.term(a.timeout)
                self.qulog_actions(a.timeout_actions)
            case A.Apply():
                self.term(a)
            case A.Str():
                self.diags.append(Diagnostic.error(
                    d.BAD_ACTION, a.span, "a string is not an action; send it with "
                    "`\"...\" to Agent`", self.file))
            case A.Call() | A.Atom():
                key = key_of(a)
                if key not in self.sym.actions and key not in BUILTIN_ACTIONS:
                    self.unknown(d.UNDEFINED_ACTION, "action", a, [self.sym.actions],
                                 BUILTIN_ACTIONS)
                elif key not in self.sym.actions:
                    self.unsupported(a, "action")
                if isinstance(a, A.Call):
                    for x in a.args:
                        self.term(x)
            case A.Var():
                pass                  # an action given as a value
            case _:
                assert_never(a)


def _singletons(node: Any, file: str, exclude: frozenset[str] = frozenset()
                ) -> list[Diagnostic]:
    counts: dict[str, list[A.Var]] = {}
    stack = [node]
    while stack:
        x = stack.pop()
        if isinstance(x, A.Var):
            if not x.name.startswith("_") and x.name not in exclude:
                counts.setdefault(x.name, []).append(x)
        elif isinstance(x, (tuple, list)):
            stack.extend(x)
        elif hasattr(x, "__dataclass_fields__"):
            for f in x.__dataclass_fields__:
                if f != "span":
                    stack.append(getattr(x, f))
    return [Diagnostic.warning(d.SINGLETON_VARIABLE, vs[0].span,
                               f"variable `{n}` occurs only once; write `_{n}` or `_` if "
                               "that is meant", file)
            for n, vs in sorted(counts.items()) if len(vs) == 1]


def _var_names(node: Any, out: set[str]) -> None:
    out.update(v.name for v in A.variables(node))


def check_names(prog: A.Program, file: str) -> list[Diagnostic]:
    sym, diags = collect(prog, file)
    uses = _Uses(sym, file)
    for it in prog.items:
        match it:
            case A.RelRule():
                for c in (it.commit, it.body):
                    if c is not None:
                        uses.cond(c)
                uses.term(it.head)
                diags.extend(_singletons(it, file))
            case A.FunRule():
                if it.guard is not None:
                    uses.cond(it.guard)
                uses.term(it.result)
                diags.extend(_singletons(it, file))
            case A.ActRule():
                if it.guard is not None:
                    uses.cond(it.guard)
                uses.qulog_actions(it.actions)
                diags.extend(_singletons(it, file))
            case A.Directive():
                uses.qulog_actions(it.actions)
            case A.Procedure():
                key = key_of(it.head)
                if key not in sym.proc_decls:
                    diags.append(Diagnostic.error(
                        d.MISSING_DECLARATION, it.head.span,
                        f"procedure `{key[0]}/{key[1]}` has no type declaration "
                        f"(e.g. `{key[0]}: (...)` or `tel {key[0]}(...)`)", file))
                for r in it.rules:
                    uses.cond(r.guard)
                    for inh in (r.while_, r.until, r.commit_while):
                        if inh is not None and inh.cond is not None:
                            uses.cond(inh.cond)
                    rhs = r.rhs
                    match rhs:
                        case A.Actions():
                            uses.robot_or_call(rhs.items)
                        case A.TimedSeq():
                            for step in rhs.steps:
                                uses.robot_or_call(step.actions)
                        case A.WaitRepeat():
                            uses.robot_or_call(rhs.actions)
                        case _:
                            assert_never(rhs)
                    uses.qulog_actions(r.aux)
                    head_vars: set[str] = set()
                    _var_names(it.head, head_vars)
                    diags.extend(_singletons(r, file, frozenset(head_vars)))
            case A.TypeDef() | A.Decl() | A.GlobalDecl() | A.Consult():
                pass                  # (collected above)
            case _:
                assert_never(it)
    for key, span in sym.proc_decls.items():
        if key not in sym.procedures:
            diags.append(Diagnostic.error(d.UNDEFINED_PROCEDURE, span,
                                          f"procedure `{key[0]}/{key[1]}` is declared but "
                                          "has no rules", file))
    diags.extend(uses.diags)
    diags.sort(key=lambda x: (x.span.line, x.span.column))
    return diags


HOOKS: frozenset[Key] = frozenset({
    ("handle_message", 2), ("handle_invalid_message", 2), ("resources_hook", 0),
    ("post_process_percepts", 2), ("overlapping_resources", 2),
    # entry points and the other system hooks of TeleoR 1.0
    ("go", 0), ("main", 0), ("qmain", 1), ("handle_template_message", 2),
    ("init_message_handler", 0), ("init_percept_handler", 0), ("handle_robotic_actions", 0),
    ("control_device", 2), ("poll_sensors", 1)})


def _calls(node: Any, out: set[Key]) -> None:
    """Every name/arity called or used as a term anywhere inside ``node``."""
    stack = [node]
    while stack:
        x = stack.pop()
        if isinstance(x, A.Call):
            out.add((x.name, len(x.args)))
            stack.extend(x.args)
        elif isinstance(x, A.Atom):
            out.add((x.name, 0))
        elif isinstance(x, (tuple, list)):
            stack.extend(x)
        elif hasattr(x, "__dataclass_fields__"):
            stack.extend(getattr(x, f) for f in x.__dataclass_fields__ if f != "span")


def check_unused(prog: A.Program, file: str) -> list[Diagnostic]:
    """Relations, functions, action rules and procedures that nothing else uses
    (warnings).  Task_start procedures, hooks and percepts count as used."""
    defined: dict[Key, tuple[str, Span]] = {}
    used: set[Key] = set()
    meta_start = False        # a task_start procedure takes a procedure call: any may be one
    for it in prog.items:
        if isinstance(it, A.Decl) and it.params is not None and it.kind == "tel_start":
            used.add((it.name, len(it.params)))
            meta_start |= any(isinstance(p.type, A.TypeName) and p.type.name in
                              ("trcall", "tel_term") for p in it.params)
    for it in prog.items:
        if isinstance(it, A.Decl) and it.params is not None:
            key = (it.name, len(it.params))
            if it.kind in ("rel", "fun", "act", "tel", "tel_atomic"):
                defined.setdefault(key, (it.kind, it.span))
        elif isinstance(it, (A.RelRule, A.FunRule, A.ActRule, A.Procedure)):
            key = key_of(it.head)
            kind = {A.RelRule: "rel", A.FunRule: "fun", A.ActRule: "act"}.get(type(it), "tel")
            defined.setdefault(key, (kind, it.head.span))
            body: set[Key] = set()
            parts: list[Any] = ([it.commit, it.body] if isinstance(it, A.RelRule) else
                                [it.guard, it.result] if isinstance(it, A.FunRule) else
                                [it.guard, it.actions] if isinstance(it, A.ActRule) else
                                [it.rules])
            _calls(parts, body)
            used |= body - {key}          # a definition does not use itself
        elif isinstance(it, A.Directive):
            _calls(it.actions, used)
    words = {"rel": "relation", "fun": "function", "act": "action", "tel": "procedure",
             "tel_atomic": "procedure"}
    # a name passed as a value (`filter(even, L)`, `R = q & R(X)`) may be called through it
    named = {k[0] for k in used if k[1] == 0}
    from teleor.lang.defaults import shorter_keys
    used |= shorter_keys(prog)      # made for `default` arguments: a call form, not a definition
    out = []
    for key, (kind, span) in sorted(defined.items(), key=lambda kv: (kv[1][1].line, kv[0])):
        if key in used or key in HOOKS or (meta_start and kind in ("tel", "tel_atomic")):
            continue
        if key[1] > 0 and key[0] in named:
            continue
        out.append(Diagnostic.warning(
            d.UNUSED_DEFINITION, span,
            f"{words[kind]} `{key[0]}/{key[1]}` is defined but nothing uses it", file))
    return out
