"""Unexpected exceptions in a round (issue #15): the task at fault fails, its actions are
stopped and its resources released, the update completes for the other tasks, and the
agent keeps going; errors are kept in a bounded window with counts."""

from __future__ import annotations

from typing import Any

import pytest

from teleor.logic.terms import Term
from teleor.runtime.agent import Agent
from teleor.runtime.evaluator import Evaluator, Program
from teleor.runtime.faults import ErrorLog
from teleor.runtime.realtime import RealTimeAgent
from teleor.runtime.replay import ROUND_WINDOW, Replay, ScriptLine
from teleor.runtime.trace import ListSink
from tests.runtime.test_realtime import ONE_ARM, TABLE, Recorder, t


def _break_task(monkeypatch: pytest.MonkeyPatch, victim: list[Evaluator], rule_no: int,
                exc: BaseException) -> None:
    """Make evaluating rule ``rule_no`` (0-based) of any procedure raise ``exc`` in the
    evaluators listed in ``victim``."""
    real = Evaluator._try_rule

    def broken(self: Evaluator, rule: Any, *args: Any) -> Any:
        if self in victim and rule.index == rule_no:
            raise exc
        return real(self, rule, *args)
    monkeypatch.setattr(Evaluator, "_try_rule", broken)


def test_a_fault_in_one_tasks_round_fails_it_and_the_other_gets_the_arm(
        monkeypatch: pytest.MonkeyPatch) -> None:
    robot = Recorder()
    sink = ListSink()
    agent = RealTimeAgent(ONE_ARM, robot, [("a", t(ONE_ARM, "makeTower([2, 1])")),
                                           ("b", t(ONE_ARM, "makeTower([4, 3])"))], sink,
                          monitor=True).start()
    try:
        agent.percepts([t(ONE_ARM, f) for f in TABLE])
        assert agent.wait_idle()
        assert robot.sent == ["start(pickup(arm1, 2, table1))"]
        assert agent.state()["b"]["status"] == "waiting"
        victim = [agent.replay.agent.tasks["a"]]
        _break_task(monkeypatch, victim, 1, RuntimeError("boom"))
        agent.update(add=[t(ONE_ARM, "on(5, table1)")])
        assert agent.wait_idle()
        # a's action stopped, the arm released, b took it in the same update
        assert robot.sent[1:] == ["stop(pickup(arm1, 2, table1))",
                                  "start(pickup(arm1, 4, table1))"]
        assert set(agent.state()) == {"b"} and agent.state()["b"]["status"] == "running"
        why = agent.failed["a"]
        assert why.startswith("[task-fault] internal fault in rule 2 of ") and "boom" in why
        assert any(e.startswith("task a failed: [task-fault]") for e in agent.errors)
        # later rounds are normal: no "percept update before every task responded"
        agent.update(add=[t(ONE_ARM, "holding(arm1, 4)")], remove=[t(ONE_ARM, "on(4, table1)")])
        assert agent.wait_idle()
        assert robot.sent[-2:] == ["stop(pickup(arm1, 4, table1))",
                                   "start(putdown(arm1, 3, table1))"]
        assert not [e for e in agent.errors if "responded" in e]
    finally:
        agent.stop()
    failed = [e for e in sink.events if e["event"] == "arbiter" and "a" in e["failed"]]
    assert failed and ["a", "Fail", None] in failed[0]["sequence"]


def test_the_deterministic_agent_fails_only_the_faulty_task(
        monkeypatch: pytest.MonkeyPatch) -> None:
    agent = Agent(ONE_ARM)
    agent.start_task("a", t(ONE_ARM, "makeTower([2, 1])"))
    agent.start_task("b", t(ONE_ARM, "makeTower([4, 3])"))
    agent.store.perceive([t(ONE_ARM, f) for f in TABLE])
    agent.step(0.0, None)
    _break_task(monkeypatch, [agent.tasks["a"]], 0, ZeroDivisionError("division by zero"))
    out = agent.step(1.0, None)
    assert [c.text() for c in out.rounds["a"].controls] == ["stop(pickup(arm1, 2, table1))"]
    assert "ZeroDivisionError" in agent.failed["a"]
    assert agent.arbiter.check_invariants() == []
    assert agent.state()["b"]["status"] == "running"
    agent.step(2.0, None)        # the next update starts: the arbiter was not left mid-way


