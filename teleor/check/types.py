"""Types: every argument checked against the type lattice (docs/semantics.md).

The lattice itself -- a type as a set of value *shapes*, the meet of two types, "is a
resource type" -- is the model's (:mod:`teleor.model.lattice`; its names are re-exported
here).  Enumerations and unions are unions of shapes, so ``loc ::= table | block`` is the
table atoms and the range ``1..10``.  Two types are compatible when their meet (the
intersection) is not empty.

Each rule is checked on its own: a variable starts with the type of the procedure or
relation head position it fills, and every use narrows it -- each argument of a percept,
relation, function, robot action, procedure call, belief update or ``type(X, T)`` test.
A use whose type has nothing in common with what the variable already is, or a constant
that is not of the type its position asks for, is a ``type-mismatch`` naming both.
"""

from __future__ import annotations

from typing import Any, Iterable, assert_never, cast

from teleor import diagnostics as d
from teleor.diagnostics import Diagnostic, Span
from teleor.lang import ast as A
from teleor.lang.printer import print_expr
from teleor.model import (ANY, ATOM, EMPTY, FLOAT, INT, NAT, NUM, OPEN_TYPES, STRING, TOP,
                          AtomicCond, Key, Model, Shape, Shapes, Types, condition_atoms,
                          key_of, meet,
                          rhs_items)
from teleor.model import BUILTINS
from teleor.model import NUMERIC_FUNCTIONS as NUMERIC

BUILTIN_FUNCTIONS = BUILTINS.functions

__all__ = ["ANY", "ATOM", "EMPTY", "FLOAT", "INT", "NAT", "NUM", "OPEN_TYPES", "STRING",
           "TOP", "Shape", "Shapes", "Types", "art", "check_types", "expr_text", "meet",
           "type_text"]


def art(text: str) -> str:
    """``a block``, ``an arm``."""
    return ("an " if text[:1] in "aeiou" else "a ") + text


def type_text(t: A.TypeExpr) -> str:
    match t:
        case A.TypeName():
            return t.name
        case A.TypeApp():
            if t.name == "list" and len(t.args) == 1:
                return f"[{type_text(t.args[0])}]"
            return f"{t.name}({', '.join(type_text(a) for a in t.args)})"
        case A.TupleType():
            return "(" + ", ".join(type_text(a) for a in t.items) + ")"
        case A.TypeVar():
            return t.name
        case A.TypeConst() | A.CodeType():
            return "?"
        case _:
            assert_never(t)


def expr_text(e: Any) -> str:
    """An expression as the program would write it (for messages)."""
    try:
        return print_expr(e)
    except (TypeError, ValueError, AttributeError):
        return "..."


def args_of(node: Any) -> tuple[Any, ...]:
    return node.args if isinstance(node, A.Call) else ()


PROCEDURE_KINDS = frozenset({"tel", "tel_start", "tel_atomic"})
RELATION_KINDS = frozenset({"rel", "dyn", "percept"})
CODE_KINDS: dict[str, frozenset[str]] = {
    "rel": RELATION_KINDS, "dyn": frozenset({"dyn", "percept"}), "fun": frozenset({"fun"}),
    "act": frozenset({"act"}), "tel": PROCEDURE_KINDS}
CODE_WORDS = {"rel": "relation", "dyn": "dynamic relation", "fun": "function",
              "act": "action", "tel": "TeleoR procedure"}
CALL_TERMS: dict[str, tuple[frozenset[str], str]] = {
    "tel_term": (PROCEDURE_KINDS, "a call of a TeleoR procedure"),
    "trcall": (PROCEDURE_KINDS, "a call of a TeleoR procedure"),
    "dyn_term": (frozenset({"dyn", "percept"}), "a fact of a declared dynamic relation"),
    "tel_percept_term": (frozenset({"percept"}), "a declared percept"),
    "tel_action_term": (frozenset({"durative", "discrete"}), "a declared robot action"),
    "act_term": (frozenset({"act"}), "a call of an action"),
    "rel_term": (RELATION_KINDS, "a call of a relation"),
}
"""The built-in types of call terms: which declarations a value of each is a call of."""

