"""Built-in arithmetic, comparison, list relations and type membership.

Relations here are Python generators over argument terms; functions are Python callables
on ground values.  Everything raises :class:`EvalError` (never a Python exception) for a
use that cannot be evaluated, naming what was wrong.
"""

from __future__ import annotations

import math
from typing import Any, Callable, Iterator, Mapping, Sequence

from teleor.diagnostics import Span
from teleor.lang import ast as A
from teleor.logic.terms import (CONS, FALSE, TRUE, TUPLE, Atom, Struct, Term, Var, deref,
                                is_ground, list_items, make_list, same_pairs, term_text, terms_text,
                                undo, unify)
from teleor.model import BASE_TYPES, Model
from teleor.model.lattice import CODE_NAMING_TYPES, builtin_types
from teleor.model import OPEN_TYPES as MODEL_OPEN_TYPES


class EvalError(Exception):
    """A runtime fault in inference: the message names the call and the span locates it."""

    def __init__(self, message: str, span: Span | None = None) -> None:
        super().__init__(message)
        self.message = message
        self.span = span


def num(value: Term, what: str, span: Span | None) -> int | float:
    value = deref(value)
    t = type(value)
    if t is int or t is float:
        return value  # type: ignore[return-value]
    if t is Var:
        raise EvalError(f"{what} is unbound where a number is needed", span)
    raise EvalError(f"{what} is `{term_text(value)}`, not a number", span)


# ---------------------------------------------------------------- arithmetic
def arith(op: str, a: Term, b: Term, span: Span | None) -> Term:
    if op == "++":
        a, b = deref(a), deref(b)
        if type(a) is str and type(b) is str:
            return a + b
        raise EvalError(f"`++` joins two strings, not `{term_text(a)}` and `{term_text(b)}`", span)
    if op == "<>":
        la, lb = list_items(a), list_items(b)
        if la is None or lb is None:
            raise EvalError(f"`<>` appends two lists, not `{term_text(a)}` and `{term_text(b)}`",
                            span)
        return make_list(la + lb)
    if op in ("union", "diff", "inter"):
        from teleor.logic.qulog import set_op
        return set_op(op, a, b, span)
    x = num(a, "the left operand of `" + op + "`", span)
    y = num(b, "the right operand of `" + op + "`", span)
    if op == "+":
        return x + y
    if op == "-":
        return x - y
    if op == "*":
        return x * y
    if op == "/":
        if y == 0:
            raise EvalError(f"division by zero: `{term_text(a)} / {term_text(b)}`", span)
        if type(x) is int and type(y) is int:
            q, r = divmod(x, y)
            return q if r == 0 else x / y
        return x / y
    if op == "mod":
        if type(x) is not int or type(y) is not int:
            raise EvalError(f"`mod` needs two integers, not `{term_text(a)} mod {term_text(b)}`",
                            span)
        if y == 0:
            raise EvalError(f"division by zero: `{term_text(a)} mod 0`", span)
        return x % y
    if op in _INT_OPS:
        if type(x) is not int or type(y) is not int:
            raise EvalError(f"`{op}` needs two integers, not `{term_text(a)} {op} "
                            f"{term_text(b)}`", span)
        if op in ("//", "rem") and y == 0:
            raise EvalError(f"division by zero: `{term_text(a)} {op} 0`", span)
        return _INT_OPS[op](x, y)
    if op == "**":
        if type(x) is int and type(y) is int and y > 0 and x.bit_length() * y > 4_000_000:
            raise EvalError(f"`{term_text(a)} ** {term_text(b)}` is too large", span)
        try:
            out = x ** y
        except (OverflowError, ZeroDivisionError) as err:
            raise EvalError(f"`{term_text(a)} ** {term_text(b)}` cannot be evaluated: {err}",
                            span) from None
        if type(out) is complex:
            raise EvalError(f"`{term_text(a)} ** {term_text(b)}` is not a real number", span)
        return out
    raise EvalError(f"unknown operator `{op}`", span)


def _int_div(x: int, y: int) -> int:
    q = abs(x) // abs(y)          # towards zero, as QuLog's `//`
    return q if (x >= 0) == (y >= 0) else -q