@pytest.mark.parametrize("exc", [KeyboardInterrupt(), SystemExit(4)])
def test_a_robot_raising_keyboardinterrupt_or_systemexit_does_not_end_the_agent(
        exc: BaseException) -> None:
    class Rude(Recorder):
        def start(self, a: Term) -> None:
            raise exc
    agent = RealTimeAgent(ONE_ARM, Rude(), [("a", t(ONE_ARM, "makeTower([2, 1])"))]).start()
    try:
        agent.percepts([t(ONE_ARM, f) for f in TABLE])
        assert agent.wait_idle()
        assert agent._thread is not None and agent._thread.is_alive()
        assert agent.errors and type(exc).__name__ in agent.errors[0]
        agent.update(add=[t(ONE_ARM, "holding(arm1, 2)")], remove=[t(ONE_ARM, "on(2, table1)")])
        assert agent.wait_idle()
        assert agent._thread.is_alive() and len(agent.errors) == 2
    finally:
        agent.stop()


def test_the_error_log_keeps_a_bounded_window_and_counts_everything() -> None:
    log = ErrorLog(limit=10)
    for i in range(25):
        log.append(f"robot interface: fault {i}")
    log.append("kill_task: no task named x")
    assert len(log) == 10 and log[-1] == "kill_task: no task named x"
    assert log[0] == "robot interface: fault 16"
    assert log.total == 26 and log.dropped == 16
    assert log.counts == {"robot interface": 25, "kill_task": 1}


def test_single_task_replay_keeps_a_bounded_window_of_rounds() -> None:
    r = Replay(ONE_ARM, t(ONE_ARM, "makeTower([2, 1])"), ListSink())
    for i in range(ROUND_WINDOW + 50):
        r.feed(ScriptLine(i + 1, float(i), "time"))
    assert len(r.rounds) == ROUND_WINDOW and r.round_count == ROUND_WINDOW + 50


def test_a_fault_in_a_single_task_replay_fails_the_task(monkeypatch: pytest.MonkeyPatch) -> None:
    r = Replay(ONE_ARM, t(ONE_ARM, "makeTower([2, 1])"), ListSink())
    r.feed(ScriptLine(1, 0.0, "percepts", [t(ONE_ARM, f) for f in TABLE]))
    _break_task(monkeypatch, [r.task], 0, TypeError("bad operand"))
    r.feed(ScriptLine(2, 1.0, "delta", [t(ONE_ARM, "on(5, table1)")]))
    assert r.task.failed is not None and r.task.failed.code == "task-fault"
    assert [c.text() for c in r.rounds[-1].controls] == ["stop(pickup(arm1, 2, table1))"]


def test_kill_task_of_an_unknown_name_says_so() -> None:
    agent = Agent(ONE_ARM)
    agent.start_task("a", t(ONE_ARM, "makeTower([2, 1])"))
    with pytest.raises(ValueError, match="no task named nobody .tasks: a"):
        agent.kill_task("nobody")


def test_a_fault_outside_any_rule_names_the_rule_that_fired_last(
        monkeypatch: pytest.MonkeyPatch) -> None:
    agent = Agent(ONE_ARM)
    agent.start_task("a", t(ONE_ARM, "makeTower([2, 1])"))
    agent.store.perceive([t(ONE_ARM, f) for f in TABLE])
    agent.step(0.0, None)
    ev = agent.tasks["a"]

    def boom(*args: Any, **kwargs: Any) -> Any:
        raise MemoryError("out of memory")
    monkeypatch.setattr(ev, "step", boom)
    out = agent.step(1.0, None)
    assert [c.text() for c in out.rounds["a"].controls] == ["stop(pickup(arm1, 2, table1))"]
    assert agent.failed["a"].startswith("[task-fault] internal fault in ")
    assert "fired last: MemoryError: out of memory" in agent.failed["a"]
    assert agent.arbiter.tasks == [] and agent.arbiter.check_invariants() == []
