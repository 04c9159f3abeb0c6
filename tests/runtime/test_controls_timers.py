"""Controls from last and new action tuples; clocks and timers."""

from __future__ import annotations

import pytest

from teleor.logic.terms import Atom, Struct
from teleor.runtime.controls import Control, compute_controls, send
from teleor.runtime.timers import SimClock, Timers

A = Atom


def act(name: str, *args: object) -> Struct:
    return Struct(name, tuple(args))  # type: ignore[arg-type]


def texts(cs: list[Control]) -> list[str]:
    return [c.text() for c in cs]


def test_start_stop_and_modify() -> None:
    last = [act("move", 4.5), act("turn", A("left"), 0.5)]
    new = [act("move", 4.0)]
    assert texts(compute_controls(last, new)) == ["stop(turn(left, 0.5))",
                                                  "modify(move(4.5), move(4.0))"]
    assert texts(compute_controls([], new)) == ["start(move(4.0))"]
    assert compute_controls(new, [act("move", 4.0)]) == []
    assert texts(compute_controls(new, [])) == ["stop(move(4.0))"]


def test_resource_arguments_decide_whether_an_action_is_modified_or_replaced() -> None:
    res = {("pickup", 3): (0, 2)}
    last = [act("pickup", A("arm1"), 3, A("table1"))]
    same_arm = [act("pickup", A("arm1"), 4, A("table1"))]
    other_arm = [act("pickup", A("arm2"), 3, A("table1"))]
    assert texts(compute_controls(last, same_arm, resource_args=res)) == [
        "modify(pickup(arm1, 3, table1), pickup(arm1, 4, table1))"]
    assert texts(compute_controls(last, other_arm, resource_args=res)) == [
        "stop(pickup(arm1, 3, table1))", "start(pickup(arm2, 3, table1))"]


def test_discrete_actions_are_done_once_per_new_firing() -> None:
    disc = frozenset({("beep", 0)})
    beep = act("beep")
    assert texts(compute_controls([], [beep], discrete=disc, new_discrete=[beep])) == ["do(beep())"]
    # the same firing continues: nothing is sent again, and a discrete action is never stopped
    assert compute_controls([beep], [beep], discrete=disc) == []
    assert compute_controls([beep], [], discrete=disc) == []


class Recorder:
    def __init__(self) -> None:
        self.log: list[str] = []

    def start(self, a: object) -> None:
        self.log.append(f"start {a!r}")

    def stop(self, a: object) -> None:
        self.log.append(f"stop {a!r}")

    def modify(self, old: object, new: object) -> None:
        self.log.append("modify")

    def do(self, a: object) -> None:
        self.log.append("do")


def test_send_calls_the_robot_interface_in_order() -> None:
    r = Recorder()
    send(r, compute_controls([act("move", 1)], [act("move", 2), act("turn", 1)]))
    assert r.log[0] == "modify" and r.log[1].startswith("start")


def test_sim_clock_and_timers() -> None:
    clock = SimClock()
    timers = Timers()
    timers.set("min", 2.0)
    timers.set("step", 1.0)
    timers.set("step", 3.0)  # replaced
    assert timers.next_deadline() == 2.0
    clock.advance(2.5)
    assert timers.expired(clock.now()) == ["min"]
    assert timers.next_deadline() == 3.0 and len(timers) == 1
    timers.cancel("step")
    assert timers.next_deadline() is None and timers.expired(100.0) == []
    with pytest.raises(ValueError):
        clock.advance(-1)
    with pytest.raises(ValueError):
        clock.set(1.0)