def _shift(x: int, y: int, left: bool) -> int:
    if y < 0 or y > 4096:
        raise EvalError(f"a shift by {y} bits is out of range")
    return x << y if left else x >> y


_INT_OPS: dict[str, Callable[[int, int], int]] = {
    "//": _int_div,
    "rem": lambda x, y: x - y * _int_div(x, y),
    "<<": lambda x, y: _shift(x, y, True),
    ">>": lambda x, y: _shift(x, y, False),
    "/\\": lambda x, y: x & y,
    "\\/": lambda x, y: x | y,
}


def _round(x: int | float) -> int:
    return int(math.floor(x + 0.5)) if x >= 0 else -int(math.floor(-x + 0.5))


def _checked(fn: Callable[..., Any], name: str) -> Callable[..., Term]:
    def call(*args: Term) -> Term:
        try:
            out = fn(*args)
        except (ValueError, OverflowError, ZeroDivisionError) as err:
            raise EvalError(f"`{name}` cannot be evaluated here: {err}") from None
        return out  # type: ignore[no-any-return]
    return call


BUILTIN_FUNCTIONS: dict[tuple[str, int], Callable[..., Term]] = {
    ("abs", 1): _checked(abs, "abs"),
    ("min", 2): _checked(min, "min"),
    ("max", 2): _checked(max, "max"),
    ("sqrt", 1): _checked(math.sqrt, "sqrt"),
    ("exp", 1): _checked(math.exp, "exp"),
    ("log", 1): _checked(math.log, "log"),
    ("sin", 1): _checked(math.sin, "sin"),
    ("cos", 1): _checked(math.cos, "cos"),
    ("tan", 1): _checked(math.tan, "tan"),
    ("atan2", 2): _checked(math.atan2, "atan2"),
    ("asin", 1): _checked(math.asin, "asin"),
    ("acos", 1): _checked(math.acos, "acos"),
    ("atan", 1): _checked(math.atan, "atan"),
    ("round", 1): _checked(_round, "round"),
    ("floor", 1): _checked(math.floor, "floor"),
    ("ceiling", 1): _checked(math.ceil, "ceiling"),
    ("truncate", 1): _checked(math.trunc, "truncate"),
    ("float", 1): _checked(float, "float"),
}


def compare_values(op: str, a: Term, b: Term, span: Span | None) -> bool:
    a, b = deref(a), deref(b)
    if type(a) is str and type(b) is str:
        x: Any = a
        y: Any = b
    elif type(a) is Atom and type(b) is Atom:
        x, y = a.name, b.name
    else:
        x = num(a, f"the left side of `{op}`", span)
        y = num(b, f"the right side of `{op}`", span)
    if op == "<":
        return bool(x < y)
    if op == "=<":
        return bool(x <= y)
    if op == ">":
        return bool(x > y)
    if op == ">=":
        return bool(x >= y)
    if op == "=:=":
        return bool(x == y)
    if op == "=\\=":
        return bool(x != y)
    raise EvalError(f"unknown comparison `{op}`", span)


def order_compare(op: str, a: Term, b: Term) -> bool:
    """``@<``, ``@=<``, ``@>``, ``@>=``: the standard order of terms."""
    x, y = _order_key(a), _order_key(b)
    return {"@<": x < y, "@=<": x <= y, "@>": x > y, "@>=": x >= y}[op]


def identical(a: Term, b: Term) -> bool:
    """``==``: the same term without binding anything (numbers must agree in type)."""
    return same_pairs([(a, b)], bound=True)


# ---------------------------------------------------------------- standard order
def _order_key(t: Term) -> tuple[Any, ...]:
    t = deref(t)
    tt = type(t)
    if tt is Var:
        return (0, id(t))
    if tt is int or tt is float:
        return (1, t)
    if tt is Atom:
        return (2, t.name)  # type: ignore[union-attr]
    if tt is str:
        return (3, t)
    assert isinstance(t, Struct)
    return (4, len(t.args), t.name, tuple(_order_key(a) for a in t.args))


# ---------------------------------------------------------------- list relations
ONE: tuple[None] = (None,)


