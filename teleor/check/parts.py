"""The parts a compound term is built of, for the checker's walks over terms (the names
pass and the modes pass both descend through calls, lists and tuples the same way)."""

from __future__ import annotations

from typing import assert_never

from teleor.lang import ast as A

Compound = A.Call | A.ListExpr | A.TupleExpr | A.SetExpr


def term_parts(x: Compound) -> tuple[A.Expr, ...]:
    """A call's arguments; a list's items, then its tail (``[H, ..T]``); a tuple's or a
    set's items."""
    match x:
        case A.Call():
            return x.args
        case A.ListExpr():
            return x.items if x.tail is None else (*x.items, x.tail)
        case A.TupleExpr() | A.SetExpr():
            return x.items
        case _:
            assert_never(x)
