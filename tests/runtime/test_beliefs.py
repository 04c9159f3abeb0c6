"""The BeliefStore: conventions, change sets, rejection, atomicity under threads."""

from __future__ import annotations

import threading

from teleor.lang.parser import parse
from teleor.logic.solve import Engine
from teleor.logic.terms import Atom, Struct, Var
from teleor.runtime.beliefs import BeliefStore, Update

A = Atom
PROG = parse("""
block ::= 1..10
table ::= table1 | table2
loc ::= table | block
arm ::= arm1 | arm2
percept on: (block, loc), holding: (arm, block), see: (atom, num)
dyn error(term, term)
int collected := 0
""")


def on(b: object, loc: object) -> Struct:
    return Struct("on", (b, loc))  # type: ignore[arg-type]


def test_all_convention_replaces_percepts_and_reports_what_changed() -> None:
    store = BeliefStore(PROG)
    c1 = store.perceive([on(1, A("table1")), on(2, 1)], time=0.1)
    assert c1.update == 1 and c1.changed == {("on", 2), ("time_", 1)}
    snap1 = store.snapshot()
    c2 = store.perceive([on(1, A("table1")), on(2, 1), Struct("holding", (A("arm1"), 3))])
    assert c2.changed == {("holding", 2), ("time_", 1)}
    c3 = store.perceive([Struct("holding", (A("arm1"), 3))])
    assert c3.changed == {("on", 2), ("time_", 1)}
    snap = store.snapshot()
    assert snap.facts(("on", 2)) == [] and len(snap.facts(("holding", 2))) == 1
    assert snap.facts(("time_", 1)) == [Struct("time_", (3,))]
    # the earlier snapshot is untouched
    assert snap1.facts(("on", 2)) == [on(1, A("table1")), on(2, 1)]
    assert snap1.update == 1 and snap1.time == 0.1


def test_updates_convention_adds_and_removes() -> None:
    store = BeliefStore(PROG)
    store.perceive_delta([on(1, A("table1")), on(2, 1)], [])
    c = store.perceive_delta([on(3, 2)], [on(2, 1)])
    assert ("on", 2) in c.changed
    assert store.snapshot().facts(("on", 2)) == [on(1, A("table1")), on(3, 2)]
    c = store.perceive_delta([], [on(9, 9)])
    assert c.changed == {("time_", 1)}


def test_bad_percepts_are_rejected_with_the_reason_and_never_stored() -> None:
    store = BeliefStore(PROG)
    c = store.perceive([on(1, A("table1")), on(11, A("table1")), on(Var("X"), 2),
                        Struct("flying", (1,)), on(2, A("table9")), Struct("see", (A("x"), 1.5))])
    reasons = {r.fact: r.reason for r in c.rejected}
    assert set(reasons) == {"on(11, table1)", "on(_G0, 2)", "flying(1)", "on(2, table9)"}
    assert "argument 1 `11` is not of type `block`" in reasons["on(11, table1)"]
    assert "ground" in reasons["on(_G0, 2)"]
    assert "not a declared percept" in reasons["flying(1)"]
    snap = store.snapshot()
    assert snap.facts(("on", 2)) == [on(1, A("table1"))]
    assert snap.facts(("see", 2)) == [Struct("see", (A("x"), 1.5))]


def test_remember_forget_with_patterns_and_globals() -> None:
    store = BeliefStore(PROG)
    assert store.snapshot().globals == {"collected": 0}
    err = Struct("error", (Struct("grab", ()), Struct("wait", (2, Struct("repeat", (3,))))))
    store.remember([err, Struct("error", (A("x"), A("y")))])
    assert len(store.snapshot().facts(("error", 2))) == 2
    c = store.forget([Struct("error", (Struct("grab", ()), Var()))])
    assert ("error", 2) in c.changed
    assert store.snapshot().facts(("error", 2)) == [Struct("error", (A("x"), A("y")))]
    c = store.apply(Update(globals={"collected": 3}))
    assert ("$collected", 0) in c.changed and store.snapshot().globals["collected"] == 3
    c = store.remember([Struct("error", (Var(), A("y")))])
    assert c.rejected and "ground" in c.rejected[0].reason


def test_snapshots_answer_queries() -> None:
    store = BeliefStore(PROG)
    store.perceive([on(3, A("table1")), on(2, 3)])
    engine = Engine(parse("above(X, Y) <= on(X, Y)\nabove(X, Y) <= on(X, Z) & above(Z, Y)\n"))
    answers = engine.query("above(2, Y)").answers(store.snapshot())
    assert [a.text() for a in answers] == ["Y = 3", "Y = table1"]


def test_coordination_facts() -> None:
    store = BeliefStore(PROG)
    c = store.apply(Update(coordination={("seen_", 2): [(A("t1"), 0)],
                                         ("running_", 1): [(A("t1"),)]}))
    assert c.changed == {("seen_", 2), ("running_", 1)} and c.update == 0
    assert store.snapshot().facts(("running_", 1)) == [Struct("running_", (A("t1"),))]


def test_updates_are_atomic_for_concurrent_readers_and_writers() -> None:
    store = BeliefStore(PROG)
    stop = threading.Event()
    problems: list[str] = []
    reads = [0]

    def writer(base: int) -> None:
        for i in range(400):
            n = (base + i) % 10 + 1
            store.perceive([on(n, A("table1")), Struct("holding", (A("arm1"), n)),
                            Struct("see", (A("w"), float(n)))])

    def reader() -> None:
        while not stop.is_set():
            snap = store.snapshot()
            ons = snap.facts(("on", 2))
            held = snap.facts(("holding", 2))
            sees = snap.facts(("see", 2))
            time = snap.facts(("time_", 1))
            reads[0] += 1
            if not ons:
                continue
            n = ons[0].args[0]  # type: ignore[union-attr]
            if held != [Struct("holding", (A("arm1"), n))] or sees[0].args[1] != float(n):  # type: ignore[union-attr]
                problems.append(f"torn read at update {snap.update}")
            if time != [Struct("time_", (snap.update,))]:
                problems.append("time_ disagrees with the snapshot's update number")

    readers = [threading.Thread(target=reader) for _ in range(3)]
    writers = [threading.Thread(target=writer, args=(k,)) for k in range(3)]
    for t in readers + writers:
        t.start()
    for t in writers:
        t.join()
    stop.set()
    for t in readers:
        t.join()
    assert not problems, problems[:3]
    assert store.snapshot().update == 1200
    assert reads[0] > 0


def test_a_scalars_type_is_checked_alike_each_time_it_is_seen() -> None:
    """Percept checks remember whether a scalar is of a declared type: the answers stay
    the same batch after batch, and 1.0 is not taken for 1 (block is a range of ints)."""
    store = BeliefStore(PROG)
    for _ in range(3):
        c = store.perceive([on(1, A("table1")), on(1.0, A("table1")), on(11, 1),
                            on(2, A("table3")), on(2, 1.0), on(3, 2)], time=0.1)
        assert sorted(r.fact for r in c.rejected) == [
            "on(1.0, table1)", "on(11, 1)", "on(2, 1.0)", "on(2, table3)"]
        assert sorted(store.snapshot().facts(("on", 2)), key=str) == sorted(
            [on(1, A("table1")), on(3, 2)], key=str)