def _unify_once(a: Term, b: Term, trail: list[Var]) -> Iterator[None]:
    mark = len(trail)
    if unify(a, b, trail):
        yield
    undo(trail, mark)


def rel_member(args: Sequence[Term], trail: list[Var], span: Span | None) -> Iterator[None]:
    x, lst = args
    cur = deref(lst)
    while type(cur) is Struct and cur.name == CONS and len(cur.args) == 2:
        mark = len(trail)
        if unify(x, cur.args[0], trail):
            yield
        undo(trail, mark)
        cur = deref(cur.args[1])
    if type(cur) is Var:
        raise EvalError("`in` needs a list, but its tail is unbound", span)


def rel_length(args: Sequence[Term], trail: list[Var], span: Span | None) -> Iterator[None]:
    lst, n = args
    items = list_items(lst)
    if items is not None:
        return _unify_once(n, len(items), trail)
    count = deref(n)
    if type(count) is int and count >= 0:
        return _unify_once(lst, make_list([Var() for _ in range(count)]), trail)
    shown = terms_text((lst, n))
    raise EvalError(f"length({shown[0]}, {shown[1]}) needs a list or a count", span)


def _ground_list(t: Term, who: str, span: Span | None) -> list[Term]:
    items = list_items(t)
    if items is None:
        raise EvalError(f"{who} needs a list, not `{term_text(t)}`", span)
    return items


def rel_reverse(args: Sequence[Term], trail: list[Var], span: Span | None) -> Iterator[None]:
    items = _ground_list(args[0], "reverse", span)
    return _unify_once(args[1], make_list(reversed(items)), trail)


def rel_sort(args: Sequence[Term], trail: list[Var], span: Span | None) -> Iterator[None]:
    items = _ground_list(args[0], "sort", span)
    seen: dict[tuple[Any, ...], Term] = {}
    for item in items:
        seen.setdefault(_order_key(item), item)
    return _unify_once(args[1], make_list(seen[k] for k in sorted(seen)), trail)


def rel_msort(args: Sequence[Term], trail: list[Var], span: Span | None) -> Iterator[None]:
    items = _ground_list(args[0], "msort", span)
    return _unify_once(args[1], make_list(sorted(items, key=_order_key)), trail)


def rel_sum(args: Sequence[Term], trail: list[Var], span: Span | None) -> Iterator[None]:
    items = _ground_list(args[0], "sum", span)
    total: int | float = 0
    for item in items:
        total += num(item, "an element of the list given to sum", span)
    return _unify_once(args[1], total, trail)


def rel_nth(args: Sequence[Term], trail: list[Var], span: Span | None) -> Iterator[None]:
    """``nth(I, List, Elem)``: Elem is element I (counting from 1) of List."""
    index, lst, elem = args
    items = _ground_list(lst, "nth", span)
    i = deref(index)
    if type(i) is int:
        if 1 <= i <= len(items):
            yield from _unify_once(elem, items[i - 1], trail)
        return
    for k, item in enumerate(items, start=1):
        mark = len(trail)
        if unify(index, k, trail) and unify(elem, item, trail):
            yield
        undo(trail, mark)


def rel_last(args: Sequence[Term], trail: list[Var], span: Span | None) -> Iterator[None]:
    items = _ground_list(args[0], "last", span)
    if items:
        yield from _unify_once(args[1], items[-1], trail)


def rel_append(args: Sequence[Term], trail: list[Var], span: Span | None) -> Iterator[None]:
    """``append(A, B, C)``: with A a list, or with C a list (every split, in order)."""
    a, b, c = args
    la = list_items(a)
    if la is not None:
        yield from _unify_once(c, make_list(la, b), trail)
        return
    lc = list_items(c)
    if lc is None:
        raise EvalError("append needs its first or its third argument to be a list", span)
    for k in range(len(lc) + 1):
        mark = len(trail)
        if unify(a, make_list(lc[:k]), trail) and unify(b, make_list(lc[k:]), trail):
            yield
        undo(trail, mark)


BuiltinRel = Callable[[Sequence[Term], list[Var], "Span | None"], Iterator[None]]

