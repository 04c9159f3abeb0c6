"""Pedro subscriptions: what ``subscribe(S, ID)`` asks for, on every transport.

A subscription is TeleoR 1.0's: a string in Prolog syntax, ``Pattern`` or ``Pattern ::
Condition`` (``"temperature(kitchen, T) :: T > 30"``), where the condition is a goal of the
Pedro router's small language: ``true``, ``fail``, ``=``, ``is``, ``<``, ``=<``, ``>``,
``>=``, ``member/2``, ``split/3``, ``splitstring/3``, ``number/1``, ``atom/1``,
``string/1``, ``list/1``, joined by ``,``, ``;``, ``->``, ``not/1`` and ``once/1``, with
Pedro's arithmetic (``+ - * / // mod ** /\\ \\/ << >> \\``, ``abs``, ``round``, ``floor``,
``ceiling``, ``sqrt``, ``sin``, ``cos``, ``tan``, ``asin``, ``acos``, ``atan``, ``log``,
``pi``, ``e``).  A message *published* (sent ``to pedro``) reaches the subscriber when it
unifies with the pattern and the condition then holds.  Over Pedro the router decides
(:mod:`teleor.net.pedro` hands it each subscription); over MQTT the agent does, with
:func:`matches`, which follows the router's rules (a type error in the condition is a
failed match, unification has the occurs check).

:class:`Subscriptions` is an agent's set, numbered from 1 as the router numbers them; an
invalid subscription gets the number 0, as TeleoR 1.0 answers it, and a note says why.
Transports follow the set through :attr:`Subscriptions.listeners`.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass, field
from typing import Callable, Iterator

from teleor.logic import prolog_text as P
from teleor.logic.terms import (CONS, NIL, Atom, Struct, Term, Var, deref, list_items,
                                make_list, unify, undo)


class SubscriptionError(ValueError):
    """Not a subscription Pedro takes; the message says why."""


_CONTROL = {(",", 2), (";", 2), ("->", 2), ("not", 1), ("once", 1)}
_TESTS = {("=", 2), ("is", 2), ("<", 2), ("=<", 2), (">", 2), (">=", 2), ("member", 2),
          ("split", 3), ("splitstring", 3), ("number", 1), ("atom", 1), ("string", 1),
          ("list", 1)}
TESTS = sorted(f"{n}/{a}" for n, a in _TESTS | _CONTROL) + ["true/0", "fail/0"]
"""Every goal a condition may use (name/arity)."""


def _data(t: Term) -> Term:
    """A condition's argument (data, not a goal) in teleor's terms."""
    return P.from_wire(t)


def _goal(t: Term) -> Term:
    """A condition with its data converted (handles as atoms, ``f()``) and its goal
    structure kept; SubscriptionError for a goal outside Pedro's language."""
    g = deref(t)
    if type(g) is Atom:
        if g.name in ("true", "fail"):
            return g
        raise SubscriptionError(f"`{g.name}` is not a condition Pedro knows (it knows "
                                f"{', '.join(TESTS)})")
    if type(g) is not Struct:
        raise SubscriptionError(f"`{P.write(g)}` is not a condition")
    key = (g.name, len(g.args))
    if key in _CONTROL:
        if g.name == "->":
            raise SubscriptionError("`->` needs an else part: (If -> Then ; Else)")
        if g.name == ";":
            left = deref(g.args[0])
            if type(left) is Struct and left.name == "->" and len(left.args) == 2:
                return Struct(";", (Struct("->", (_goal(left.args[0]), _goal(left.args[1]))),
                                    _goal(g.args[1])))
        return Struct(g.name, tuple(_goal(a) for a in g.args))
    if key in _TESTS:
        return Struct(g.name, tuple(_data(a) for a in g.args))
    raise SubscriptionError(f"`{g.name}/{len(g.args)}` is not a condition Pedro knows (it "
                            f"knows {', '.join(TESTS)})")


def parse_subscription(text: str) -> tuple[Term, Term]:
    """``Pattern`` or ``Pattern :: Condition`` -> (pattern, condition), both in teleor's
    terms, sharing their variables; SubscriptionError if Pedro would not take it."""
    try:
        t = deref(P.read(text.strip(), subscription=True))
    except P.PrologSyntaxError as err:
        raise SubscriptionError(f"not a term: {err}") from None
    if type(t) is Struct and t.name == "::" and len(t.args) == 2:
        head, cond = deref(t.args[0]), _goal(t.args[1])
    else:
        head, cond = t, Atom("true")
    if type(head) not in (Atom, Struct, Var):
        raise SubscriptionError(f"the pattern `{P.write(head)}` is not a term a message can "
                                f"be (an atom or a compound term)")
    return _data(head), cond