MESSAGE_HOOKS = frozenset({("handle_message", 2), ("handle_template_message", 2)})


def code_type(t: A.TypeExpr) -> A.CodeType | None:
    """The code type a declared argument type names: ``rel(?nat)``, and
    ``term_naming(rel(?nat))`` / ``atom_naming(...)`` (TeleoR 1.0's types of code names)."""
    if isinstance(t, A.CodeType):
        return t
    if isinstance(t, A.TypeApp) and t.name in ("term_naming", "atom_naming") \
            and len(t.args) == 1 and isinstance(t.args[0], A.CodeType):
        return t.args[0]
    return None


def code_text(c: A.CodeType) -> str:
    from teleor.lang.printer import Printer
    return Printer("teleor1").type(c)


def subtype(a: Shapes, b: Shapes) -> bool:
    """Is every value of ``a`` one of ``b`` (as far as the lattice can tell: "any term" on
    either side is taken to fit)?"""
    if a == TOP or b == TOP or ANY in a or ANY in b:
        return True
    return meet(a, b) == a


class _Rule:
    """The variable types of one rule, narrowed use by use."""

    def __init__(self, checker: "_Checker", where: str) -> None:
        self.c = checker
        self.where = where
        self.env: dict[str, Shapes] = {}
        self.first: dict[str, str] = {}

    def arg(self, e: A.Expr, t: Shapes, what: str, span: Span) -> None:
        """Expression ``e`` fills a position of type ``t`` (described by ``what``)."""
        if t == TOP:
            self.walk(e)
            return
        match e:
            case A.Var():
                if e.name == "_":
                    return
                old = self.env.get(e.name, TOP)
                new = meet(old, t)
                if not new:
                    self.c.error(e.span, f"`{e.name}` cannot be {what}: it is "
                                 f"{self.first.get(e.name, 'something else')}, and no value "
                                 "is both")
                    return
                self.env[e.name] = new
                self.first.setdefault(e.name, what)
            case A.Num() | A.Atom() | A.Str():
                v: Shape = (("i", e.value) if isinstance(e, A.Num) and isinstance(e.value, int)
                            else FLOAT if isinstance(e, A.Num) else ("a", e.name)
                            if isinstance(e, A.Atom) else ("s", e.value))
                if not meet(frozenset({v}), t):
                    self.c.error(e.span, f"`{expr_text(e)}` is not {what}")
            case A.ListExpr():
                inner = [s[1] for s in t if s[0] == "list"] + ([TOP] if ANY in t else [])
                if not inner:
                    self.c.error(e.span, f"a list cannot be {what}")
                    return
                elem: Shapes = frozenset().union(*inner)
                for item in e.items:
                    self.arg(item, elem, f"an element of {what}", span)
                if e.tail is not None:
                    self.arg(e.tail, frozenset({("list", elem)}), what, span)
            case A.BinOp() if e.op in ("<>", "++", "union", "diff", "inter"):
                self._joined(e, t, what, span)
            case A.UnOp():
                if not meet(NUM, t):
                    self.c.error(e.span, f"`{expr_text(e)}` is a number, not {what}")
                self.walk(e.operand) if e.op == "#" else self.arg(
                    e.operand, frozenset({INT}), "an integer (the operand of `\\`)", span)
            case A.SetExpr() | A.SetComprehension() | A.Apply():
                self.walk(e)
            case A.BinOp() | A.Neg():
                if not meet(NUM, t):
                    self.c.error(e.span, f"`{expr_text(e)}` is a number, not {what}")
                for x in ((e.left, e.right) if isinstance(e, A.BinOp) else (e.operand,)):
                    self.arg(x, NUM, "a number (an arithmetic operand)", span)
            case A.Call():
                self._call(e, t, what, span)
            case A.TupleExpr():
                tuples = [s for s in t if s[0] == "tuple" and len(s[1]) == len(e.items)]
                if not tuples and ANY not in t:
                    self.c.error(e.span, f"a tuple of {len(e.items)} cannot be {what}")
                    return
                for i, a in enumerate(e.items):
                    part = (frozenset().union(*(s[1][i] for s in tuples)) if tuples else TOP)
                    self.arg(a, part, f"item {i + 1} of a tuple", span)
            case A.GlobalRef() | A.Handle() | A.Comprehension():
                self.walk(e)
            case _:
                assert_never(e)

    def _joined(self, e: A.BinOp, t: Shapes, what: str, span: Span) -> None:
        """A list append (``<>``), string join (``++``) or set operation in a typed place."""
        kind = {"<>": "list", "++": "string"}.get(e.op, "set")
        shapes: Shapes = (frozenset({("list", TOP)}) if kind == "list" else
                          frozenset({STRING}) if kind == "string" else TOP)
        lists = [x for x in t if x[0] == "list"]
        if kind == "list" and lists:
            shapes = frozenset(lists)
        if kind == "string" and ANY not in t:
            shapes = meet(t, shapes) or shapes
        if ANY not in t and not meet(shapes, t) and kind != "set":
            self.c.error(e.span, f"`{expr_text(e)}` is a {kind}, not {what}")
            return
        for x in (e.left, e.right):
            self.arg(x, shapes, f"a {kind} (an operand of `{e.op}`)", span)

    def _call(self, e: A.Call, t: Shapes, what: str, span: Span) -> None:
        """A call in a typed place: a built-in numeric function, a declared function, or a
        constructor term."""
        if key_of(e) in NUMERIC and key_of(e) not in self.c.types.decls:
            if not meet(NUM, t):
                self.c.error(e.span, f"`{e.name}` returns a number, not {what}")
            for a in e.args:
                self.arg(a, NUM, f"a number (an argument of {e.name})", span)
            return
        fdecl = self.c.types.lookup(key_of(e))
        if fdecl is not None and fdecl.kind == "fun" and fdecl.result is not None:
            res = self.c.types.expand(fdecl.result)
            if not meet(res, t):
                self.c.error(e.span, f"`{e.name}` returns {type_text(fdecl.result)}, "
                             f"not {what}")
            self.call_args(e, fdecl)
            return
        structs = [s for s in t if s[0] == "struct" and s[1] == e.name
                   and len(s[2]) == len(e.args)]
        if structs:
            for i, a in enumerate(e.args):
                part: Shapes = frozenset().union(*(s[2][i] for s in structs))
                self.arg(a, part, f"argument {i + 1} of constructor {e.name}", span)
            return
        if ANY not in t:
            if meet(NUM, t) and not any(s[0] == "struct" for s in t):
                self.c.undeclared_function(e, what)   # a number from a call: a function
            else:
                self.c.error(e.span, f"`{expr_text(e)}` is not {what}")
        self.walk(e)

    def walk(self, e: A.Expr) -> None:
        """Check the typed calls inside an untyped position."""
        match e:
            case A.Call():
                decl = self.c.types.lookup(key_of(e))
                if decl is not None and decl.kind == "fun":
                    self.call_args(e, decl)
                else:
                    for a in e.args:
                        self.walk(a)
            case A.ListExpr():
                for a in e.items:
                    self.walk(a)
                if e.tail is not None:
                    self.walk(e.tail)
            case A.BinOp() if e.op in ("union", "diff", "inter"):
                self.walk(e.left)
                self.walk(e.right)
            case A.BinOp() if e.op in ("<>", "++"):
                self.arg(e, frozenset({("list", TOP)} if e.op == "<>" else {STRING}),
                         "a value", e.span)
            case A.BinOp() | A.Neg() | A.UnOp():
                self.arg(e, NUM, "a number", e.span)
            case A.SetExpr() | A.TupleExpr():
                for a in e.items:
                    self.walk(a)
            case A.Apply():
                for a in e.args:
                    self.walk(a)
            case (A.Var() | A.Atom() | A.Num() | A.Str() | A.GlobalRef() | A.Handle()
                  | A.Comprehension() | A.SetComprehension()):
                pass                      # nothing typed inside (or its own scope)
            case _:
                assert_never(e)

    def call_args(self, node: A.Call | A.Atom, decl: A.Decl | None) -> None:
        args = args_of(node)
        if decl is None or decl.params is None or len(decl.params) != len(args):
            for a in args:
                self.walk(a)
            return
        for i, (a, p) in enumerate(zip(args, decl.params)):
            where = f"argument {i + 1} of {node.name}/{len(args)}"
            if self.c.code_arg(self, a, p.type, where):
                continue
            self.arg(a, self.c.types.expand(p.type), f"{art(type_text(p.type))} ({where})",
                     node.span)

    def term_value(self, e: A.Expr, what: str) -> None:
        """A term given where any term goes (a message, ``Msg to Addr``): a term built with
        a constructor of a declared type is checked against that type, a call of a
        declared relation, action or procedure against its declaration (TeleoR 1.0 reads
        these as terms of their call types); a constructor nothing declares is reported
        by :mod:`teleor.check.messages`."""
        match e:
            case A.Call():
                key = key_of(e)
                if key in self.c.functions or key in BUILTIN_FUNCTIONS:
                    self.walk(e)
                    return
                shapes = self.c.types.constructor(key)
                if shapes is not None:
                    self.arg(e, shapes, what, e.span)
                    return
                decl = self.c.types.lookup(key)
                if decl is not None:
                    self.call_args(e, decl)
                    return
                for a in e.args:
                    self.term_value(a, what)
            case A.ListExpr() | A.TupleExpr() | A.SetExpr():
                for x in e.items:
                    self.term_value(x, what)
            case _:
                self.walk(e)

    def cond(self, cond: A.Cond) -> None:
        for x in condition_atoms(cond):
            self.atomic(x)

    def atomic(self, x: AtomicCond) -> None:
        match x:
            case A.Compare():
                self.compare(x)
            case A.Call() if x.name == "type" and len(x.args) == 2 \
                    and isinstance(x.args[1], A.Atom) and (
                        x.args[1].name in self.c.types.defs or x.args[1].name in (
                            "nat", "int", "num", "atom", "string")):
                t = x.args[1]
                assert isinstance(t, A.Atom)
                self.arg(x.args[0], self.c.types.named(t.name), f"{art(t.name)} (type/2)",
                         x.span)
            case A.PatternMatch():
                self.walk(x.subject)
                whole = (self.element_type(x.subject, lists=True) if x.op == "<>"
                         else frozenset({STRING}))
                for seg in x.segments:
                    if whole is not None:
                        self.arg(seg.term, whole, "a part of the value split by `=?`", x.span)
                    if seg.regex is not None:
                        self.arg(seg.regex, frozenset({STRING}), "a regular expression "
                                 "(a string)", x.span)
            case A.Call() | A.Atom():
                self.call_args(x, self.c.types.lookup(key_of(x)))
            case A.Var() | A.Apply() | A.QueryAt():
                pass                  # a call through a variable; another agent's query
            case _:
                assert_never(x)

    def compare(self, x: A.Compare) -> None:
        if x.op in ("=", "==", "\\=", "\\=="):
            if isinstance(x.left, A.Var) and x.left.name in self.env:
                self.arg(x.right, self.env[x.left.name], f"what `{x.left.name}` is", x.span)
            elif isinstance(x.right, A.Var) and x.right.name in self.env:
                self.arg(x.left, self.env[x.right.name], f"what `{x.right.name}` is", x.span)
            else:
                self.walk(x.left)
                self.walk(x.right)
        elif x.op in ("<", ">", "=<", ">=", "<=", "=:=", "=\\="):
            for side in (x.left, x.right):
                self.arg(side, NUM, f"a number (compared with {x.op})", x.span)
        elif x.op == "in":
            self.walk(x.right)
            elem = self.element_type(x.right)
            if elem is not None:
                self.arg(x.left, elem, f"an element of `{expr_text(x.right)}`", x.span)
            else:
                self.walk(x.left)
        else:
            self.walk(x.left)
            self.walk(x.right)

    def element_type(self, e: Any, lists: bool = False) -> Shapes | None:
        """What the elements of list ``e`` are (``lists``: the type of its sublists)."""
        known: Shapes | None = None
        if isinstance(e, A.Var):
            known = self.env.get(e.name)
        elif isinstance(e, A.ListExpr) and not lists:
            return None
        if not known or known == TOP:
            return None
        elems = [x[1] for x in known if x[0] == "list"]
        if not elems:
            return None
        if lists:
            return frozenset({("list", frozenset().union(*elems))})
        return frozenset().union(*elems)

    def head(self, head: A.Call | A.Atom, decl: A.Decl | None) -> None:
        self.call_args(head, decl)


