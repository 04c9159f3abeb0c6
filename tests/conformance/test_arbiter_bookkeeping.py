"""The arbiter's incremental bookkeeping (teleor/runtime/arbiter.py: the tables tell it which
task changed; it keeps counts of the tasks yet to respond, a heap of their places in the wait
order, and the unions of needs behind ``can_acquire`` / ``can_enter``) answers every helper
exactly as the spec's definitions do: ``InUse``, ``CanAcquire``, ``CanEnter`` and
``MayRespond``, transcribed literally below from spec/TaskArbiter.tla.  Checked in arbitrary
states (not only reachable ones: thawed from random rows) and along long random runs of the
API, where the bookkeeping is updated step by step, with and without an overlap relation."""

from __future__ import annotations

import random
from typing import Callable

from teleor.runtime.arbiter import IDLE, LEFT, RUNNING, WAITING, Arbiter, ArbiterError

RES = ("a", "b", "c", "d")
SETS = [frozenset(x) for x in ({"a"}, {"b"}, {"a", "b"}, {"c"}, {"b", "c", "d"}, {"d"})]
STATUSES = (IDLE, WAITING, RUNNING, LEFT)


def neighbours(x: object, y: object) -> bool:
    """An overlap relation: b and c clash (either way round)."""
    return {x, y} == {"b", "c"}


# ---------------------------------------------------------------- the spec, literally
def clash(arb: Arbiter, a: frozenset[object], b: frozenset[object]) -> bool:
    return bool(a & b) or (arb.overlap is not None and any(arb.overlap(x, y)
                                                           for x in a for y in b))


def in_use(arb: Arbiter) -> frozenset[object]:
    out: frozenset[object] = frozenset()
    for t in arb.tasks:
        out |= arb.holds[t]
    return out


def earlier(arb: Arbiter, t: object) -> list[object]:
    return [e for e in arb.tasks if 0 < arb.order[e] < arb.order[t]]


def waiting(arb: Arbiter) -> list[object]:
    return [t for t in arb.tasks if arb.status[t] == WAITING]


def responded(arb: Arbiter, t: object) -> bool:
    return arb.seen_[t] == arb.time_


def can_acquire(arb: Arbiter, t: object, s: frozenset[object]) -> bool:
    return not clash(arb, s, in_use(arb)) and all(not clash(arb, arb.need[e], s)
                                                  for e in earlier(arb, t))


def can_enter(arb: Arbiter, s: frozenset[object]) -> bool:
    return not clash(arb, s, in_use(arb)) and all(not clash(arb, arb.need[w], s)
                                                  for w in waiting(arb))


def may_respond(arb: Arbiter, t: object) -> bool:
    if t not in arb.status or responded(arb, t):
        return False
    st = arb.status[t]
    if st == WAITING:
        return (all(responded(arb, r) for r in arb.tasks if arb.status[r] in (RUNNING, IDLE))
                and all(responded(arb, e) for e in earlier(arb, t)))
    if st == LEFT:
        return all(responded(arb, w) for w in waiting(arb))
    return True


def agrees(arb: Arbiter) -> None:
    """Every helper of the arbiter answers as the definition does, for every task, every
    set and a task that is not live."""
    assert arb.in_use() == in_use(arb)
    for t in arb.tasks:
        assert arb.earlier_waiters(t) == earlier(arb, t)
        assert arb.may_respond(t) == may_respond(arb, t), (t, arb.freeze())
        for s in SETS:
            assert arb.can_acquire(t, s) == can_acquire(arb, t, s), (t, s, arb.freeze())
            assert arb.can_enter(t, s) == can_enter(arb, s), (t, s, arb.freeze())
    assert not arb.may_respond("nobody")


def test_init_is_the_specs_initial_state() -> None:
    """Init: every task idle, needing and holding nothing, not waiting, has seen update 0;
    no jump yet; the bookkeeping agrees from the start."""
    arb = Arbiter(["x", "y"], overlap=neighbours)
    assert arb.freeze() == ((("x", IDLE, frozenset(), frozenset(), 0, 0),
                             ("y", IDLE, frozenset(), frozenset(), 0, 0)), 0, False)
    agrees(arb)
    assert [arb.may_respond(t) for t in arb.tasks] == [False, False]
    arb.percept_update()
    agrees(arb)
    assert arb.time_ == 1 and [arb.may_respond(t) for t in arb.tasks] == [True, True]


# ---------------------------------------------------------------- arbitrary states
def random_state(rng: random.Random, n: int) -> tuple[object, ...]:
    rows = []
    for i in range(n):
        rows.append((f"t{i}", rng.choice(STATUSES), rng.choice([frozenset(), *SETS]),
                     rng.choice([frozenset(), *SETS]), rng.choice([0, 0, 1, 2, 3, n]),
                     rng.randint(0, 1)))
    return tuple(rows), rng.randint(0, 1), rng.random() < 0.5


def test_the_helpers_agree_with_the_definitions_in_arbitrary_states() -> None:
    rng = random.Random(21)
    for overlap in (None, neighbours):
        arb = Arbiter([], overlap=overlap)
        for _ in range(150):
            arb.thaw(random_state(rng, rng.randint(0, 6)))  # type: ignore[arg-type]
            agrees(arb)
            # and after changing one entry of each table by hand
            if arb.tasks:
                t = rng.choice(arb.tasks)
                arb.seen_[t] = 1 - arb.seen_[t]
                arb.order[t] = rng.randint(0, 3)
                agrees(arb)
                arb.status[t] = rng.choice(STATUSES)
                arb.need[t] = rng.choice(SETS)
                arb.holds[t] = rng.choice(SETS)
                agrees(arb)


# ---------------------------------------------------------------- runs of the API
def test_the_helpers_agree_with_the_definitions_along_random_runs() -> None:
    """Long runs (the bookkeeping is updated step by step, never rebuilt by a thaw): tasks
    start, respond with random wants in the order the spec allows, are killed, fail and end;
    percept updates whenever every task has responded."""
    rng = random.Random(14)
    steps = 0
    for overlap in (None, neighbours):
        arb = Arbiter([], overlap=overlap)
        names = [f"t{i}" for i in range(6)]
        for _ in range(700):
            agrees(arb)
            live = list(arb.tasks)
            ready = [t for t in live if may_respond(arb, t)]
            roll = rng.random()
            acts: list[Callable[[], object]] = []
            if roll < 0.08:
                absent = [t for t in names if t not in arb.status]
                if absent:
                    acts.append(lambda: arb.add_task(rng.choice(absent)))
            elif roll < 0.13 and live:
                t = rng.choice(live)
                acts.append(lambda: arb.remove_task(t, rng.choice(["Kill", "Fail", "End"])))
            if not acts and ready:
                t = rng.choice(ready)
                acts.append(lambda: arb.respond(t, rng.choice([None, *SETS])))
            if not acts:
                acts.append(arb.percept_update)
            try:
                acts[0]()
                steps += 1
            except ArbiterError:
                pass
            assert arb.check_invariants() == []
    assert steps > 1000
