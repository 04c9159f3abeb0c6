"""A task that faults in a round stops the robot actions that were running before that
round -- the ones the robot was actually sent -- and nothing else: the failed round's
controls were never sent, so its new actions were never started.  (The fault here is a
`++` action that divides by zero; the round's robot actions and its `++` run together.)"""

from __future__ import annotations

from pathlib import Path

import pytest

import teleor

PROGRAM = """\
def thing ::= a | b
percept see(thing)
tel_action go()
tel_action walk()
act hi(num)
dyn seen(num)
hi(N) ~> remember([seen(1 / N)])
tel_start p()
p() {
  see(b) ~> go() ++ hi(0)
  see(a) ~> walk() ++ hi(0)
  true ~> go() ++ hi(1)
}
"""


def agent(tmp_path: Path) -> teleor.Agent:
    path = tmp_path / "fault.qlg"
    path.write_text(PROGRAM)
    return teleor.Agent(teleor.load(str(path)))


def test_a_fault_in_a_later_round_stops_what_was_running_not_what_was_never_started(
        tmp_path: Path) -> None:
    a = agent(tmp_path)
    a.start_task("t", "p()")
    assert [str(c) for c in a.percepts([])] == ["start(go())"]
    sent = [str(c) for c in a.percepts(["see(a)"])]
    assert sent == ["stop(go())"]          # go() was running; walk() was never started
    assert "division by zero" in a.failed["t"]


def test_a_fault_in_the_first_round_sends_nothing(tmp_path: Path) -> None:
    a = agent(tmp_path)
    a.start_task("t", "p()")
    assert [str(c) for c in a.percepts(["see(b)"])] == []   # nothing ran, nothing to stop
    assert "division by zero" in a.failed["t"]


def test_a_fault_with_the_same_action_running_stops_it(tmp_path: Path) -> None:
    a = agent(tmp_path)
    a.start_task("t", "p()")
    assert [str(c) for c in a.percepts([])] == ["start(go())"]
    # the new firing's action is go() again: it was running, so it is stopped
    assert [str(c) for c in a.percepts(["see(b)"])] == ["stop(go())"]


def test_an_internal_fault_after_the_round_chose_its_actions_stops_the_earlier_ones(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from teleor.runtime.evaluator import Evaluator
    a = agent(tmp_path)
    a.start_task("t", "p()")
    assert [str(c) for c in a.percepts([])] == ["start(go())"]

    def boom(*args: object, **kw: object) -> None:
        raise RuntimeError("boom")

    monkeypatch.setattr(Evaluator, "_run_aux", boom)   # raises once walk() was chosen
    sent = [str(c) for c in a.percepts(["see(a)"])]
    assert sent == ["stop(go())"]
    assert "internal fault" in a.failed["t"] and "boom" in a.failed["t"]
