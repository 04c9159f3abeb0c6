"""Terms, unification and the trail: the bottom layer of the QuLog engine.

Representation (chosen for speed in CPython):

* atoms are interned :class:`Atom` objects, so equality is identity;
* numbers are Python ``int`` (unbounded) and ``float``; strings are Python ``str``;
* compound terms are :class:`Struct` (functor name and a tuple of arguments); lists are
  cons cells ``Struct('.', (Head, Tail))`` ending in the atom ``[]``; tuples are
  ``Struct('()', items)``;
* variables are :class:`Var` objects whose ``ref`` is ``None`` while unbound.  Binding
  records the variable on a trail (a list); backtracking undoes back to a mark.

Unification is iterative (an explicit stack), so deep terms never hit Python's recursion
limit, and it has the occurs check: a variable is never bound to a compound term that
contains it, so ``X = f(X)`` fails rather than building a cyclic term (which no printer,
copier or comparison could finish).  Every term is therefore a finite tree.
"""

from __future__ import annotations

import math
import re
from typing import Iterable, Union


class Atom:
    __slots__ = ("name", "__weakref__")
    _table: dict[str, "Atom"] = {}
    name: str

    def __new__(cls, name: str) -> "Atom":
        atom = cls._table.get(name)
        if atom is None:
            atom = object.__new__(cls)
            atom.name = name
            cls._table[name] = atom
        return atom

    def __repr__(self) -> str:
        return f"Atom({self.name!r})"

    def __reduce__(self) -> tuple[type, tuple[str]]:
        return (Atom, (self.name,))

    def __lt__(self, other: "Atom") -> bool:
        return self.name < other.name


class Struct:
    __slots__ = ("name", "args", "_hash")

    def __init__(self, name: str, args: tuple["Term", ...]) -> None:
        self.name = name
        self.args = args
        self._hash: int | None = None

    def __eq__(self, other: object) -> bool:
        """Structural equality (meant for ground terms: facts, table keys)."""
        return self is other or (type(other) is Struct and same_pairs([(self, other)]))

    def __hash__(self) -> int:
        """Structural, and the same for equal terms however they were built: each
        compound's hash is computed from its arguments' (and kept), bottom up, so a term
        that shares subterms (a DAG) is hashed in time linear in its size."""
        h = self._hash
        if h is not None:
            return h
        stack: list[tuple[Struct, bool]] = [(self, False)]
        while stack:
            node, ready = stack.pop()
            if not ready:
                if node._hash is None:
                    stack.append((node, True))
                    stack.extend((a, False) for a in node.args
                                 if type(a) is Struct and a._hash is None)
                continue
            if node._hash is not None:
                continue
            parts: list[object] = [node.name, len(node.args)]
            for a in node.args:
                ta = type(a)
                if ta is Struct:
                    parts.append(a._hash)  # type: ignore[union-attr]
                elif ta is Var:
                    parts.append(id(a))
                else:
                    parts.append(ta)
                    parts.append(a)
            node._hash = hash(tuple(parts))
        assert self._hash is not None
        return self._hash

    def __repr__(self) -> str:
        return f"Struct({self.name!r}, {self.args!r})"


class Var:
    __slots__ = ("ref", "name")

    def __init__(self, name: str | None = None) -> None:
        self.ref: Term | None = None
        self.name = name

    def __repr__(self) -> str:
        return f"Var({self.name or hex(id(self))})" if self.ref is None else f"Var->{self.ref!r}"


Term = Union[Atom, Struct, Var, int, float, str]

NIL = Atom("[]")
TRUE = Atom("true")
FALSE = Atom("false")
CONS = "."
TUPLE = "()"


