"""The arbiter's rules one at a time, each on the smallest scene that shows it: the bugs a
reviewer would plant in teleor/runtime/arbiter.py (a waiter checked only against the first
waiter; a running task keeping resources its wish no longer names; a gap left in the wait
order; idle tasks after waiters; no same-update re-entry; overlap ignored) each fail here."""

from __future__ import annotations

import pytest

from teleor.runtime.arbiter import LEFT, Arbiter, ArbiterError


def s(*names: str) -> frozenset[str]:
    return frozenset(names)


def scene() -> Arbiter:
    """R runs with {a}; W1 waits for {a}, W2 for {a, b}, W3 for {b}, in that order."""
    arb = Arbiter(["R", "W1", "W2", "W3"])
    arb.percept_update()
    assert [arb.respond(t, w).action for t, w in
            [("R", s("a")), ("W1", s("a")), ("W2", s("a", "b")), ("W3", s("b"))]] == \
        ["IdleEnter", "IdleWait", "IdleWait", "IdleWait"]
    assert arb.wait_order() == ["W1", "W2", "W3"]
    return arb


def test_a_waiter_defers_to_every_longer_waiter_not_only_the_first() -> None:
    arb = scene()
    arb.percept_update()
    for t, w in [("R", s("a")), ("W1", s("a")), ("W2", s("a", "b"))]:
        arb.respond(t, w)
    # b is free and the first waiter does not want it, but W2 (second) does
    assert arb.respond("W3", s("b")).action == "WaitKeep"
    assert arb.holds["W3"] == frozenset() and arb.in_use() == s("a")


def test_a_running_task_whose_wish_shrinks_lets_go_of_the_rest() -> None:
    arb = Arbiter(["t"])
    arb.percept_update()
    arb.respond("t", s("a", "b"))
    arb.percept_update()
    assert arb.respond("t", s("a")).action == "RunLeave"
    assert arb.holds["t"] == frozenset() and arb.status["t"] == LEFT
    assert arb.response_order() == ["t"]          # it asks again in this update
    assert arb.respond("t", s("a")).action == "IdleEnter" and arb.holds["t"] == s("a")


def test_a_running_task_with_a_new_wish_enters_freed_resources_in_the_same_update() -> None:
    """TeleoR 1.0's re-entry: no waiting for the next percept batch."""
    arb = Arbiter(["t", "u"])
    arb.percept_update()
    arb.respond("t", s("arm", "table1"))
    arb.respond("u", None)
    arb.percept_update()
    assert arb.response_order() == ["t", "u"]
    assert arb.respond("t", s("arm", "table2")).action == "RunLeave"
    arb.respond("u", None)
    assert arb.response_order() == ["t"]
    assert arb.respond("t", s("arm", "table2")).action == "IdleEnter"
    assert arb.holds["t"] == s("arm", "table2") and arb.response_order() == []
    arb.percept_update()


def test_a_task_that_left_asks_again_only_after_the_waiters() -> None:
    arb = scene()
    arb.percept_update()
    assert arb.respond("R", s("c")).action == "RunLeave"       # releases a
    assert arb.response_order() == ["W1", "W2", "W3", "R"]
    with pytest.raises(ArbiterError, match="may not respond"):
        arb.respond("R", s("a"))                               # not before the waiters
    assert arb.respond("W1", s("a")).action == "Acquire"       # the longest waiter gets a
    arb.respond("W2", s("a", "b"))
    arb.respond("W3", s("b"))
    assert arb.respond("R", s("a")).action == "IdleWait" and arb.wait_order()[-1] == "R"


def test_idle_tasks_respond_before_waiters() -> None:
    arb = scene()
    arb.add_task("I")
    arb.percept_update()
    order = arb.response_order()
    assert order.index("I") < order.index("W1")
    arb.respond("R", s("a"))
    with pytest.raises(ArbiterError, match="may not respond"):
        arb.respond("W1", s("a"))                              # I has not responded


def test_removing_a_waiter_closes_the_gap_in_the_wait_order() -> None:
    for how in ("Kill", "Fail"):
        arb = scene()
        arb.remove_task("W2", how)
        assert arb.wait_order() == ["W1", "W3"] and arb.order["W3"] == 2
        assert arb.check_invariants() == []
    arb = scene()
    arb.remove_task("R", "Kill")
    assert arb.in_use() == frozenset() and arb.check_invariants() == []
    with pytest.raises(ArbiterError, match="there is no task"):
        arb.remove_task("R", "Kill")
    with pytest.raises(ArbiterError, match="may not respond"):
        arb.remove_task("W1", "End")     # W1 has responded to this update already


def test_an_end_happens_at_the_tasks_turn() -> None:
    arb = scene()
    arb.percept_update()
    arb.remove_task("R", "End")
    assert arb.respond("W1", s("a")).action == "Acquire"


def test_overlapping_resources_clash() -> None:
    near = {("arm1", "arm2"), ("arm2", "arm1")}
    arb = Arbiter(["t", "u"], overlap=lambda a, b: (a, b) in near)
    arb.percept_update()
    assert arb.respond("t", s("arm1")).action == "IdleEnter"
    assert arb.respond("u", s("arm2")).action == "IdleWait"     # arm2 overlaps arm1
    assert arb.check_invariants() == []
    plain = Arbiter(["t", "u"])
    plain.percept_update()
    plain.respond("t", s("arm1"))
    assert plain.respond("u", s("arm2")).action == "IdleEnter"