def _for_pedro(g: Term) -> Term:
    """A condition as the Pedro 1.14 server can run it, with the same answers: every
    ``not(G)`` as ``once(not(G))`` (its server loops for ever when a goal after a ``not``
    fails), every ``(C -> T ; E)`` as ``(once(C), T ; once(not(C)), E)`` (it crashes when
    a subscription with ``->`` is made after another with ``->`` was removed)."""
    g = deref(g)
    if type(g) is not Struct or (g.name, len(g.args)) not in _CONTROL:
        return g
    if g.name == "not":
        return Struct("once", (Struct("not", (_for_pedro(g.args[0]),)),))
    if g.name == ";":
        left = deref(g.args[0])
        if type(left) is Struct and left.name == "->" and len(left.args) == 2:
            c, t, e = (_for_pedro(a) for a in (left.args[0], left.args[1], g.args[1]))
            return Struct(";", (Struct(",", (Struct("once", (c,)), t)),
                                Struct(",", (Struct("once", (Struct("not", (c,)),)), e))))
    return Struct(g.name, tuple(_for_pedro(a) for a in g.args))


@dataclass(frozen=True)
class Subscription:
    id: int
    text: str                   # as the program (or --subscribe) gave it
    pattern: Term
    condition: Term
    lock: threading.Lock = field(default_factory=threading.Lock, compare=False, repr=False)

    def wire(self) -> tuple[str, str]:
        """The pattern and the condition as Pedro's syntax (one naming of their
        variables), written round two faults of the Pedro 1.14 server (see _for_pedro):
        the same matches."""
        names: dict[int, str] = {}
        return P.write(self.pattern, names), P.write(_for_pedro(self.condition), names)

    @property
    def key(self) -> tuple[str, int] | None:
        """The pattern's functor and arity (None: a variable, which matches any message)."""
        p = deref(self.pattern)
        if type(p) is Struct:
            return (p.name, len(p.args))
        if type(p) is Atom:
            return (p.name, 0)
        return None

    def matches(self, msg: Term) -> bool:
        """Does a published message reach this subscription?  (Pedro's rules.)"""
        with self.lock:
            trail: list[Var] = []
            try:
                if not unify(self.pattern, msg, trail):
                    return False
                return next(solve(self.condition, trail), "no") is None
            finally:
                undo(trail, 0)


# ---------------------------------------------------------------- the condition language
class _Fail(Exception):
    """An arithmetic or type error: the condition fails (as in the Pedro router)."""


def _eval(t: Term) -> int | float:
    e = deref(t)
    te = type(e)
    if te is int or te is float:
        return e  # type: ignore[return-value]
    if te is Atom:
        if e.name == "pi":  # type: ignore[union-attr]
            return math.pi
        if e.name == "e":  # type: ignore[union-attr]
            return math.e
        raise _Fail
    if te is not Struct:
        raise _Fail
    s: Struct = e  # type: ignore[assignment]
    vals = [_eval(a) for a in s.args]
    try:
        if len(vals) == 1:
            return _unary(s.name, vals[0])
        if len(vals) == 2:
            return _binary(s.name, vals[0], vals[1])
    except (ArithmeticError, ValueError):
        raise _Fail from None
    raise _Fail


def _unary(op: str, x: int | float) -> int | float:
    if op == "-":
        return -x
    if op == "abs":
        return abs(x)
    if op in ("round", "floor", "ceiling"):
        if isinstance(x, int):
            return x
        if op == "round":
            return int(math.floor(x + 0.5)) if x >= 0 else int(math.ceil(x - 0.5))
        return int(math.floor(x)) if op == "floor" else int(math.ceil(x))
    if op == "\\":
        if not isinstance(x, int):
            raise _Fail
        return ~x
    fns: dict[str, Callable[[float], float]] = {
        "sqrt": math.sqrt, "sin": math.sin, "cos": math.cos, "tan": math.tan,
        "asin": math.asin, "acos": math.acos, "atan": math.atan, "log": math.log}
    f = fns.get(op)
    if f is None:
        raise _Fail
    return f(float(x))


def _trunc_div(a: int, b: int) -> tuple[int, int]:
    """C's integer division and remainder (toward zero)."""
    q = abs(a) // abs(b)
    if (a < 0) != (b < 0):
        q = -q
    return q, a - b * q


def _binary(op: str, x: int | float, y: int | float) -> int | float:
    ints = isinstance(x, int) and isinstance(y, int)
    if op == "+":
        return x + y
    if op == "-":
        return x - y
    if op == "*":
        return x * y
    if op == "/":
        if y == 0 and isinstance(y, int):
            raise _Fail
        return float(x) / float(y)
    if op in ("//", "mod"):
        if not ints or y == 0:
            raise _Fail
        q, r = _trunc_div(int(x), int(y))
        return q if op == "//" else r
    if op == "**":
        if ints and y >= 0:
            if y > 4096:
                raise _Fail
            p: int = int(x) ** int(y)
            return p
        f: float = math.pow(float(x), float(y))
        return f
    if op in ("/\\", "\\/", "<<", ">>"):
        if not ints:
            raise _Fail
        a, b = int(x), int(y)
        if op == "/\\":
            return a & b
        if op == "\\/":
            return a | b
        if b < 0 or b > 1024:
            raise _Fail
        return a << b if op == "<<" else a >> b
    raise _Fail


