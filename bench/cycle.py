"""One evaluation round of a 100-rule procedure, ours against py_trees.

The procedure's guards are percept queries and only the last holds.  We time (a) a full
re-evaluation (the change set unknown: every guard is asked) and (b) an update that changes
one percept no guard reads (step 7 keeps the firing without asking any guard).  py_trees
(a bench extra) runs the same shape: a Selector of 100 Sequences, each a condition on a
blackboard and an action, ticked once.
Targets (issue: evaluator): (a) at least 5x faster than py_trees; (b) under 50 us.
"""

from __future__ import annotations

import statistics
import time
from typing import Callable

from teleor.facts import term_of
from teleor.lang.parser import parse, parse_query
from teleor.runtime.beliefs import BeliefStore, Update
from teleor.runtime.evaluator import Evaluator, Program

N = 100


def program_text() -> str:
    lines = ["percept " + ", ".join(f"p{i}: ()" for i in range(N)) + ", noise: (num)",
             "durative " + ", ".join(f"a{i}: ()" for i in range(N))]
    lines.append("big() {")
    lines += [f"  p{i}() ~> a{i}()" for i in range(N)]
    lines.append("}")
    return "\n".join(lines) + "\n"


def median_us(fn: Callable[[], object], reps: int) -> float:
    times = []
    for _ in range(9):
        t0 = time.perf_counter()
        for _ in range(reps):
            fn()
        times.append((time.perf_counter() - t0) / reps)
    return statistics.median(times) * 1e6


def ours() -> tuple[float, float]:
    program = Program(parse(program_text()))
    store = BeliefStore(program.ast)
    last = term_of(parse_query(f"p{N - 1}()"), program.db)  # type: ignore[arg-type]
    store.apply(Update(percepts=[last], new_percepts=True))
    ev = Evaluator(program, term_of(parse_query("big()"), program.db))  # type: ignore[arg-type]
    snap = store.snapshot()
    r = ev.step(snap, 0.0)
    assert r.error is None and r.controls, r.error
    full = median_us(lambda: ev.step(snap, 0.0, changed=None), 300)
    change = store.apply(Update(add=[term_of(parse_query("noise(1)"), program.db)],  # type: ignore[arg-type]
                                new_percepts=True))
    snap2 = store.snapshot()
    skipped_before = ev.skipped
    skip = median_us(lambda: ev.step(snap2, 0.1, changed=change.changed), 2000)
    assert ev.skipped > skipped_before
    return full, skip


def py_trees_tick() -> float | None:
    try:
        import py_trees
    except ImportError:
        return None
    facts = {f"p{N - 1}"}

    class Cond(py_trees.behaviour.Behaviour):  # type: ignore[misc]
        def __init__(self, name: str) -> None:
            super().__init__(name)
            self.key = name

        def update(self) -> object:
            ok = self.key in facts
            return py_trees.common.Status.SUCCESS if ok else py_trees.common.Status.FAILURE

    class Act(py_trees.behaviour.Behaviour):  # type: ignore[misc]
        def update(self) -> object:
            return py_trees.common.Status.RUNNING

    root = py_trees.composites.Selector("big", memory=False)
    for i in range(N):
        seq = py_trees.composites.Sequence(f"r{i}", memory=False)
        seq.add_children([Cond(f"p{i}"), Act(f"a{i}")])
        root.add_child(seq)
    tree = py_trees.trees.BehaviourTree(root)
    tree.setup()
    tree.tick()
    return median_us(tree.tick, 100)


def main() -> None:
    full, skip = ours()
    pt = py_trees_tick()
    print(f"cycle: {N}-rule procedure, only the last guard holds")
    print(f"cycle: (a) full re-evaluation      {full:9.1f} us")
    print(f"cycle: (b) unrelated percept, step 7 {skip:7.1f} us   target < 50 us: "
          f"{'met' if skip < 50 else 'NOT met'}")
    if pt is None:
        print("cycle: py_trees not installed (pip install -e '.[bench]'): no comparison")
        return
    print(f"cycle: py_trees tick of the same shape {pt:7.1f} us")
    print(f"cycle: (a) is {pt / full:.1f}x faster than py_trees; target >= 5x: "
          f"{'met' if pt / full >= 5 else 'NOT met'}")


if __name__ == "__main__":
    main()
