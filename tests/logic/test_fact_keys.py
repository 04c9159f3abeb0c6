"""A fact table looked up by a compound argument with a bound variable inside (`f(X)` once
`X = 1`) finds the rows of its value (`f(1)`), on both back ends, in every way a table is
asked: a call in a query, a call in a relation's body, `not`, and a two-argument call
bound on either side.  (The index key was the term as built: a variable hashes by identity
and `==` on terms does not follow bindings, so `s(X) & on(f(X), Y)` had no answer and
`not on(f(X), _)` held.)"""

from __future__ import annotations

import pytest

from teleor.lang.parser import parse, parse_query
from teleor.logic.compile import Database, FactTable
from teleor.logic.solve import Query
from teleor.logic.terms import Atom, Struct

PROGRAM = """\
pf(X, Y) <= on(f(X), Y)
nf(X) <= not on(f(X), _)
po(X, Y) <= on(Y, f(X))
p3(X, Z) <= at(g(X, h(X)), Z, c)
"""

FACTS = {
    ("on", 2): FactTable([(Struct("f", (1,)), Atom("a")), (Atom("b"), Struct("f", (2,)))]),
    ("s", 1): FactTable([(1,), (2,)]),
    ("at", 3): FactTable([(Struct("g", (1, Struct("h", (1,)))), Atom("z"), Atom("c"))]),
}

CASES = [
    ("s(X) & on(f(X), Y)", ["X = 1, Y = a"]),
    ("s(X) & pf(X, Y)", ["X = 1, Y = a"]),
    ("s(X) & nf(X)", ["X = 2"]),
    ("s(X) & on(Y, f(X))", ["X = 2, Y = b"]),
    ("s(X) & po(X, Y)", ["X = 2, Y = b"]),
    ("s(X) & p3(X, Z)", ["X = 1, Z = z"]),
    ("s(X) & at(g(X, h(X)), Z, c)", ["X = 1, Z = z"]),
    ("pf(1, Y)", ["Y = a"]),
]


@pytest.mark.parametrize("generate", [True, False], ids=["generated", "closures"])
@pytest.mark.parametrize("query, expected", CASES)
def test_a_bound_variable_inside_a_compound_argument_finds_its_rows(
        generate: bool, query: str, expected: list[str]) -> None:
    db = Database.load(parse(PROGRAM), generate=generate)
    q = Query(db, parse_query(query))
    assert [a.text() for a in q.answers(FACTS, limit=10)] == expected
    assert q.holds(FACTS) is bool(expected)
