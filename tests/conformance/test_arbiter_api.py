"""The arbiter's API says what it did: every step that ``respond`` and ``successors``
report names the spec action actually taken (with its task and resource set), the run-time
monitor (``check_invariants``) reports each kind of broken state, a refused action says
why in words a user can read, and ``describe`` gives the trace's view of the state.
(These are the behaviours that mutation testing of arbiter.py, `make mutation`, found
unchecked by the state-graph tests, which compare states only.)"""

from __future__ import annotations

from collections import deque

import pytest

from teleor.runtime.arbiter import (IDLE, LEFT, RUNNING, WAITING, Arbiter, ArbiterError,
                                    Frozen, Step)


def s(*names: str) -> frozenset[str]:
    return frozenset(names)


NEEDS2 = {t: [s("r1"), s("r1", "r2"), s("r2")] for t in ("t1", "t2")}


def redo(arb: Arbiter, step: Step) -> None:
    """Take the step by the spec action it names, through that action's own method."""
    a, t, r = step.action, step.task, step.resources
    if a == "PerceptUpdate":
        arb.percept_update()
    elif a == "Start":
        arb.add_task(t)
    elif a in ("End", "Kill", "Fail"):
        arb.remove_task(t, a)
    elif a in ("RunStay", "RunLeave", "WaitKeep", "StopWaiting", "IdleStay"):
        assert r is None, step
        {"RunStay": arb.run_stay, "RunLeave": arb.run_leave, "WaitKeep": arb.wait_keep,
         "StopWaiting": arb.stop_waiting, "IdleStay": arb.idle_stay}[a](t)
    else:
        assert r is not None, step
        {"WaitChange": arb.wait_change, "Acquire": arb.acquire, "IdleEnter": arb.idle_enter,
         "IdleWait": arb.idle_wait}[a](t, r)


def test_every_step_reported_is_the_spec_action_that_was_taken() -> None:
    """On every state of the 2-task model (both tasks start and stop), each successor
    ``successors`` reports is reached again by calling the method of the action its Step
    names, with its task and resources; every action of the spec occurs."""
    arb = Arbiter([], needs=NEEDS2)
    first = arb.freeze()
    seen: set[Frozen] = {first}
    frontier: deque[Frozen] = deque([first])
    actions: set[str] = set()
    while frontier:
        state = frontier.popleft()
        arb.thaw(state)
        for step, nxt in list(arb.successors()):
            arb.thaw(state)
            redo(arb, step)
            assert arb.freeze() == nxt, step
            assert arb.check_invariants() == []
            actions.add(step.action)
            if nxt not in seen:
                seen.add(nxt)
                frontier.append(nxt)
    assert actions == {"PerceptUpdate", "Start", "End", "Kill", "Fail", "RunStay",
                       "RunLeave", "WaitKeep", "WaitChange", "Acquire", "StopWaiting",
                       "IdleStay", "IdleEnter", "IdleWait"}
    assert len(seen) > 400


def three() -> Arbiter:
    """R runs with {a}; W1 waits for {a}, W2 for {b} (it was blocked by a task that
    then left); a percept update has just arrived."""
    arb = Arbiter([])
    arb.thaw(((("R", RUNNING, s("a"), s("a"), 0, 0), ("W1", WAITING, s("a"), s(), 1, 0),
               ("W2", WAITING, s("b"), s(), 2, 0)), 1, False))
    assert arb.check_invariants() == []
    return arb


