"""Modes: every `!` argument ground at its call, every evaluated expression ground, and
every action of a rule ground when the rule fires.

The analysis follows evaluation: conditions left to right, each binding what its modes
say it binds.  A procedure's parameters are ground (calls are ground); a relation clause
starts with its `!` head arguments; a function or action rule with all its arguments.
Percepts and dynamic beliefs bind every argument; a declared relation binds its `?`
arguments and needs its `!` arguments ground (its `??` arguments may stay unbound);
`X = T` binds one side when the other is ground; comparisons, arithmetic and function
calls need ground operands; ``not`` binds nothing.  Built-ins such as ``member(X, L)``,
``length(L, N)`` and ``type(X, T)`` bind as they do at run time.
"""

from __future__ import annotations

from typing import Any, Iterable, assert_never, cast

from teleor import diagnostics as d
from teleor.check.parts import term_parts
from teleor.check.types import expr_text
from teleor.diagnostics import Diagnostic, Span
from teleor.lang import ast as A
from teleor.model import BUILTINS, Key, Model, key_of

BUILTIN_FUNCTIONS = BUILTINS.functions
EVALUATED = (A.BinOp, A.Neg, A.GlobalRef)


def variables(e: Any) -> list[A.Var]:
    """The named variables of ``e`` (not ``_``; a comprehension's are its own)."""
    return [v for v in A.variables(e, own_scopes=True) if v.name != "_"]


_LIST_OF_ANY = A.ArgType(A.TypeApp("list", (A.TypeName("term"),), ("??",)), "!", True)


def _inner_mode(p: A.ArgType) -> str:
    """The mode of a list parameter's elements (``!list(??T)``: ``??``); the outer mode
    for any other parameter."""
    t = p.type
    if isinstance(t, A.TypeApp) and t.name == "list" and t.arg_modes:
        return t.arg_modes[0]
    return p.mode