class _Checker:
    def __init__(self, model: Model, file: str) -> None:
        self.model = model
        self.types = model.types
        self.functions = model.functions
        self.file = file
        self.diags: list[Diagnostic] = []
        self.fun_rules = set(model.fun_rules)

    def error(self, span: Span, msg: str) -> None:
        self.diags.append(Diagnostic.error(d.TYPE_MISMATCH, span, msg, self.file))

    def head_decl(self, key: Key) -> A.Decl | None:
        """What a definition's head is checked against: its declaration, else TeleoR
        1.0's own declaration of a hook (``handle_message``'s patterns are the message
        type's business: :mod:`teleor.check.messages`)."""
        if key in MESSAGE_HOOKS and key not in self.types.decls:
            return None
        return self.types.head_decl(key)

    # -- arguments that are code: a relation's name, a task's procedure call
    def code_arg(self, r: _Rule, e: A.Expr, t: A.TypeExpr, where: str) -> bool:
        """Check an argument whose declared type is a code type (``term_naming(rel(?nat))``,
        ``rel(!int)``: a name of code of that type) or a call-term type (``tel_term``: a
        call of a TeleoR procedure; ``dyn_term``, ``act_term``, ...); False if ``t`` is
        neither (the caller checks the argument as a value)."""
        code = code_type(t)
        if code is not None:
            if isinstance(e, A.Atom):
                why = self.names_code(e.name, code)
                if why is not None:
                    self.error(e.span, f"`{e.name}` is not {art(code_text(code))} ({where}): "
                               f"{why}")
            elif isinstance(e, (A.Num, A.Str, A.ListExpr, A.TupleExpr, A.SetExpr)):
                self.error(e.span, f"`{expr_text(e)}` is not {art(code_text(code))} ({where}):"
                           f" it is no name of a {CODE_WORDS[code.kind]}")
            else:
                r.walk(e)             # a variable, or a partial call such as member(a)
            return True
        if isinstance(t, A.TypeName) and t.name in CALL_TERMS and t.name not in self.types.defs:
            if isinstance(e, (A.Call, A.Atom)):
                kinds, what = CALL_TERMS[t.name]
                decl = self.call_decl(key_of(e), kinds)
                if decl is None:
                    if key_of(e) in self.undeclared_code(kinds):
                        r.walk(e)
                    else:
                        self.error(e.span, f"`{expr_text(e)}` is not {what} ({where} is "
                                   f"{art(t.name)})")
                else:
                    r.call_args(e, decl)
            else:
                r.walk(e)
            return True
        return False

    def call_decl(self, key: Key, kinds: frozenset[str]) -> A.Decl | None:
        """The declaration of ``key`` if it is code of one of ``kinds``."""
        decl = self.types.decls.get(key)
        if decl is not None and decl.kind in kinds:
            return decl
        b = BUILTINS.get(key)
        if decl is None and b is not None and b.decl is not None and b.decl.kind in kinds:
            return b.decl
        return None

    def undeclared_code(self, kinds: frozenset[str]) -> set[Key]:
        """Code of ``kinds`` that has rules but no declaration (checked as any term)."""
        out: set[Key] = set()
        if "rel" in kinds:
            out |= set(self.model.rel_rules)
        if "act" in kinds:
            out |= set(self.model.act_rules)
        if "fun" in kinds:
            out |= self.fun_rules
        if kinds & PROCEDURE_KINDS:
            out |= set(self.model.procedures)
        return out

    def names_code(self, name: str, code: A.CodeType) -> str | None:
        """Why the atom ``name`` does not name code of type ``code`` (None: it does)."""
        kinds = CODE_KINDS[code.kind]
        key = (name, len(code.params))
        decl = self.call_decl(key, kinds)
        if decl is None:
            if key in self.undeclared_code(kinds) or (
                    code.kind == "fun" and key in BUILTIN_FUNCTIONS):
                return None
            others = sorted({f"{k[0]}/{k[1]}" for k in self.types.decls if k[0] == name}
                            | {f"{k[0]}/{k[1]}" for k in BUILTINS.entries if k[0] == name})
            have = f" (there is {', '.join(others)})" if others else ""
            return f"no {CODE_WORDS[code.kind]} {name}/{key[1]} is declared{have}"
        if decl.params is None:
            return None
        for i, (want, got) in enumerate(zip(code.params, decl.params), start=1):
            why = self.param_fits(want, got, code.kind)
            if why is not None:
                return f"its argument {i} is declared `{got.mode}{type_text(got.type)}`, " + why
        if code.kind == "fun" and code.result is not None and decl.result is not None:
            want_r, got_r = self.types.expand(code.result), self.types.expand(decl.result)
            if not subtype(got_r, want_r):
                return (f"it returns {type_text(decl.result)}, not always "
                        f"{art(type_text(code.result))}")
        return None

    def param_fits(self, want: A.ArgType, got: A.ArgType, kind: str) -> str | None:
        """Can code declared with argument ``got`` be used where ``want`` is expected?
        (TeleoR 1.0's rules, refman 5.4: a `!` argument may be given to code that takes
        a wider type; a `?` argument needs the same type and a code that binds it.)"""
        w, g = self.types.expand(want.type), self.types.expand(got.type)
        if kind in ("fun", "tel") or want.mode == "!":
            if not subtype(w, g):
                return f"which does not take every {type_text(want.type)}"
            return None
        if want.mode == "?":
            if got.mode == "!":
                return "so it needs that argument given"
            if got.mode == "??":
                return "so it may leave that argument unbound"
            if not (subtype(w, g) and subtype(g, w)):
                return f"not `?{type_text(want.type)}`"
            return None
        if not meet(w, g):
            return f"not `??{type_text(want.type)}`"
        return None

    def undeclared_function(self, e: A.Call, what: str) -> None:
        """A call used as a number that is no declared function (nor built-in one)."""
        name, n = e.name, len(e.args)
        params = ", ".join(["num"] * n)
        has_rules = (name, n) in self.fun_rules
        msg = (f"function `{name}/{n}` is not declared: it has rules, but a function needs "
               f"a type declaration, e.g. `fun {name}({params}) -> num`" if has_rules else
               f"`{name}/{n}` is not declared: `{expr_text(e)}` is used as {what}, so it "
               f"must be a function, declared (e.g. `fun {name}({params}) -> num`) and "
               f"defined by rules (`{name}(...) -> ...`)")
        self.diags.append(Diagnostic.error(d.UNDECLARED_FUNCTION, e.span, msg, self.file))

    def actions(self, r: _Rule, items: Iterable[Any]) -> None:
        for x in items:
            if isinstance(x, (A.Call, A.Atom)):
                r.call_args(x, self.types.lookup(key_of(x)))

    def qulog(self, r: _Rule, acts: Iterable[A.Action]) -> None:
        for a in acts:
            self.qulog_action(r, a)

    def qulog_action(self, r: _Rule, a: A.Action) -> None:
        match a:
            case A.Call() if (a.name in ("remember", "forget") and len(a.args) == 1
                              or a.name == "remember_for" and len(a.args) == 2) \
                    and isinstance(a.args[0], A.ListExpr):
                facts = a.args[0]
                assert isinstance(facts, A.ListExpr)
                for fact in facts.items:
                    if isinstance(fact, (A.Call, A.Atom)):
                        r.call_args(fact, self.types.lookup(key_of(fact)))
                if a.name == "remember_for":
                    r.arg(a.args[-1], NUM, "a number of seconds (argument 2 of "
                          "remember_for/2)", a.span)
            case A.GlobalUpdate():
                r.arg(a.value, NUM, f"a number (the new value of ${a.name})", a.span)
            case A.ForallAct():
                r.cond(a.cond)
                self.qulog(r, a.actions)
            case A.Block():
                self.qulog(r, a.actions)
            case A.AtomicAction():
                self.qulog(r, [a.action])
            case A.Repeat():
                self.qulog(r, [a.action])
                if a.until is not None:
                    r.cond(a.until)
            case A.Try():
                self.qulog(r, [a.action])
                for h in a.handlers:
                    if h.test is not None:
                        r.cond(h.test)
                    self.qulog(r, h.actions)
            case A.WaitCond() | A.QueryAct():
                r.cond(a.cond)
            case A.Case():
                for alt in a.alts:
                    if a.kind != "receive":
                        r.cond(cast(A.Cond, alt.cond))   # (a message pattern otherwise)
                    if alt.test is not None:
                        r.cond(alt.test)
                    self.qulog(r, alt.actions)
                self.qulog(r, a.timeout_actions)
            case A.ReceiveOne():
                if a.test is not None:
                    r.cond(a.test)
            case A.Call() if a.name == "forget_remember" and len(a.args) == 2:
                self.qulog(r, [A.Call("forget", (a.args[0],)),
                               A.Call("remember", (a.args[1],))])
            case A.Send():
                r.term_value(a.message, "a message")
            case A.Call() | A.Atom():
                r.call_args(a, self.types.lookup(key_of(a)))
            case A.Var() | A.Apply():
                pass                  # an action given as a value: nothing typed here
            case A.Str():
                pass                  # not an action (the names pass says so)
            case _:
                assert_never(a)


