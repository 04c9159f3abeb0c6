"""Clause templates and scopes: how a clause's terms are held once compiled.

* Each clause's variables are numbered into slots (:class:`Scope`); a call allocates one
  frame (a list) and head unification fills slots directly, so renaming a clause apart is
  one allocation.
* Terms in clause bodies are *templates*: constants, :class:`Slot`, :class:`SFun` for
  compound terms, :class:`SEval` for arithmetic and function calls evaluated as the term is
  built; ground subterms are built once at compile time.
* Head arguments are matched by closures (:func:`head_matcher`, :func:`closure_matcher`:
  the reference semantics); :mod:`teleor.logic.codegen` generates the same as straight-line
  code.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Callable

from teleor.diagnostics import Span
from teleor.logic.context import ArgsFn as ArgsFn
from teleor.logic.terms import CONS, NIL, Atom, Struct, Term, Var, deref, occurs, unify

if TYPE_CHECKING:
    from teleor.logic.context import Context

class Slot:
    __slots__ = ("i", "name")

    def __init__(self, i: int, name: str) -> None:
        self.i = i
        self.name = name

    def __repr__(self) -> str:
        return f"Slot({self.i}, {self.name})"


class SFun:
    __slots__ = ("name", "args")

    def __init__(self, name: str, args: tuple[Any, ...]) -> None:
        self.name = name
        self.args = args


class SEval:
    """A subterm computed when the term is built (arithmetic, a function call, a global)."""

    __slots__ = ("fn", "span")

    def __init__(self, fn: Callable[[list[Any], "Context"], Term], span: Span) -> None:
        self.fn = fn
        self.span = span


def build(t: Any, frame: list[Any], ctx: "Context") -> Term:
    tt = type(t)
    if tt is Slot:
        v = frame[t.i]
        if v is None:
            v = frame[t.i] = Var(t.name)
        return v  # type: ignore[no-any-return]
    if tt is SFun:
        return Struct(t.name, tuple([build(a, frame, ctx) for a in t.args]))
    if tt is SEval:
        return t.fn(frame, ctx)  # type: ignore[no-any-return]
    return t  # type: ignore[no-any-return]


def unify_head(t: Any, term: Term, frame: list[Any], trail: list[Var], ctx: "Context") -> bool:
    tt = type(t)
    if tt is Slot:
        v = frame[t.i]
        if v is None:
            frame[t.i] = term
            return True
        return unify(v, term, trail)
    term = deref(term)
    if type(term) is Var:
        return _bind_built(term, t, frame, trail, ctx)
    if tt is SFun:
        if type(term) is not Struct or term.name != t.name or len(term.args) != len(t.args):
            return False
        for a, b in zip(t.args, term.args):
            if not unify_head(a, b, frame, trail, ctx):
                return False
        return True
    if tt is SEval:
        return unify(t.fn(frame, ctx), term, trail)
    if tt is Struct:
        return unify(t, term, trail)
    return term is t or (type(term) is tt and term == t)


HeadFn = Callable[[Term, list[Any], list[Var], "Context"], bool]


def _bind_built(var: Var, tmpl: Any, frame: list[Any], trail: list[Var], ctx: "Context") -> bool:
    """Bind the unbound ``var`` to template ``tmpl`` built in ``frame`` (a head's compound
    met by an unbound argument), unless the value holds ``var`` (the occurs check)."""
    value = build(tmpl, frame, ctx)
    if occurs(var, value):
        return False
    var.ref = value
    trail.append(var)
    return True


def head_matcher(t: Any, seen: set[int]) -> HeadFn:
    """A closure unifying one head argument template with a term.  ``seen`` holds the slots
    already filled by earlier arguments: a slot's first occurrence just stores the term."""
    tt = type(t)
    if tt is Slot:
        i = t.i
        if i not in seen:
            seen.add(i)

            def store(term: Term, frame: list[Any], trail: list[Var], ctx: Context) -> bool:
                frame[i] = term
                return True
            return store

        def same(term: Term, frame: list[Any], trail: list[Var], ctx: Context) -> bool:
            return unify(frame[i], term, trail)
        return same
    if tt is SFun:
        name, n, tmpl = t.name, len(t.args), t
        subs = [head_matcher(a, seen) for a in t.args]
        if n == 2:
            s0, s1 = subs

            def match2(term: Term, frame: list[Any], trail: list[Var], ctx: Context) -> bool:
                term = deref(term)
                if type(term) is Var:
                    return _bind_built(term, tmpl, frame, trail, ctx)
                if type(term) is not Struct or term.name != name or len(term.args) != 2:
                    return False
                args = term.args
                return s0(args[0], frame, trail, ctx) and s1(args[1], frame, trail, ctx)
            return match2

        def match(term: Term, frame: list[Any], trail: list[Var], ctx: Context) -> bool:
            term = deref(term)
            if type(term) is Var:
                return _bind_built(term, tmpl, frame, trail, ctx)
            if type(term) is not Struct or term.name != name or len(term.args) != n:
                return False
            for sub, a in zip(subs, term.args):
                if not sub(a, frame, trail, ctx):
                    return False
            return True
        return match
    if tt is SEval:
        fn = t.fn

        def evaluated(term: Term, frame: list[Any], trail: list[Var], ctx: Context) -> bool:
            return unify(fn(frame, ctx), term, trail)
        return evaluated
    if tt is Struct:
        return lambda term, frame, trail, ctx: unify(t, term, trail)
    const, tc = t, tt

    def constant(term: Term, frame: list[Any], trail: list[Var], ctx: Context) -> bool:
        while type(term) is Var:
            r = term.ref
            if r is None:
                term.ref = const
                trail.append(term)
                return True
            term = r
        return term is const or (type(term) is tc and term == const)
    return constant