class _Flow:
    def __init__(self, checker: "_Modes", bound: set[str], where: str) -> None:
        self.c = checker
        self.bound = set(bound)
        self.where = where

    def unbound(self, e: Any) -> list[A.Var]:
        return [v for v in variables(e) if v.name not in self.bound]

    def evaluated(self, e: A.Expr) -> None:
        """Arithmetic and function calls inside ``e`` need ground operands."""
        stack = [e]
        while stack:
            x = stack.pop()
            if isinstance(x, EVALUATED) or (isinstance(x, A.Call) and (
                    key_of(x) in BUILTIN_FUNCTIONS or key_of(x) in self.c.functions)):
                free = self.unbound(x)
                if free:
                    self.c.report(d.UNBOUND_INPUT, free[0].span,
                                  f"`{expr_text(x)}` is evaluated here, but `{free[0].name}` "
                                  f"may be unbound ({self.where})")
                continue
            match x:
                case A.Call() | A.ListExpr() | A.TupleExpr():
                    stack.extend(term_parts(x))
                case (A.Var() | A.Atom() | A.Num() | A.Str() | A.BinOp() | A.Neg()
                      | A.GlobalRef() | A.Handle() | A.Comprehension() | A.SetExpr()
                      | A.SetComprehension() | A.UnOp() | A.Apply()):
                    pass          # evaluated when the value is used (or a scope of its own)
                case _:
                    assert_never(x)

    def need(self, e: Any, why: str) -> None:
        for v in self.unbound(e):
            self.c.report(d.UNBOUND_INPUT, v.span,
                          f"`{v.name}` may be unbound here, but {why} ({self.where})")
            return

    def bind(self, e: Any) -> None:
        self.bound |= {v.name for v in variables(e)}

    def cond(self, c: A.Cond) -> None:
        match c:
            case A.Conj():
                for item in c.items:
                    self.cond(item)
            case A.Not() | A.NotExists():
                inner = _Flow(self.c, self.bound, self.where)
                inner.cond(c.cond)
            case A.Once() | A.Exists():
                self.cond(c.cond)
            case A.QueryAt():
                self.need(c.to, "`query_at` needs the agent's address")
                self.bind(c.cond)          # the other agent answers with ground bindings
            case A.PatternMatch():
                self.evaluated(c.subject)
                self.need(c.subject, "`=?` splits a ground list or string")
                for seg in c.segments:
                    if seg.regex is not None:
                        self.need(seg.regex, "a pattern's regular expression must be ground")
                    self.bind(seg.term)
                    if seg.test is not None:
                        self.cond(seg.test)
            case A.Apply():
                self.need(c.fn, "a call through a variable needs it bound to a relation")
                self.bind(c.args)
            case A.Forall():
                inner = _Flow(self.c, self.bound, self.where)
                inner.cond(c.cond)
                inner.cond(c.then)
            case A.Call() if c.name in ("not", "once") and len(c.args) == 1:
                inside = cast(A.Cond, c.args[0])      # `not(C)` written as a call
                if c.name == "not":
                    _Flow(self.c, self.bound, self.where).cond(inside)
                else:
                    self.cond(inside)
            case A.Compare():
                self.compare(c)
            case A.Call() | A.Atom():
                self.call(c)
            case A.Var():
                self.need(c, "a variable used as a condition must be bound to one")
            case _:
                assert_never(c)

    def compare(self, c: A.Compare) -> None:
        self.evaluated(c.left)
        self.evaluated(c.right)
        if c.op == "=":
            if not self.unbound(c.left):
                self.bind(c.right)
            elif not self.unbound(c.right):
                self.bind(c.left)
            # two unbound sides: they are made equal, and neither is ground yet
            return
        if c.op == "=@":
            # `X =@ T` matches X to T without binding T (1.0: `=@(?T, !T), =@(??T, ??T)`)
            if not self.unbound(c.right):
                self.bind(c.left)
            return
        if c.op == "in":
            # `X in L` generates the members of a ground L; of a list written out with
            # unbound elements it may leave X unbound (1.0: `in(??T, !list(??T))`)
            if not self.unbound(c.right):
                self.bind(c.left)
                return
            if not self.given(c.right, _LIST_OF_ANY):
                self.need(c.right, "`in` needs its right side ground, or a list of known "
                                   "length")
            return
        if c.op in ("@<", "@=<", "@>", "@>="):
            return                       # the standard order compares any terms
        self.need(c.left, f"`{c.op}` compares ground values")
        self.need(c.right, f"`{c.op}` compares ground values")

    def call(self, c: A.Call | A.Atom) -> None:
        args = c.args if isinstance(c, A.Call) else ()
        for a in args:
            self.evaluated(a)
        key = key_of(c)
        decl = self.c.decls.get(key)
        if key[0] == "call" and decl is None:
            if args and isinstance(args[0], A.Var):
                self.need(args[0], "`call` needs the relation to call")
            self.bind(args)
            return
        modes = BUILTINS.modes(key)
        if decl is None and modes is not None:
            ins, outs = modes
            for i in ins:
                self.need(args[i], f"argument {i + 1} of {c.name}/{len(args)} must be ground")
            for i in outs:
                self.bind(args[i])
            return
        alternatives = (decl,) if decl is not None else BUILTINS.alternatives(key)
        if not alternatives or alternatives[0].params is None \
                or alternatives[0].kind in ("percept", "dyn"):
            self.bind(args)               # facts, coordination facts, undeclared relations
            return
        self.moded(c.name, args, alternatives)

    def moded(self, name: str, args: tuple[A.Expr, ...],
              alternatives: tuple[A.Decl, ...]) -> None:
        """A call of a relation with declared modes: the first of its mode alternatives
        (1.0 declares some built-ins with several) whose `!` arguments are given binds its
        `?` arguments; if none fits, each `!` argument the first one needs is reported."""
        for decl in alternatives:
            params = decl.params or ()
            if all(p.mode != "!" or self.given(a, p) for a, p in zip(args, params)):
                for a, p in zip(args, params):
                    if p.mode == "?" and _inner_mode(p) != "??":
                        self.bind(a)
                return
        params = alternatives[0].params or ()
        for i, (a, p) in enumerate(zip(args, params)):
            if p.mode == "!" and not self.given(a, p):
                how = ("its length known" if _inner_mode(p) != "!" else "ground")
                self.need(a, f"argument {i + 1} of {name}/{len(args)} has mode "
                             f"`!` (it must be {how})"
                          + (" in every one of its declared alternatives"
                             if len(alternatives) > 1 else ""))
                return

    def given(self, a: A.Expr, p: A.ArgType) -> bool:
        """Is argument ``a`` given as a `!` parameter needs it?  Ground, or, for a list
        whose elements' mode is `?` or `??` (``!list(??T)``: the list's length is known),
        a list written out without an unbound tail."""
        if not self.unbound(a):
            return True
        if _inner_mode(p) == "!":
            return False
        while isinstance(a, A.ListExpr):
            if a.tail is None:
                return True
            a = a.tail
        return False

    def actions(self, items: Iterable[Any], rule: str) -> None:
        for x in items:
            free = self.unbound(x)
            if free:
                v = free[0]
                self.c.report(d.UNBOUND_ACTION_VAR, v.span,
                              f"`{v.name}` in `{expr_text(x)}` may be unbound when {rule} "
                              f"fires: its guard does not bind it")

    def qulog(self, acts: Iterable[A.Action], rule: str) -> None:
        for a in acts:
            self.qulog_action(a, rule)

    def qulog_action(self, a: A.Action, rule: str) -> None:
        match a:
            case A.ForallAct():
                inner = _Flow(self.c, self.bound, self.where)
                inner.cond(a.cond)
                inner.qulog(a.actions, rule)
            case A.Send():
                # the message may have unbound variables (1.0's `to` takes `??term`, and
                # handle_template_message receives such templates); the address is given
                self.evaluated(a.message)
                self.actions([a.to], rule)
            case A.GlobalUpdate():
                self.actions([a.value], rule)
            case A.Block():
                self.qulog(a.actions, rule)
            case A.AtomicAction():
                self.qulog([a.action], rule)
            case A.WaitCond() | A.QueryAct():
                self.cond(a.cond)                   # binds by the condition's answer
            case A.ReceiveOne():
                self.bind([a.message, a.sender])
                if a.test is not None:
                    self.cond(a.test)
            case A.Repeat():
                # after the loop, what its last round bound is bound (1.0: `repeat, A, C`)
                inner = _Flow(self.c, self.bound, self.where)
                inner.qulog([a.action], rule)
                if a.until is not None:
                    inner.cond(a.until)
                self.bound |= inner.bound
            case A.Try():
                _Flow(self.c, self.bound, self.where).qulog([a.action], rule)
                for h in a.handlers:
                    inner = _Flow(self.c, self.bound, self.where)
                    inner.bind(h.cond)
                    if h.test is not None:
                        inner.cond(h.test)
                    inner.qulog(h.actions, rule)
            case A.Case():
                for alt in a.alts:
                    inner = _Flow(self.c, self.bound, self.where)
                    if a.kind == "receive":
                        inner.bind([alt.cond, alt.sender])
                    else:
                        inner.cond(cast(A.Cond, alt.cond))
                    if alt.test is not None:
                        inner.cond(alt.test)
                    inner.qulog(alt.actions, rule)
                if a.timeout is not None:
                    self.actions([a.timeout], rule)
                self.qulog(a.timeout_actions, rule)
            case A.Call() | A.Atom():
                if not self._moded_action(a, rule):
                    self.actions([a], rule)
            case A.Var() | A.Apply():
                self.actions([a], rule)
            case A.Str():
                pass                  # not an action (the names pass says so)
            case _:
                assert_never(a)

    def _moded_action(self, a: A.Call | A.Atom, rule: str) -> bool:
        """An action with declared modes: its `!` arguments ground, its `?` arguments
        bound afterwards (``start_task(Call, T, Root)`` binds the task name T)."""
        key = key_of(a)
        decl = self.c.decls.get(key) or BUILTINS.decl(key)
        if decl is None or decl.kind != "act" or decl.params is None:
            return False
        args = a.args if isinstance(a, A.Call) else ()
        for x, p in zip(args, decl.params):
            if p.mode == "!" and (_inner_mode(p) == "!" or not self.given(x, p)):
                self.actions([x], rule)
            elif p.mode == "!":
                self.evaluated(x)     # `!list(??term)`: the list given, its items may not be
        for x, p in zip(args, decl.params):
            if p.mode != "!":
                self.bind(x)
        return True


