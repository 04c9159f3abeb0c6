"""``mrel`` / ``mfun`` memo tables (refman 4.10.2.3): answers are kept per call pattern
(the `!` arguments given, the others fresh), memoised calls give the plain calls' answers,
and a belief update that touches what a definition reads invalidates its entries."""

from __future__ import annotations

from teleor.lang import parser
from teleor.logic.solve import Engine
from teleor.logic.terms import Struct
from teleor.runtime.beliefs import BeliefStore

PROG = """
dyn d(int, int)
dyn other(int)
int bonus := 0
mrel p(!int, ?int)
p(A, B) <= d(A, B)
rel plain(!int, ?int)
plain(A, B) <= d(A, B)
mfun total(int) -> int
total(A) -> sum([B :: d(A, B)]) + $bonus
mrel via(!int, ?int)
via(A, C) <= p(A, B) & C = B * 10
mrel meta(!atom)
meta(R) <= call(R)
"""


def setup() -> tuple[Engine, BeliefStore]:
    prog = parser.parse(PROG)
    store = BeliefStore(prog)
    store.remember([Struct("d", (1, 1)), Struct("d", (1, 2)), Struct("d", (2, 4)),
                    Struct("d", (2, 5))])
    return Engine(prog), store


def ask(engine: Engine, store: BeliefStore, q: str) -> list[str]:
    snap = store.snapshot()
    return [a.text() for a in engine.query(q).answers(snap, snap.globals)]


def test_a_memoised_relation_answers_as_the_plain_one_does() -> None:
    engine, store = setup()
    for q in ("p(1, X)", "p(1, 2)", "p(1, 3)", "p(2, X)", "p(3, X)"):
        assert ask(engine, store, q) == ask(engine, store, q.replace("p(", "plain(")), q
    table = engine.db.memo[("p", 2)]
    # the manual's example: p(1, 2) stores every answer of p(1, X); p(1, 3) uses them
    assert table.entries[(1,)][1][0] == ((1, 1), (1, 2))
    assert set(table.entries) == {(1,), (2,), (3,)}


def test_a_second_call_with_the_pattern_comes_from_the_table() -> None:
    engine, store = setup()
    table = engine.db.memo[("p", 2)]
    ask(engine, store, "p(1, X)")
    ask(engine, store, "p(1, 2)")
    ask(engine, store, "p(1, 7)")
    assert (table.misses, table.hits) == (1, 2)


def test_a_belief_update_it_depends_on_invalidates_the_entries() -> None:
    engine, store = setup()
    assert ask(engine, store, "p(1, X)") == ["X = 1", "X = 2"]
    assert ask(engine, store, "via(1, X)") == ["X = 10", "X = 20"]
    store.remember([Struct("other", (9,))])      # not read by p: the entry stays
    table = engine.db.memo[("p", 2)]
    hits = table.hits
    assert ask(engine, store, "p(1, X)") == ["X = 1", "X = 2"] and table.hits == hits + 1
    store.remember([Struct("d", (1, 3))])        # read by p (and, through it, by via)
    assert ask(engine, store, "p(1, X)") == ["X = 1", "X = 2", "X = 3"]
    assert ask(engine, store, "via(1, X)") == ["X = 10", "X = 20", "X = 30"]
    store.forget([Struct("d", (1, 1))])
    assert ask(engine, store, "p(1, X)") == ["X = 2", "X = 3"]


def test_a_memoised_function_is_recomputed_when_a_global_it_reads_changes() -> None:
    from teleor.runtime.beliefs import Update
    engine, store = setup()
    assert ask(engine, store, "X = total(2)") == ["X = 9"]
    assert ask(engine, store, "X = total(2)") == ["X = 9"]
    table = engine.db.memo[("total", 1)]
    assert (table.misses, table.hits) == (1, 1)
    store.apply(Update(globals={"bonus": 100}))
    assert ask(engine, store, "X = total(2)") == ["X = 109"]


def test_a_definition_calling_through_a_variable_depends_on_everything() -> None:
    from teleor.logic.memo import dependencies
    engine, _ = setup()
    assert engine.db.memo[("meta", 1)].deps is None
    deps = engine.db.memo[("via", 2)].deps
    assert deps is not None and ("d", 2) in deps and ("other", 1) not in deps
    assert dependencies(parser.parse(PROG), ("total", 1), set()) is not None


def test_a_call_with_an_unbound_input_runs_without_the_table() -> None:
    engine, store = setup()
    table = engine.db.memo[("p", 2)]
    assert ask(engine, store, "p(A, 4)") == ["A = 2"]
    assert table.entries == {}


def test_answers_with_variables_are_not_kept() -> None:
    prog = parser.parse("mrel pair(!int, ??term)\npair(N, f(N, _))\n")
    engine = Engine(prog)
    assert [a.text() for a in engine.query("pair(1, f(1, 2))").answers({})] == ["true"]
    assert [a.text() for a in engine.query("pair(1, f(1, 3))").answers({})] == ["true"]
    assert engine.db.memo[("pair", 2)].entries == {}