LIST_RELATIONS: dict[tuple[str, int], BuiltinRel] = {
    ("member", 2): rel_member,
    ("length", 2): rel_length,
    ("reverse", 2): rel_reverse,
    ("sort", 2): rel_sort,
    ("msort", 2): rel_msort,
    ("sum", 2): rel_sum,
    ("nth", 3): rel_nth,
    ("last", 2): rel_last,
    ("append", 3): rel_append,
}


# ---------------------------------------------------------------- types
# (the type names and definitions are the model's: teleor.model)
BUILTIN_TYPES = BASE_TYPES
OPEN_TYPES = MODEL_OPEN_TYPES           # ("term" among them: anything)


class TypeTable:
    """Membership of run-time values in the program's types, for ``type(X, T)`` and percept
    checking: the definitions are the model's (:attr:`teleor.model.Model.type_defs`)."""

    def __init__(self, defs: Mapping[str, A.TypeDef]) -> None:
        self.defs = dict(defs)

    @staticmethod
    def from_program(prog: A.Program) -> "TypeTable":
        return TypeTable.from_model(Model.of(prog))

    @staticmethod
    def from_model(model: Model) -> "TypeTable":
        # the program's types, and TeleoR 1.0's own that programs use undefined
        return TypeTable({**builtin_types().defs, **model.type_defs})

    def is_type(self, name: str) -> bool:
        return name in self.defs or name in BUILTIN_TYPES or name in OPEN_TYPES

    def member(self, value: Term, t: A.TypeExpr, depth: int = 0) -> bool:
        """Is the ground term ``value`` of type ``t``?"""
        if depth > 50:
            return False
        value = deref(value)
        if isinstance(t, A.TypeName):
            n = t.name
            if n in OPEN_TYPES and n not in ("pedro_handle", "agent_handle") \
                    and n not in self.defs:   # (a program's own `message` type decides)
                return True
            if n == "nat":
                return type(value) is int and value >= 0
            if n == "int":
                return type(value) is int
            if n == "num":
                return type(value) in (int, float)
            if n == "atom":
                return type(value) is Atom
            if n == "string":
                return type(value) is str
            if n == "bool":
                return value is TRUE or value is FALSE
            if n in ("pedro_handle", "agent_handle"):
                return type(value) is Atom and "@" in value.name
            if n == "list":
                return list_items(value) is not None
            td = self.defs.get(n)
            if td is None:
                return type(value) is Atom and value.name == n
            if isinstance(td.body, A.Range):
                return type(value) is int and td.body.lo <= value <= td.body.hi
            return any(self._alt_member(value, alt, depth + 1) for alt in td.body.items)
        if isinstance(t, A.TypeConst):
            return type(value) is type(t.value) and value == t.value
        if isinstance(t, (A.TypeVar, A.CodeType)):
            return True                   # a type parameter, or a relation / function value
        if isinstance(t, A.TypeApp):
            if t.name in CODE_NAMING_TYPES and t.name not in self.defs:
                return True               # a type's or a code's name
            if t.name == "list" and len(t.args) == 1:
                items = list_items(value)
                return items is not None and all(self.member(i, t.args[0], depth + 1) for i in items)
            if t.name == "set" and len(t.args) == 1:
                return type(value) is Struct and value.name == "{}" and all(
                    self.member(i, t.args[0], depth + 1) for i in value.args)
            td = self.defs.get(t.name)
            if td is not None and td.params:      # an instance of a polymorphic type
                return self.member(value, A.TypeName(t.name), depth + 1)
            return (type(value) is Struct and value.name == t.name
                    and len(value.args) == len(t.args)
                    and all(self.member(v, a, depth + 1)
                            for v, a in zip(value.args, t.args)))
        if isinstance(t, A.TupleType):
            return (type(value) is Struct and value.name == TUPLE
                    and len(value.args) == len(t.items)
                    and all(self.member(v, a, depth + 1)
                            for v, a in zip(value.args, t.items)))
        return False

    def _alt_member(self, value: Term, alt: A.TypeExpr, depth: int) -> bool:
        if isinstance(alt, A.TypeName) and not self.is_type(alt.name):
            return type(value) is Atom and value.name == alt.name
        if isinstance(alt, A.TypeApp) and alt.name != "list" and not self.is_type(alt.name):
            # a constructor alternative: name(arg types)
            return (type(value) is Struct and value.name == alt.name
                    and len(value.args) == len(alt.args)
                    and all(self.member(v, a, depth) for v, a in
                            zip(value.args, alt.args)))
        return self.member(value, alt, depth)

    def finite_set(self, name: str) -> frozenset[Term] | None:
        """The values of the finite type ``name`` as a set (memoised), or None."""
        memo = self.__dict__.get("_sets")
        if memo is None:
            memo = self.__dict__["_sets"] = {}
        try:
            return memo[name]  # type: ignore[no-any-return]
        except KeyError:
            vals = self.values(A.TypeName(name))
            out = memo[name] = None if vals is None or len(vals) > 100_000 else frozenset(vals)
            return out

    def values(self, t: A.TypeExpr, depth: int = 0) -> list[Term] | None:
        """Every value of a finite type, in declaration order, or ``None`` if infinite."""
        if depth > 50:
            return None
        if isinstance(t, A.TypeName):
            if t.name == "bool":
                return [TRUE, FALSE]
            td = self.defs.get(t.name)
            if td is None:
                return None if self.is_type(t.name) else [Atom(t.name)]
            if isinstance(td.body, A.Range):
                return list(range(td.body.lo, td.body.hi + 1))
            out: list[Term] = []
            for alt in td.body.items:
                if isinstance(alt, A.TypeName) and not self.is_type(alt.name):
                    out.append(Atom(alt.name))
                    continue
                if isinstance(alt, A.TypeConst):
                    out.append(alt.value)
                    continue
                vs = self.values(alt, depth + 1)
                if vs is None:
                    return None
                out.extend(v for v in vs if v not in out)
            return out
        return None

    def type_of_term(self, t: Term) -> A.TypeExpr | None:
        """The type named by a term: ``table`` or ``list(block)``."""
        t = deref(t)
        if type(t) is Atom:
            return A.TypeName(t.name)
        if type(t) is Struct and t.name != CONS:
            args: list[A.TypeExpr] = []
            for a in t.args:
                at = self.type_of_term(a)
                if at is None:
                    return None
                args.append(at)
            return A.TypeApp(t.name, tuple(args))
        return None