class _Modes:
    def __init__(self, prog: A.Program, file: str, model: Model | None = None) -> None:
        model = model if model is not None else Model.of(prog)
        self.file = file
        self.diags: list[Diagnostic] = []
        self.decls: dict[Key, A.Decl] = model.decls
        self.types = model.types
        self.functions: set[Key] = model.functions
        self._seen: set[tuple[int, int, str]] = set()

    def report(self, code: d.ErrorCode, span: Span, msg: str) -> None:
        key = (span.line, span.column, code.code)
        if key not in self._seen:
            self._seen.add(key)
            self.diags.append(Diagnostic.error(code, span, msg, self.file))


def _head_inputs(head: A.Call | A.Atom, decl: A.Decl | None) -> set[str]:
    args = head.args if isinstance(head, A.Call) else ()
    if decl is None or decl.params is None:
        return set()
    return {v.name for a, p in zip(args, decl.params) if p.mode == "!" for v in variables(a)}


def check_modes(prog: A.Program, file: str, model: Model | None = None) -> list[Diagnostic]:
    m = _Modes(prog, file, model)
    for it in prog.items:
        match it:
            case A.RelRule():
                f = _Flow(m, _head_inputs(it.head, m.types.head_decl(key_of(it.head))),
                          f"in a clause of {it.head.name}/{key_of(it.head)[1]}")
                for c in (it.commit, it.body):
                    if c is not None:
                        f.cond(c)
            case A.FunRule():
                f = _Flow(m, {v.name for v in variables(it.head)}, f"in {it.head.name}")
                if it.guard is not None:
                    f.cond(it.guard)
                f.evaluated(it.result)
                free = f.unbound(it.result)
                if free:
                    m.report(d.UNBOUND_INPUT, free[0].span,
                             f"`{free[0].name}` in the result of {it.head.name} may be unbound")
            case A.ActRule():
                f = _Flow(m, {v.name for v in variables(it.head)},
                          f"in action rule {it.head.name}")
                if it.guard is not None:
                    f.cond(it.guard)
                f.qulog(it.actions, f"action rule {it.head.name}")
            case A.Procedure():
                _procedure(m, it)
            case A.TypeDef() | A.Decl() | A.GlobalDecl() | A.Directive() | A.Consult():
                pass
            case _:
                assert_never(it)
    return m.diags


def _procedure(m: _Modes, it: A.Procedure) -> None:
    params = {v.name for v in variables(it.head)}
    for i, rule in enumerate(it.rules, start=1):
        label = f"rule {i} of {it.head.name}"
        f = _Flow(m, params, label)
        f.cond(rule.guard)
        for inh in (rule.while_, rule.until, rule.commit_while):
            if inh is not None and inh.cond is not None:
                _Flow(m, f.bound, f"{label}'s inhibition").cond(inh.cond)
        rhs = rule.rhs
        match rhs:
            case A.Actions():
                f.actions(rhs.items, label)
            case A.TimedSeq():
                for step in rhs.steps:
                    f.actions(step.actions, label)
                    if step.time is not None:
                        f.actions([step.time], label)
            case A.WaitRepeat():
                f.actions(rhs.actions, label)
                f.actions([rhs.wait, rhs.repeat], label)
            case _:
                assert_never(rhs)
        f.qulog(rule.aux, label)