def test_respond_returns_the_action_with_its_task_and_resources() -> None:
    arb = three()
    assert arb.respond("R", s("a")) == Step("RunStay", "R")
    # b is free and W1 (longer waiting) wants only a: W2 enters, jumping the queue
    assert arb.respond("W1", s("a")) == Step("WaitKeep", "W1")
    assert not arb.jumped
    assert arb.respond("W2", s("b")) == Step("Acquire", "W2", s("b"))
    assert arb.holds["W2"] == s("b") and arb.jumped and arb.order["W1"] == 1
    arb.percept_update()
    assert arb.respond("R", None) == Step("RunLeave", "R")
    assert arb.respond("W2", s("b")) == Step("RunStay", "W2")
    assert arb.jumped                      # history: stays set
    assert arb.respond("W1", s("a", "b")) == Step("WaitChange", "W1", s("a", "b"))
    assert arb.respond("R", None) == Step("IdleStay", "R")
    arb.percept_update()
    assert arb.respond("R", s("c")) == Step("IdleEnter", "R", s("c"))
    assert arb.respond("W2", s("b")) == Step("RunStay", "W2")
    assert arb.respond("W1", None) == Step("StopWaiting", "W1")
    arb.percept_update()
    assert arb.respond("W1", s("c")) == Step("IdleWait", "W1", s("c"))
    assert arb.respond("R", s("c")) == Step("RunStay", "R")


def test_an_acquire_with_no_longer_waiter_is_no_queue_jump() -> None:
    arb = three()
    arb.respond("R", None)                 # leaves: a is free
    assert arb.respond("W1", s("a")) == Step("Acquire", "W1", s("a"))
    assert not arb.jumped and arb.order["W2"] == 1


def test_a_free_waiter_behind_a_waiter_that_does_not_clash_enters() -> None:
    arb = three()
    arb.respond("R", s("a"))
    arb.respond("W1", s("a"))
    assert arb.can_acquire("W2", s("b")) and not arb.can_acquire("W2", s("a"))


def test_percept_updates_alternate_the_update_counter() -> None:
    arb = Arbiter(["t"])
    times = []
    for _ in range(4):
        arb.percept_update()
        times.append(arb.time_)
        arb.respond("t", None)
    assert times == [1, 0, 1, 0]


def test_a_task_removed_without_saying_how_is_killed_at_any_time() -> None:
    arb = three()
    arb.respond("R", s("a"))               # R has responded: it could not End now
    with pytest.raises(ArbiterError):
        arb.remove_task("R", "End")
    arb.remove_task("R")
    assert "R" not in arb.status and arb.in_use() == s()


@pytest.mark.parametrize("call, message", [
    (lambda a: a.add_task("R"), "task 'R' already exists"),
    (lambda a: a.remove_task("R", "Stop"), "`Stop` is not one of End, Kill, Fail"),
    (lambda a: a.remove_task("X"), "Kill: there is no task 'X'"),
    (lambda a: a.run_stay("X"), "there is no task 'X'"),
    (lambda a: a.run_stay("W1"), "W1 is waiting, not running"),
    (lambda a: a.idle_stay("R"), "R is running, not idle or left"),
    (lambda a: a.wait_keep("W1"), "W1 may not respond now"),
    (lambda a: a.percept_update(), "a percept update before every task responded to the last"),
    (lambda a: a.idle_enter("I", s()), "a resource set must not be empty"),
    (lambda a: a.idle_enter("I", s("b", "a")), "I may not enter with ['a', 'b']"),
    (lambda a: a.idle_wait("I", s("c")), "I can enter: it must"),
])
def test_a_refused_action_says_why(call: object, message: str) -> None:
    arb = three()
    arb.add_task("I")
    arb.seen_["I"] = 0
    with pytest.raises(ArbiterError) as err:
        call(arb)                          # type: ignore[operator]
    assert str(err.value) == message


def test_a_refused_waiter_action_says_why() -> None:
    arb = three()
    arb.respond("R", s("a"))
    with pytest.raises(ArbiterError) as err:
        arb.acquire("W1", s("a"))
    assert str(err.value) == "W1 may not acquire ['a']"
    arb.respond("W1", s("a"))
    for call, message in [(lambda: arb.wait_keep("W2"), "W2 can acquire: it must"),
                          (lambda: arb.wait_change("W2", s("b")), "not a change"),
                          (lambda: arb.wait_change("W2", s("c")), "W2 can acquire: it must")]:
        with pytest.raises(ArbiterError) as err:
            call()
        assert str(err.value) == message
    table = Arbiter(["t"], needs={"t": [s("a")]})
    table.percept_update()
    with pytest.raises(ArbiterError) as err:
        table.respond("t", s("b"))
    assert str(err.value) == "['b'] is not in Needs[t]"
    with pytest.raises(ArbiterError) as err:
        Arbiter([], needs={"t": [s("a")]}).add_task("u")
    assert str(err.value) == "task 'u' is not one of the tasks of Needs"
    with pytest.raises(ArbiterError) as err:
        next(Arbiter(["t"]).successors())
    assert str(err.value) == "exploration needs the Needs table"


