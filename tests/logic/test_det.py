"""Deterministic entries (``Pred.det``, :func:`teleor.logic.codegen.generate_det`): a call
with one answer or none runs without a generator, a call that may have more says so (None)
and the generator answers; answers, their number and order, and errors stay those of the
closure interpreter (the reference semantics)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from teleor.lang.parser import parse, parse_query
from teleor.logic.builtins import EvalError
from teleor.logic.compile import Context, Database, FactTable
from teleor.logic.solve import Query
from teleor.logic.terms import Atom, Struct, Var, make_list, occurs, resolve, term_text

TOWER = (Path(__file__).parents[2] / "bench" / "tower.qlg").read_text()
"""The program bench/inference.py times."""


def on(rows: list[tuple[Any, Any]]) -> dict[tuple[str, int], FactTable]:
    return {("on", 2): FactTable(rows)}


def both(src: str) -> tuple[Database, Database]:
    prog = parse(src)
    return Database.load(prog), Database.load(prog, generate=False)


def answers(db: Database, text: str, facts: dict[tuple[str, int], FactTable]) -> list[str]:
    return [a.text() for a in Query(db, parse_query(text)).answers(facts, limit=50)]


def holds(db: Database, text: str, facts: dict[tuple[str, int], FactTable]) -> bool:
    return Query(db, parse_query(text)).holds(facts)


def test_the_occurs_check_looks_through_a_bound_variable() -> None:
    v, w = Var("V"), Var("W")
    w.ref = Struct("g", (v,))
    assert occurs(v, w)
    u = Var("U")
    u.ref = w
    assert occurs(v, u) and not occurs(Var("X"), u)


def test_the_relations_of_the_tower_program_get_an_entry() -> None:
    fast, ref = both(TOWER)
    assert all(p.det.__name__ == "det" for p in fast.preds.values())
    assert all(p.det.__name__ == "never_det" for p in ref.preds.values())


def test_one_answer_leaves_its_bindings_for_the_caller() -> None:
    fast, _ = both(TOWER)
    ctx = Context({})
    r = Var("R")
    args = (make_list([1, 2, 3]), r)
    assert fast.preds[("nrev", 2)].det(args, ctx) is True
    assert term_text(resolve(r)) == "[3, 2, 1]"
    assert ctx.depth == 0 and ctx.trail
    assert fast.preds[("nrev", 2)].det((make_list([1, 2]), make_list([1, 2])), Context({})) \
        is False


def test_a_call_that_may_have_several_answers_is_left_to_the_generator() -> None:
    fast, ref = both(TOWER)
    ctx = Context({})
    x = Var("X")
    # an unbound first argument: the index leaves both clauses of tab/1
    assert fast.preds[("tab", 1)].det((x,), ctx) is None
    assert not ctx.trail and ctx.depth == 0 and x.ref is None
    # facts of the relation's own name
    own = {("tab", 1): FactTable([(Atom("table3"),)])}
    assert fast.preds[("tab", 1)].det((Atom("table1"),), Context(own)) is None
    for db in (fast, ref):   # the clauses' answers, then the facts'
        assert answers(db, "tab(X)", own) == ["X = table1", "X = table2", "X = shared",
                                              "X = table3"]


def test_duplicate_rows_give_as_many_answers_on_both_back_ends() -> None:
    fast, ref = both(TOWER)
    rows = [(1, Atom("table1")), (2, 1), (2, 1), (3, 2)]
    ctx = Context(on(rows))
    # two candidate rows for on(2, 1): the entry cannot tell how many answers there are
    assert fast.preds[("sub_tower", 2)].det((make_list([2, 1]), Atom("table1")), ctx) is None
    assert not ctx.trail and ctx.depth == 0
    for db in (fast, ref):
        assert answers(db, "tower([3, 2, 1], table1)", on(rows)) == ["true", "true"]
        assert answers(db, "tower([3, 2, 1], T)", on(rows)) == ["T = table1", "T = table1"]
        assert holds(db, "tower([3, 2, 1], table1)", on(rows))
        assert not holds(db, "tower([2, 1], table1)", on(rows))   # 3 is on 2


@pytest.mark.parametrize("n", [1, 2, 10, 300])
def test_the_tower_guard_agrees_with_the_closures(n: int) -> None:
    fast, ref = both(TOWER)
    rows = [(1, Atom("table1"))] + [(i, i - 1) for i in range(2, n + 1)]
    down = ", ".join(str(i) for i in range(n, 0, -1))
    texts = [f"tower([{down}], table1)", f"tower([{down}], table2)",
             f"sub_tower([{down}], T)", "tower(L, table1)", f"clear({n})", "clear(1)"]
    if n <= 30:     # the reference closures nest a call level per element of nrev's list
        texts += [f"nrev([{down}], R)", f"app(X, Y, [{down}])"]
    for text in texts:
        got = answers(fast, text, on(rows))
        assert got == answers(ref, text, on(rows)), text
        assert holds(fast, text, on(rows)) == bool(got), text


def test_runaway_recursion_through_an_entry_stops_with_the_same_error() -> None:
    src = "loop(X) <= loop(X)\ndown(X) <= not down(X)\nwalk([_, ..T]) <= walk(T) & true\n"
    fast, ref = both(src)
    assert fast.preds[("loop", 1)].det.__name__ == "det"
    for text in ("loop(1)", "down(1)", "walk(L)"):
        msgs = []
        for db in (fast, ref):
            with pytest.raises(EvalError) as err:
                holds(db, text, {})
            msgs.append(str(err.value))
        assert msgs[0] == msgs[1] and "nested deeper" in msgs[0], text


def test_the_tower_guard_nested_past_the_depth_limit_fails_with_the_same_error() -> None:
    # sub_tower's entry counts its levels in a local (nothing it runs reads ctx.depth):
    # the limit still stops it at the same level, with the same message
    fast, ref = both(TOWER)
    n = 2100
    rows = [(1, Atom("table1"))] + [(i, i - 1) for i in range(2, n + 1)]
    down = ", ".join(str(i) for i in range(n, 0, -1))
    for text in (f"sub_tower([{down}], table1)", f"tower([{down}], table1)"):
        msgs = []
        for db in (fast, ref):
            with pytest.raises(EvalError) as err:
                holds(db, text, on(rows))
            msgs.append(str(err.value))
        assert msgs[0] == msgs[1] and "nested deeper than 2000 (in sub_tower/2)" in msgs[0]


@pytest.mark.parametrize("text", [
    "clear(1)", "clear(2)", "clear(2.0)", "clear(X)", "clear(f(1))", "clear(f(X))",
    "clear(table1)", "clear(7)", "tower(L, T)", "tower([2, 1], T)", "tower([2.0, 1], T)",
    "clear(B) & B = 2", "X = 2 & clear(X)", "sub_tower([2, 1 | T], table1)",
    "sub_tower([3, 2 | T], X)", "sub_tower([X, Y | T], table1)", "sub_tower(L, table1)",
    "sub_tower([2, f(1)], T)", "sub_tower([3, 2, 1, 0], T)", "sub_tower([1], T)",
])
def test_negated_facts_and_list_choices_agree_with_the_closures(text: str) -> None:
    # `not on(_, B)` asks on/2's index of its second argument when B is a constant (a row
    # of another type, 2.0 for 2, does not unify), the table otherwise; a list whose tail
    # is a cons chooses sub_tower's second clause, whose head reads that tail as chosen
    fast, ref = both(TOWER)
    rows = [(1, Atom("table1")), (2, 1), (2.0, 1), (3, 2.0), (Struct("f", (1,)), 2),
            (3, 2), (Struct("f", (Var("Z"),)), 3)]
    for facts in (on(rows), {}, on([])):
        got = answers(fast, text, facts)
        assert got == answers(ref, text, facts), (text, facts)
        assert holds(fast, text, facts) == bool(got), text