# ---------------------------------------------------------------- binding
def same_pairs(pairs: list[tuple[object, object]], bound: bool = False,
               signed_zero: bool = False) -> bool:
    """Are the two terms of every pair the same node for node, types included (``1`` is
    not ``1.0``), a variable only itself?  With ``bound``, bound variables are followed
    first (``==``); without, a term is compared as it is built (``Struct.__eq__``, the
    runtime's shared answers).  With ``signed_zero``, ``-0.0`` is not ``0.0`` either (the
    runtime's sharing: one stands for the other only if nothing could tell them apart).
    ``pairs`` is consumed."""
    while pairs:
        a, b = pairs.pop()
        if bound:
            a, b = deref(a), deref(b)  # type: ignore[arg-type]
        if a is b:
            continue
        ta = type(a)
        if ta is not type(b):
            return False
        if ta is Struct:
            assert isinstance(a, Struct) and isinstance(b, Struct)
            if a.name != b.name or len(a.args) != len(b.args):
                return False
            pairs.extend(zip(a.args, b.args))
        elif ta is Var or a != b:
            return False
        elif signed_zero and ta is float and a == 0.0 \
                and math.copysign(1.0, a) != math.copysign(1.0, b):  # type: ignore[arg-type]
            return False
    return True


def deref(t: Term) -> Term:
    while type(t) is Var:
        r = t.ref
        if r is None:
            return t
        t = r
    return t


def undo(trail: list[Var], mark: int) -> None:
    """Unbind the variables bound since ``mark`` (a length of the trail) and drop them
    from the trail."""
    if len(trail) > mark:
        for v in trail[mark:]:
            v.ref = None
        del trail[mark:]


def unify(a: Term, b: Term, trail: list[Var]) -> bool:
    """Unify ``a`` and ``b``, recording bindings on ``trail``.  On failure the caller undoes
    to its mark (partial bindings may remain until then)."""
    stack = [(a, b)]
    pop = stack.pop
    while stack:
        a, b = pop()
        while type(a) is Var and a.ref is not None:
            a = a.ref
        while type(b) is Var and b.ref is not None:
            b = b.ref
        if a is b:
            continue
        ta = type(a)
        tb = type(b)
        if ta is Var:
            if tb is Struct and occurs(a, b):  # type: ignore[arg-type]
                return False
            a.ref = b  # type: ignore[union-attr]
            trail.append(a)  # type: ignore[arg-type]
            continue
        if tb is Var:
            if ta is Struct and occurs(b, a):  # type: ignore[arg-type]
                return False
            b.ref = a  # type: ignore[union-attr]
            trail.append(b)  # type: ignore[arg-type]
            continue
        if ta is Struct:
            if tb is not Struct or a.name != b.name or len(a.args) != len(b.args):  # type: ignore[union-attr]
                return False
            stack.extend(zip(a.args, b.args))  # type: ignore[union-attr]
            continue
        if ta is not tb or a != b:
            return False
    return True


def occurs(v: Var, t: Term) -> bool:
    """Does the unbound variable ``v`` occur in ``t`` (the occurs check)?  ``t`` may be a
    bound variable: its value is searched (a variable bound to ``f(v)`` holds ``v``)."""
    while type(t) is Var:
        if t is v:
            return True
        r = t.ref
        if r is None:
            return False
        t = r
    if type(t) is not Struct:
        return False
    stack: list[Term] = [t]
    pop = stack.pop
    push = stack.extend
    n = 0
    seen: set[int] | None = None
    while stack:
        x = pop()
        while type(x) is Var:
            if x is v:
                return True
            r = x.ref
            if r is None:
                break
            x = r
        if type(x) is Struct:
            n += 1
            if n > _DAG_AFTER:
                if seen is None:
                    seen = set()
                if id(x) in seen:
                    continue
                seen.add(id(x))
            push(x.args)
    return False


# ---------------------------------------------------------------- lists and inspection
def make_list(items: Iterable[Term], tail: Term = NIL) -> Term:
    out = tail
    for item in reversed(list(items)):
        out = Struct(CONS, (item, out))
    return out


