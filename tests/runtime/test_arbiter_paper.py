"""The arbiter in the paper's section-3 scenario (Figure 2): Task1..Task4, R1..R6."""

from __future__ import annotations

import pytest

from teleor.runtime.arbiter import Arbiter, ArbiterError

R = {f"R{i}": f"R{i}" for i in range(1, 7)}


def s(*names: str) -> frozenset:  # type: ignore[type-arg]
    return frozenset(names)


def figure2() -> Arbiter:
    """Task1 holds R1, R2; Task2 holds R3, R4; Task3 has waited longer than Task4; Task3
    needs R1 and R4, Task4 needs R1 and R5."""
    arb = Arbiter(["Task1", "Task2", "Task3", "Task4"])
    arb.percept_update()
    assert arb.respond("Task1", s("R1", "R2")).action == "IdleEnter"
    assert arb.respond("Task2", s("R3", "R4")).action == "IdleEnter"
    assert arb.respond("Task3", s("R1", "R4")).action == "IdleWait"
    assert arb.respond("Task4", s("R1", "R5")).action == "IdleWait"
    assert arb.wait_order() == ["Task3", "Task4"]
    return arb


def test_a_released_resource_goes_to_nobody_while_a_longer_waiter_needs_it() -> None:
    arb = figure2()
    arb.percept_update()
    assert arb.respond("Task1", None).action == "RunLeave"          # releases R1, R2
    assert arb.respond("Task2", s("R3", "R4")).action == "RunStay"
    assert arb.respond("Task3", s("R1", "R4")).action == "WaitKeep"  # R4 still held
    # R1 and R5 are free, but Task3 has waited longer and needs R1
    assert arb.respond("Task4", s("R1", "R5")).action == "WaitKeep"
    assert not arb.jumped and arb.check_invariants() == []


def test_the_papers_queue_jump() -> None:
    arb = figure2()
    arb.percept_update()
    arb.respond("Task1", None)                      # Task1 and Task2 respond first
    arb.respond("Task2", s("R3", "R4"))
    step = arb.respond("Task3", s("R3", "R6"))      # Task3 changes its mind...
    assert step.action == "WaitChange" and arb.order["Task3"] == 1   # ...keeping its place
    step = arb.respond("Task4", s("R1", "R5"))      # ...so Task4 may take R1 and R5
    assert step.action == "Acquire" and arb.holds["Task4"] == s("R1", "R5")
    assert arb.jumped and arb.wait_order() == ["Task3"]
    assert arb.check_invariants() == []


def test_waiting_tasks_respond_only_after_running_tasks_and_longer_waiters() -> None:
    arb = figure2()
    arb.percept_update()
    with pytest.raises(ArbiterError, match="may not respond"):
        arb.respond("Task3", s("R1", "R4"))          # Task1 and Task2 have not responded
    arb.respond("Task1", s("R1", "R2"))
    arb.respond("Task2", s("R3", "R4"))
    with pytest.raises(ArbiterError, match="may not respond"):
        arb.respond("Task4", s("R1", "R5"))          # Task3 waited longer
    arb.respond("Task3", s("R1", "R4"))
    arb.respond("Task4", s("R1", "R5"))
    with pytest.raises(ArbiterError, match="before every task responded"):
        arb.percept_update()
        arb.percept_update()


def test_a_contended_resource_reaches_every_task_in_bounded_updates() -> None:
    tasks = [f"t{i}" for i in range(6)]
    arb = Arbiter(tasks)
    got: set[str] = set()
    holding_for: dict[str, int] = {}
    for update in range(40):
        arb.percept_update()
        while arb.response_order():     # a task that left responds again, last
            for t in list(arb.response_order()):
                if arb.status[t] == "running":
                    holding_for[t] = holding_for.get(t, 0) + 1
                    # every task keeps the shared resource for two updates, then lets go
                    arb.respond(t, None if holding_for[t] >= 2 else arb.holds[t])
                else:
                    arb.respond(t, s("shared"))
                if arb.status[t] == "running":
                    got.add(str(t))
        assert arb.check_invariants() == []
        if got == set(tasks):
            break
    assert got == set(tasks) and update < 2 * len(tasks) + 2
