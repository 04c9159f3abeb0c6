"""The generated Python source of compiled relations against the reference closures
(``Database.load(..., generate=False)``): the same answers in the same order, or the same
evaluation error, on seeded programs with nested compound heads, head subterms repeated in
the body, calls with unbound arguments and recursive list relations."""

from __future__ import annotations

import pytest

from teleor.lang.parser import parse, parse_query
from teleor.logic.builtins import EvalError
from teleor.logic.compile import Database
from teleor.logic.solve import Query
from teleor.logic.terms import Struct
from tests.fuzz.progs import program
from tests.logic.helpers import facts

LIMIT = 25


def outcome(db: Database, text: str, given: dict) -> tuple[list[str], bool]:
    """The first LIMIT answers' texts, and whether an evaluation error ended the search."""
    got: list[str] = []
    try:
        for answer in Query(db, parse_query(text)).answers(given, limit=LIMIT):
            got.append(answer.text())
    except EvalError:
        return got, True
    return got, False


def check_seed(seed: int) -> int:
    gp = program(seed)
    prog = parse(gp.source)
    fast = Database.load(prog)
    ref = Database.load(prog, generate=False)
    assert not fast.codegen_fallbacks, fast.codegen_fallbacks
    generated = sum(getattr(p.solve, "__name__", "") == "solve" and
                    "generate" not in repr(p.solve) for p in fast.preds.values())
    given = facts(*[
        t for name, items in gp.dynamic.items() for item in items
        for t in [_fact(f"{name}({item})")]])
    for q in gp.queries:
        a, a_err = outcome(fast, q, given)
        b, b_err = outcome(ref, q, given)
        if a_err or b_err:   # runaway recursion: the depth at which it stops may differ
            short, long_ = (a, b) if len(a) <= len(b) else (b, a)
            assert long_[:len(short)] == short, (gp.source, q, a, b)
        else:
            assert a == b, (gp.source, q, a, b)
    return generated


def _fact(text: str) -> Struct:
    from teleor.facts import term_of
    db = Database.load(parse(""))
    t = term_of(parse_query(text), db)  # type: ignore[arg-type]
    assert isinstance(t, Struct)
    return t


def test_the_issue_case_nested_head_reused_with_an_unbound_argument() -> None:
    prog = parse("t(_)\ns(f(_, g(B))) <= t(g(B))\n")
    for db in (Database.load(prog), Database.load(prog, generate=False)):
        assert outcome(db, "s(L)", {}) == (["L = f(_G0, g(_G1))"], False)


def test_a_guard_over_a_recursive_list_relation() -> None:
    src = ("on(1, 2)\non(2, 3)\non(3, t)\n"
           "stack([B]) <= on(B, t)\nstack([A, B, ..R]) <= on(A, B) & stack([B, ..R])\n")
    db = Database.load(parse(src))
    got, err = outcome(db, "stack(L) & L = [_, _, .._]", {})
    assert not err and sorted(got) == ["L = [1, 2, 3]", "L = [2, 3]"]


@pytest.mark.parametrize("seed", range(150))
def test_generated_code_agrees_with_the_closures(seed: int) -> None:
    check_seed(seed)


@pytest.mark.slow
def test_generated_code_agrees_with_the_closures_thousands() -> None:
    for seed in range(1000, 6000):
        check_seed(seed)


def test_a_slot_first_met_in_a_negated_call_of_a_missing_table_exists_afterwards() -> None:
    # found by the slow suite (seed 1292): `not u(.., X)` with no `u` facts left X unbuilt
    prog = parse("pf(f([Z], (_, Y)))\nr1([])\nr1([H, ..T]) <= pf(H) & r1(T)\n"
                 "s0(W) <= not u([c, ..Z], X) & r1(X)\n")
    for db in (Database.load(prog), Database.load(prog, generate=False)):
        assert outcome(db, "s0(Q)", {})[0][:2] == ["true", "true"]


def test_a_head_match_that_would_build_a_cyclic_term_fails_on_both_back_ends() -> None:
    # found by the slow suite (seed 2037): `s0(Q3, g(Q1), Q1)` against a head that binds a
    # variable and then builds a compound holding it; the generated code's occurs check
    # looked only at slots set before and built a cyclic term (memory ran out)
    check_seed(2037)