def list_items(t: Term) -> list[Term] | None:
    """The elements of a proper list, or ``None`` if ``t`` is not one (iteratively)."""
    out = []
    t = deref(t)
    while type(t) is Struct and t.name == CONS and len(t.args) == 2:
        out.append(t.args[0])
        t = deref(t.args[1])
    return out if t is NIL else None


_DAG_AFTER = 256
"""Term walks visit this many compound terms before they start remembering the ones they
have seen: a term that shares subterms (`X1 = f(X0, X0), X2 = f(X1, X1), ...`) is walked
in time linear in its size, not exponential, and small terms pay nothing for it."""


def is_ground(t: Term) -> bool:
    stack = [t]
    n = 0
    seen: set[int] | None = None
    while stack:
        x = deref(stack.pop())
        tx = type(x)
        if tx is Var:
            return False
        if tx is Struct:
            n += 1
            if n > _DAG_AFTER:
                if seen is None:
                    seen = set()
                if id(x) in seen:
                    continue
                seen.add(id(x))
            stack.extend(x.args)  # type: ignore[union-attr]
    return True


def index_key(t: Term) -> Term | None:
    """``t`` (dereferenced) as a key of a fact table's index: None when it is not ground;
    itself when no variable occurs in it; else a copy with every bound variable replaced by
    its value (``f(X)`` with ``X = 1`` neither hashes nor compares equal to the row
    ``f(1)``: a variable hashes by identity and ``==`` on terms does not follow
    bindings)."""
    t = deref(t)
    if type(t) is not Struct:
        return None if type(t) is Var else t
    stack: list[Term] = [t]
    n = 0
    bound = False
    seen: set[int] | None = None
    while stack:
        x = stack.pop()
        tx: type = type(x)
        if tx is Var:
            bound = True
            x = deref(x)
            tx = type(x)
            if tx is Var:
                return None
        if tx is Struct:
            n += 1
            if n > _DAG_AFTER:
                if seen is None:
                    seen = set()
                if id(x) in seen:
                    continue
                seen.add(id(x))
            stack.extend(x.args)  # type: ignore[union-attr]
    return resolve(t) if bound else t


def resolve(t: Term) -> Term:
    """A copy of ``t`` with every bound variable replaced by its value (iterative)."""
    t = deref(t)
    if type(t) is not Struct:
        return t
    # post-order rebuild with an explicit stack; a subterm shared by several parents (the
    # same object twice, as `X = g(1), Y = f(X, X)` makes) is rebuilt once and stays shared
    result: dict[int, Term] = {}
    stack: list[tuple[Struct, bool]] = [(t, False)]
    while stack:
        node, expanded = stack.pop()
        if expanded:
            args = []
            for a in node.args:
                a = deref(a)
                args.append(result[id(a)] if type(a) is Struct else a)
            result[id(node)] = Struct(node.name, tuple(args))
            continue
        if id(node) in result:
            continue
        stack.append((node, True))
        for a in node.args:
            a = deref(a)
            if type(a) is Struct:
                stack.append((a, False))
    return result[id(t)]


def variables(t: Term) -> list[Var]:
    seen: dict[int, Var] = {}
    stack = [t]
    while stack:
        x = deref(stack.pop())
        if type(x) is Var:
            seen.setdefault(id(x), x)
        elif type(x) is Struct:
            stack.extend(reversed(x.args))
    return list(seen.values())


# ---------------------------------------------------------------- text
_PLAIN = re.compile(r"[a-z][A-Za-z0-9_]*\Z")
_HANDLE = re.compile(r"([a-z][A-Za-z0-9_]*:)?[a-z][A-Za-z0-9_]*@[A-Za-z0-9_]+(\.[A-Za-z0-9_]+)*\Z")
_KEYWORDS = frozenset("""def resource percept durative discrete tel_percept tel_action tel
tel_start tel_atomic task_start task_atomic rel fun act dyn while or_while until commit_while
min min_time wait repeat for to not once exists forall in mod""".split())


