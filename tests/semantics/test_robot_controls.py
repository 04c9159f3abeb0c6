"""The controls reach the robot interface (docs/trace.md): ``redo`` of ``wait ... repeat``
is its own call when the robot has one, stop then start when it has not; a change of a
resource argument is a stop and a start, of another argument a modify (point 6)."""

from __future__ import annotations

from teleor.logic.terms import Atom, Struct, Term, term_text
from teleor.runtime.controls import Control, compute_controls, send


class Robot:
    def __init__(self) -> None:
        self.log: list[str] = []

    def start(self, action: Term) -> None:
        self.log.append(f"start {term_text(action)}")

    def stop(self, action: Term) -> None:
        self.log.append(f"stop {term_text(action)}")

    def modify(self, old: Term, new: Term) -> None:
        self.log.append(f"modify {term_text(old)} {term_text(new)}")

    def do(self, action: Term) -> None:
        self.log.append(f"do {term_text(action)}")


class RedoRobot(Robot):
    def redo(self, action: Term) -> None:
        self.log.append(f"redo {term_text(action)}")


CLOSE = Struct("close", (Atom("g1"),))


def test_redo_is_the_robots_own_call_or_stop_then_start() -> None:
    plain, own = Robot(), RedoRobot()
    send(plain, [Control("redo", CLOSE)])
    send(own, [Control("redo", CLOSE)])
    assert plain.log == ["stop close(g1)", "start close(g1)"]
    assert own.log == ["redo close(g1)"]


def test_only_a_running_durative_action_is_redone() -> None:
    got = compute_controls([CLOSE], [CLOSE], redo=[CLOSE])
    assert [c.text() for c in got] == ["redo(close(g1))"]
    got = compute_controls([], [CLOSE], redo=[CLOSE])        # not running yet: a start
    assert [c.text() for c in got] == ["start(close(g1))"]


def test_a_resource_argument_is_part_of_an_actions_identity() -> None:
    def pick(arm: str, n: int) -> Term:
        return Struct("pickup", (Atom(arm), n))
    res = {("pickup", 2): (0,)}
    assert [c.text() for c in compute_controls([pick("arm1", 1)], [pick("arm2", 1)],
                                               resource_args=res)] == [
        "stop(pickup(arm1, 1))", "start(pickup(arm2, 1))"]
    assert [c.text() for c in compute_controls([pick("arm1", 1)], [pick("arm1", 2)],
                                               resource_args=res)] == [
        "modify(pickup(arm1, 1), pickup(arm1, 2))"]