def _compare(op: str, a: Term, b: Term) -> bool:
    try:
        x, y = _eval(a), _eval(b)
    except _Fail:
        return False
    return {"<": x < y, "=<": x <= y, ">": x > y, ">=": x >= y}[op]


def _is_atom(t: Term) -> bool:
    """Pedro's atom/1: ``[]`` is one; a handle ``bill@lab`` is Pedro's ``bill @ lab``, a
    compound term."""
    return type(t) is Atom and P.handle_parts(t.name) is None


def solve(goal: Term, trail: list[Var]) -> Iterator[None]:
    """The solutions of a condition, in Prolog's order (bindings on ``trail``; the caller
    undoes them)."""
    g = deref(goal)
    if type(g) is Atom:
        if g.name == "true":
            yield None
        return
    if type(g) is not Struct:
        return
    name, args = g.name, g.args
    mark = len(trail)
    if name == "," and len(args) == 2:
        for _ in solve(args[0], trail):
            yield from solve(args[1], trail)
        return
    if name == ";" and len(args) == 2:
        left = deref(args[0])
        if type(left) is Struct and left.name == "->" and len(left.args) == 2:
            if next(solve(left.args[0], trail), "no") is None:
                yield from solve(left.args[1], trail)
                undo(trail, mark)
            else:
                undo(trail, mark)
                yield from solve(args[1], trail)
            return
        yield from solve(args[0], trail)
        undo(trail, mark)
        yield from solve(args[1], trail)
        return
    if name == "not" and len(args) == 1:
        found = next(solve(args[0], trail), "no") is None
        undo(trail, mark)
        if not found:
            yield None
        return
    if name == "once" and len(args) == 1:
        if next(solve(args[0], trail), "no") is None:
            yield None
        undo(trail, mark)
        return
    if name == "=" and len(args) == 2:
        if unify(args[0], args[1], trail):
            yield None
        undo(trail, mark)
        return
    if name == "is" and len(args) == 2:
        try:
            v = _eval(args[1])
        except _Fail:
            return
        if unify(args[0], v, trail):
            yield None
        undo(trail, mark)
        return
    if name in ("<", "=<", ">", ">=") and len(args) == 2:
        if _compare(name, args[0], args[1]):
            yield None
        return
    if name == "member" and len(args) == 2:
        cur = deref(args[1])
        while type(cur) is Struct and cur.name == CONS and len(cur.args) == 2:
            if unify(args[0], cur.args[0], trail):
                yield None
            undo(trail, mark)
            cur = deref(cur.args[1])
        return
    if name == "split" and len(args) == 3:
        items = list_items(args[0])
        if items is None:
            return
        for i in range(len(items) + 1):
            if unify(args[1], make_list(items[:i]), trail) and \
                    unify(args[2], make_list(items[i:]), trail):
                yield None
            undo(trail, mark)
        return
    if name == "splitstring" and len(args) == 3:
        s = deref(args[0])
        if type(s) is not str:
            return
        for i in range(len(s) + 1):
            if unify(args[1], s[:i], trail) and unify(args[2], s[i:], trail):
                yield None
            undo(trail, mark)
        return
    if len(args) == 1 and name in ("number", "atom", "string", "list"):
        x = deref(args[0])
        ok = (type(x) in (int, float) if name == "number" else _is_atom(x) if name == "atom"
              else type(x) is str if name == "string"
              else x is NIL or (type(x) is Struct and x.name == CONS and len(x.args) == 2))
        if ok:
            yield None
        return


# ---------------------------------------------------------------- an agent's set
Listener = Callable[[str, Subscription], None]
"""Called with ("add", sub) or ("remove", sub)."""


class Subscriptions:
    """An agent's subscriptions, numbered from 1 (the router's numbering); safe to read
    from a network thread while the agent's thread changes them."""

    def __init__(self) -> None:
        self._subs: dict[int, Subscription] = {}
        self._next = 1
        self._lock = threading.Lock()
        self.listeners: list[Listener] = []
        self.refused: list[str] = []        # why each invalid one was refused

    def add(self, text: str) -> int:
        """Subscribe; the subscription's number, or 0 (and a reason in :attr:`refused`)
        when Pedro would not take it."""
        try:
            pattern, cond = parse_subscription(text)
        except SubscriptionError as err:
            self.refused.append(f"subscribe(\"{text}\"): {err}")
            return 0
        with self._lock:
            sid = self._next
            self._next += 1
            sub = Subscription(sid, text, pattern, cond)
            self._subs[sid] = sub
        for f in list(self.listeners):
            f("add", sub)
        return sid

    def remove(self, sid: int) -> bool:
        with self._lock:
            sub = self._subs.pop(sid, None)
        if sub is None:
            return False
        for f in list(self.listeners):
            f("remove", sub)
        return True

    def current(self) -> list[Subscription]:
        with self._lock:
            return list(self._subs.values())

    def get(self, sid: int) -> Subscription | None:
        with self._lock:
            return self._subs.get(sid)

    def matching(self, msg: Term) -> list[int]:
        """The numbers of the subscriptions a published message reaches."""
        return [s.id for s in self.current() if s.matches(msg)]