def tkey(t: Any) -> Any:
    """A structural key of a template (for sharing a matched head subterm in the body)."""
    tt = type(t)
    if tt is Slot:
        return ("V", t.i)
    if tt is SFun:
        return ("S", t.name, tuple(tkey(a) for a in t.args))
    if tt is SEval:
        return ("E", id(t))
    if tt is Atom or tt is Struct:
        return ("C", id(t))
    return ("N", tt.__name__, t)


def closure_matcher(templates: tuple[Any, ...]) -> ArgsFn:
    """One closure unifying all head arguments, specialised for small arities."""
    seen: set[int] = set()
    ms = [head_matcher(t, seen) for t in templates]
    if not ms:
        return lambda args, frame, trail, ctx: True
    if len(ms) == 1:
        m0 = ms[0]
        return lambda args, frame, trail, ctx: m0(args[0], frame, trail, ctx)
    if len(ms) == 2:
        m0, m1 = ms
        return lambda args, frame, trail, ctx: (m0(args[0], frame, trail, ctx)
                                                and m1(args[1], frame, trail, ctx))
    if len(ms) == 3:
        m0, m1, m2 = ms
        return lambda args, frame, trail, ctx: (m0(args[0], frame, trail, ctx)
                                                and m1(args[1], frame, trail, ctx)
                                                and m2(args[2], frame, trail, ctx))

    def match_all(args: tuple[Term, ...], frame: list[Any], trail: list[Var], ctx: Context) -> bool:
        for m, a in zip(ms, args):
            if not m(a, frame, trail, ctx):
                return False
        return True
    return match_all


class Scope:
    """Variable names to frame slots, for one clause or one TeleoR rule."""

    def __init__(self) -> None:
        self.slots: dict[str, int] = {}
        self.size = 0

    def slot(self, name: str) -> Slot:
        if name == "_":
            i = self.size
            self.size += 1
            return Slot(i, "_")
        i = self.slots.get(name)  # type: ignore[assignment]
        if i is None:
            i = self.slots[name] = self.size
            self.size += 1
        return Slot(i, name)


def fresh_var(frame: list[Any], i: int, name: str) -> Var:
    v = frame[i]
    if v is None:
        v = frame[i] = Var(name)
    return v  # type: ignore[no-any-return]


def struct_template(name: str, args: list[Any]) -> Any:
    if all(type(a) not in (Slot, SFun, SEval) for a in args):
        return Struct(name, tuple(args))
    return SFun(name, tuple(args))


def list_sub(head: tuple[Any, ...]) -> str | None:
    """For a clause whose first head argument is a list pattern: is its tail `[]`
    ("nil"), another cons ("cons"), or open (None)?"""
    if not head:
        return None
    t = head[0]
    if type(t) in (SFun, Struct) and t.name == CONS and len(t.args) == 2:
        tail = t.args[1]
        if tail is NIL:
            return "nil"
        if type(tail) in (SFun, Struct) and tail.name == CONS:
            return "cons"
    return None


def first_key(t: Any) -> Any:
    tt = type(t)
    if tt is Slot or tt is SEval:
        return None
    if tt is SFun:
        return ("$s", t.name, len(t.args))
    if tt is Struct:
        return ("$s", t.name, len(t.args))
    return t