def rel_type(types: TypeTable, args: Sequence[Term], trail: list[Var],
             span: Span | None) -> Iterator[None]:
    value, tname = args
    tn = deref(tname)
    if type(tn) is Atom:  # the common case, `type(X, block)`: a scalar of a finite type
        v = deref(value)
        if type(v) in (Atom, int):
            fs = types.finite_set(tn.name)
            if fs is not None and types.is_type(tn.name):
                if v in fs:
                    yield
                return
    t = types.type_of_term(tname)
    if t is None:
        raise EvalError(f"type({term_text(value)}, {term_text(tname)}): "
                        f"`{term_text(tname)}` is not a type", span)
    if isinstance(t, A.TypeName) and not types.is_type(t.name):
        raise EvalError(f"type(_, {t.name}): `{t.name}` is not a declared type", span)
    v = deref(value)
    if type(v) in (Atom, int) and isinstance(t, A.TypeName):
        fs = types.finite_set(t.name)
        if fs is not None:                 # the common case: a scalar of a finite type
            if v in fs:
                yield
            return
    if is_ground(v):
        if types.member(v, t):
            yield
        return
    options = types.values(t)
    if options is None:
        raise EvalError(f"type({term_text(value)}, {term_text(tname)}) needs its first "
                        "argument bound: the type has too many values to list", span)
    for option in options:
        mark = len(trail)
        if unify(v, option, trail):
            yield
        undo(trail, mark)




def _register_qulog() -> None:
    """The string, term and set built-ins of the TeleoR 1.0 listing (teleor.logic.qulog)
    join the registry of built-in relations."""
    from teleor.logic.meta import RELATIONS
    from teleor.logic.qulog import QULOG_RELATIONS
    LIST_RELATIONS.update(QULOG_RELATIONS)
    LIST_RELATIONS.update(RELATIONS)


_register_qulog()