def broken(rows: tuple, overlap: set[tuple[str, str]] | None = None) -> list[str]:
    arb = Arbiter([], overlap=(lambda a, b: (a, b) in overlap) if overlap else None)
    arb.thaw((rows, 0, False))
    return arb.check_invariants()


def test_the_monitor_names_each_broken_invariant() -> None:
    assert broken((("t", RUNNING, s("a"), s("a"), 0, 0), ("u", RUNNING, s("a", "b"), s("a", "b"), 0, 0))) \
        == ["MutualExclusion: a held by t and u"]
    near = {("a", "b"), ("b", "a")}
    assert broken((("t", RUNNING, s("a"), s("a"), 0, 0), ("u", IDLE, s(), s(), 0, 0),
                   ("v", RUNNING, s("b"), s("b"), 0, 0)), near) \
        == ["MutualExclusion: t and v hold overlapping resources"]
    assert broken((("t", RUNNING, s("a"), s("a"), 0, 0), ("v", RUNNING, s("b"), s("b"), 0, 0)),
                  near) == ["MutualExclusion: t and v hold overlapping resources"]
    assert broken((("t", RUNNING, s("a"), s("a"), 0, 0), ("v", RUNNING, s("b"), s("b"), 0, 0)),
                  {("a", "c")}) == []
    assert broken((("t", IDLE, s(), s("b", "a"), 0, 0),)) == ["NoHoldAndWait: idle task t holds ['a', 'b']"]
    assert broken((("t", RUNNING, s("a"), s("b"), 0, 0),)) == \
        ["NoHoldAndWait: running task t holds other than it entered with"]
    assert broken((("t", RUNNING, s(), s(), 0, 0),)) == \
        ["NoHoldAndWait: running task t holds other than it entered with"]
    assert broken((("t", LEFT, s("a"), s(), 0, 1),)) == ["NoHoldAndWait: left task t needs resources"]
    assert broken((("t", LEFT, s(), s(), 0, 0),)) == ["WaitOrderOK: t left its call and has responded"]
    assert broken((("t", IDLE, s(), s(), 2, 0),)) == ["WaitOrderOK: t is idle with order 2"]
    assert broken((("r", RUNNING, s("a"), s("a"), 0, 0), ("t", WAITING, s("a"), s(), 2, 0))) \
        == ["WaitOrderOK: ranks [2]"]


def test_the_monitor_fails_a_deadlock_only_when_no_task_can_make_progress() -> None:
    # t waits for a, which nobody holds, behind nobody: it can acquire (no deadlock)
    assert broken((("t", WAITING, s("a"), s(), 1, 0),)) == []
    # u runs: it will leave its call
    assert broken((("u", RUNNING, s("a"), s("a"), 0, 0), ("t", WAITING, s("a"), s(), 1, 0))) == []
    # two waiters, each needing what the other needs, and the first holds... nothing
    # runs and a left task holds a (a broken state): nobody can make progress
    assert broken((("u", LEFT, s(), s("a"), 0, 0), ("t", WAITING, s("a"), s(), 1, 0))) == [
        "NoHoldAndWait: left task u holds ['a']",
        "WaitOrderOK: u left its call and has responded",
        "DeadlockFree: tasks wait, none runs, and no waiter can enter"]


def test_describe_is_the_traces_view_of_the_state() -> None:
    arb = three()
    assert arb.describe() == {
        "R": {"status": "running", "holds": ["a"], "need": ["a"], "order": 0},
        "W1": {"status": "waiting", "holds": [], "need": ["a"], "order": 1},
        "W2": {"status": "waiting", "holds": [], "need": ["b"], "order": 2}}
    assert arb.describe(lambda r: f"<{r}>")["R"]["holds"] == ["<a>"]