def check_types(prog: A.Program, file: str, model: Model | None = None) -> list[Diagnostic]:
    c = _Checker(model if model is not None else Model.of(prog), file)
    for it in prog.items:
        match it:
            case A.RelRule():
                r = _Rule(c, "clause")
                r.head(it.head, c.head_decl(key_of(it.head)))
                for cond in (it.commit, it.body):
                    if cond is not None:
                        r.cond(cond)
            case A.FunRule():
                r = _Rule(c, "function")
                decl = c.types.decls.get(key_of(it.head))
                r.head(it.head, decl)
                if it.guard is not None:
                    r.cond(it.guard)
                if decl is not None and decl.result is not None:
                    r.arg(it.result, c.types.expand(decl.result),
                          f"{art(type_text(decl.result))} (the result of {it.head.name})",
                          it.span)
            case A.ActRule():
                r = _Rule(c, "action rule")
                r.head(it.head, c.head_decl(key_of(it.head)))
                if it.guard is not None:
                    r.cond(it.guard)
                c.qulog(r, it.actions)
            case A.Procedure():
                decl = c.types.decls.get(key_of(it.head))
                for rule in it.rules:
                    r = _Rule(c, "rule")
                    r.head(it.head, decl)
                    r.cond(rule.guard)
                    for inh in (rule.while_, rule.until, rule.commit_while):
                        if inh is not None and inh.cond is not None:
                            r.cond(inh.cond)
                    c.actions(r, rhs_items(rule))
                    c.qulog(r, rule.aux)
            case A.TypeDef() | A.Decl() | A.GlobalDecl() | A.Directive() | A.Consult():
                pass                  # (declarations are what the uses are checked against)
            case _:
                assert_never(it)
    return c.diags