def _atom_text(name: str) -> str:
    if (_PLAIN.match(name) and name not in _KEYWORDS) or name == "[]" or _HANDLE.match(name):
        return name
    return "'" + name.replace("\\", "\\\\").replace("'", "\\'").replace("\n", "\\n") + "'"


def _str_text(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'


def _num_text(n: int | float) -> str:
    if isinstance(n, int):
        try:
            return str(n)
        except ValueError:  # over Python's digit limit: a computed number is printed whole
            import sys
            old = sys.get_int_max_str_digits()
            sys.set_int_max_str_digits(0)
            try:
                return str(n)
            finally:
                sys.set_int_max_str_digits(old)
    text = repr(n)
    mantissa, e, exp = text.partition("e")
    if "." not in mantissa and mantissa not in ("inf", "-inf", "nan"):
        mantissa += ".0"
    return mantissa + (("e" + exp) if e else "")


def term_text(t: Term, names: dict[int, str] | None = None, limit: int = 100_000) -> str:
    """Program syntax for a term (iterative, so any depth prints)."""
    out: list[str] = []
    names = names if names is not None else {}
    stack: list[object] = [t]
    while stack:
        if len(out) > limit:
            out.append("...")
            break
        x = stack.pop()
        if type(x) is _Lit:
            out.append(x.text)
            continue
        x = deref(x)  # type: ignore[arg-type]
        tx = type(x)
        if isinstance(x, Atom):
            out.append(_atom_text(x.name))
        elif tx is Var:
            name = names.get(id(x))
            if name is None:
                name = names[id(x)] = f"_G{len(names)}"
            out.append(name)
        elif tx is str:
            out.append(_str_text(x))  # type: ignore[arg-type]
        elif tx is int or tx is float:
            out.append(_num_text(x))  # type: ignore[arg-type]
        elif tx is Struct:
            s: Struct = x  # type: ignore[assignment]
            if s.name == CONS and len(s.args) == 2:
                items: list[object] = []
                cur: Term = s
                while type(cur) is Struct and cur.name == CONS and len(cur.args) == 2:
                    items.append(cur.args[0])
                    cur = deref(cur.args[1])
                seq: list[object] = [_Lit("[")]
                for i, item in enumerate(items):
                    if i:
                        seq.append(_Lit(", "))
                    seq.append(item)
                if cur is not NIL:
                    seq.append(_Lit(", .."))
                    seq.append(cur)
                seq.append(_Lit("]"))
                stack.extend(reversed(seq))
            else:
                # a functor is read as a call even when it is a keyword (`wait(...)`)
                fname = s.name if _PLAIN.match(s.name) else _atom_text(s.name)
                head = "(" if s.name == TUPLE else "{" if s.name == "{}" else fname + "("
                seq = [_Lit(head)]
                for i, a in enumerate(s.args):
                    if i:
                        seq.append(_Lit(", "))
                    seq.append(a)
                seq.append(_Lit("}" if s.name == "{}" else ")"))
                stack.extend(reversed(seq))
        else:
            out.append(repr(x))
    return "".join(out)


def terms_text(terms: Iterable[Term]) -> list[str]:
    """Program syntax for several terms that share variables (for messages): one naming
    across all of them, each variable by its source name where it has a distinct one."""
    terms = list(terms)
    names: dict[int, str] = {}
    used: set[str] = set()
    for t in terms:
        for v in variables(t):
            if v.name and v.name != "_" and not v.name.startswith("_") and v.name not in used:
                names[id(v)] = v.name
                used.add(v.name)
    n = 0
    for t in terms:
        for v in variables(t):
            if id(v) not in names:
                while f"_G{n}" in used:
                    n += 1
                names[id(v)] = f"_G{n}"
                used.add(f"_G{n}")
    return [term_text(t, names) for t in terms]


class _Lit:
    __slots__ = ("text",)

    def __init__(self, text: str) -> None:
        self.text = text
