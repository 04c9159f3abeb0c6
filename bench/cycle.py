"""One evaluation round of a 100-rule procedure, ours against py_trees.

The procedure's guards are percept queries and only the last holds.  We time (a) a full
re-evaluation (the change set unknown: every guard is asked) and (b) an update that changes
one percept no guard reads (step 7 keeps the firing without asking any guard).  py_trees
(a bench extra) runs the same shape: a Selector of 100 Sequences, each a condition on a
blackboard and an action, ticked once.
Targets (issue #21): (a) at least 35x faster than py_trees' tick (as fast as
BehaviorTree.CPP's C++ ReactiveFallback of 100 guarded children, 32.5 us here); (b) a step-7
round in at most 5 us.  The machine is shared: the three are timed in interleaved batches,
ROUNDS times over; each figure, and the ratio (per batch), is the median over the batches.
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
ROUNDS = 15


def program_text() -> str:
    lines = ["percept " + ", ".join(f"p{i}: ()" for i in range(N)) + ", noise: (num)",
             "durative " + ", ".join(f"a{i}: ()" for i in range(N))]
    lines.append("big() {")
    lines += [f"  p{i}() ~> a{i}()" for i in range(N)]
    lines.append("}")
    return "\n".join(lines) + "\n"


def batch_us(fn: Callable[[], object], reps: int) -> float:
    t0 = time.perf_counter()
    for _ in range(reps):
        fn()
    return (time.perf_counter() - t0) / reps * 1e6


def ours() -> tuple[Callable[[], object], Callable[[], object], Evaluator]:
    """(a full round, a step-7 round, the evaluator) of the 100-rule procedure."""
    program = Program(parse(program_text()))
    store = BeliefStore(program.ast)
    last = term_of(parse_query(f"p{N - 1}()"), program.db)  # type: ignore[arg-type]
    store.apply(Update(percepts=[last], new_percepts=True))
    ev = Evaluator(program, term_of(parse_query("big()"), program.db))  # type: ignore[arg-type]
    snap = store.snapshot()
    r = ev.step(snap, 0.0)
    assert r.error is None and r.controls, r.error
    change = store.apply(Update(add=[term_of(parse_query("noise(1)"), program.db)],  # type: ignore[arg-type]
                                new_percepts=True))
    snap2 = store.snapshot()

    def full() -> object:
        r = ev.step(snap, 0.0, changed=None)
        assert r.controls == [] and len(r.actions) == 1
        return r

    def skip() -> object:
        r = ev.step(snap2, 0.1, changed=change.changed)
        assert r.controls == [] and len(r.actions) == 1
        return r
    return full, skip, ev


def py_trees_tick() -> Callable[[], object] | None:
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
    return tree.tick  # type: ignore[no-any-return]


def met(ok: bool) -> str:
    return "met" if ok else "NOT met"


def main() -> None:
    full, skip, ev = ours()
    tick = py_trees_tick()
    fulls: list[float] = []
    skips: list[float] = []
    ticks: list[float] = []
    ratios: list[float] = []
    skip_ratios: list[float] = []
    skipped = ev.skipped
    for _ in range(ROUNDS):
        a = batch_us(full, 200)
        b = batch_us(skip, 2000)
        fulls.append(a)
        skips.append(b)
        if tick is not None:
            p = batch_us(tick, 20)
            ticks.append(p)
            ratios.append(p / a)
            skip_ratios.append(p / b)
    assert ev.skipped > skipped     # the step-7 rounds kept the firing without asking
    med = statistics.median
    print(f"cycle: {N}-rule procedure, only the last guard holds "
          f"(medians of {ROUNDS} interleaved batches)")
    print(f"cycle: (a) full re-evaluation              {med(fulls):8.1f} us")
    print(f"cycle: (b) unrelated percept, step 7       {med(skips):8.1f} us")
    print(f"cycle: target step-7 round <= 5 us (absolute, load-dependent): "
          f"{met(med(skips) <= 5.0)}")
    if tick is None:
        print("cycle: py_trees not installed (pip install -e '.[bench]'): no comparison")
        print("cycle: target full round >= 35x faster than py_trees: NOT met (not measured)")
        return
    print(f"cycle: py_trees tick of the same shape     {med(ticks):8.1f} us")
    print(f"cycle: (a) is {med(ratios):.1f}x faster than py_trees (median of the per-batch "
          f"ratios); (b) is {med(skip_ratios):.0f}x")
    print(f"cycle: target full round >= 35x faster than py_trees: {met(med(ratios) >= 35)}")
    # the 5 us step-7 target as a ratio (py_trees' 947 us tick on this machine, idle)
    print(f"cycle: target step-7 round >= 190x faster than py_trees: "
          f"{met(med(skip_ratios) >= 190)}")


if __name__ == "__main__":
    main()
