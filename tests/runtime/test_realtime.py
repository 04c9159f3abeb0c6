"""The threaded real-time agent: percepts and messages from other threads, timers on the
wall clock, faults reported while the tasks carry on."""

from __future__ import annotations

import threading
import time

from teleor.facts import term_of
from teleor.lang.parser import parse_file, parse_query, parse_text
from teleor.logic.terms import Atom, Term, term_text
from teleor.runtime.evaluator import Program
from teleor.runtime.realtime import RealTimeAgent
from teleor.runtime.trace import ListSink
from tests.conftest import ROOT

ONE_ARM = Program(parse_file(str(ROOT / "examples" / "towers_one_arm.tr")).program)


def t(p: Program, text: str) -> Term:
    return term_of(parse_query(text), p.db)  # type: ignore[arg-type]


class Recorder:
    def __init__(self, fail_on: str = "") -> None:
        self.sent: list[str] = []
        self.fail_on = fail_on
        self.threads: set[str] = set()

    def _rec(self, text: str) -> None:
        self.threads.add(threading.current_thread().name)
        if self.fail_on and text.startswith(self.fail_on):
            raise RuntimeError("motor driver offline")
        self.sent.append(text)

    def start(self, a: Term) -> None:
        self._rec(f"start({term_text(a)})")

    def stop(self, a: Term) -> None:
        self._rec(f"stop({term_text(a)})")

    def modify(self, old: Term, new: Term) -> None:
        self._rec(f"modify({term_text(old)}, {term_text(new)})")

    def do(self, a: Term) -> None:
        self._rec(f"do({term_text(a)})")


TABLE = ["on(1, table1)", "on(2, table1)", "on(3, table1)", "on(4, table1)"]


def test_percepts_from_another_thread_drive_two_tasks_through_the_arbiter() -> None:
    robot = Recorder()
    agent = RealTimeAgent(ONE_ARM, robot, [("a", t(ONE_ARM, "makeTower([2, 1])")),
                                           ("b", t(ONE_ARM, "makeTower([4, 3])"))]).start()
    try:
        sensor = threading.Thread(target=lambda: agent.percepts(
            [t(ONE_ARM, f) for f in TABLE]), name="sensor")
        sensor.start()
        sensor.join()
        assert agent.wait_idle()
        assert robot.sent == ["start(pickup(arm1, 2, table1))"]
        assert robot.threads == {"teleor-agent"}
        assert agent.state()["a"]["status"] == "running"
        assert agent.state()["b"]["status"] == "waiting"
        agent.update(add=[t(ONE_ARM, "holding(arm1, 2)")], remove=[t(ONE_ARM, "on(2, table1)")])
        assert agent.wait_idle()
        assert robot.sent[-2:] == ["stop(pickup(arm1, 2, table1))",
                                   "start(putdown(arm1, 1, table1))"]
        agent.kill_task("a")
        assert agent.wait_idle()
        assert robot.sent[-1] == "stop(putdown(arm1, 1, table1))"
        assert "a" not in agent.state()
    finally:
        agent.stop()


def test_batches_that_queue_up_are_merged_into_one_update() -> None:
    robot = Recorder()
    sink = ListSink()
    agent = RealTimeAgent(ONE_ARM, robot, [("a", t(ONE_ARM, "makeTower([2, 1])"))], sink)
    for k in range(5):                  # queued before the agent thread runs
        agent.percepts([t(ONE_ARM, f) for f in TABLE[: k + 1]])
    agent.start()
    try:
        assert agent.wait_idle()
        updates = [e for e in sink.events if e["event"] == "percepts"]
        assert len(updates) == 1 and len(updates[0]["facts"]) == 4
    finally:
        agent.stop()


def test_timers_fire_on_the_wall_clock() -> None:
    src = """
durative move: (num)
durative turn: (num)
percept go: ()
tel_start walk: ()
walk() {
  go() ~> move(1) for 0.2; turn(1)
}
"""
    result = parse_text(src)
    assert result.ok, [d.message for d in result.diagnostics]
    p = Program(result.program)
    robot = Recorder()
    agent = RealTimeAgent(p, robot, [("w", Atom("walk"))]).start()
    try:
        agent.percepts([Atom("go")])
        assert agent.wait_idle()
        assert robot.sent == ["start(move(1))"]
        time.sleep(0.5)                  # no percepts arrive: the timed step still happens
        assert robot.sent == ["start(move(1))", "stop(move(1))", "start(turn(1))"]
    finally:
        agent.stop()


def test_a_robot_fault_is_reported_and_the_agent_carries_on() -> None:
    robot = Recorder(fail_on="start(pickup")
    agent = RealTimeAgent(ONE_ARM, robot, [("a", t(ONE_ARM, "makeTower([2, 1])"))]).start()
    try:
        agent.percepts([t(ONE_ARM, f) for f in TABLE])
        assert agent.wait_idle()
        assert agent.errors == ["robot interface: start(pickup(arm1, 2, table1)) raised "
                                "RuntimeError: motor driver offline"]
        agent.update(add=[t(ONE_ARM, "holding(arm1, 2)")], remove=[t(ONE_ARM, "on(2, table1)")])
        assert agent.wait_idle()
        assert robot.sent[-1] == "start(putdown(arm1, 1, table1))"
        agent.kill_task("nobody")
        assert agent.wait_idle()
        assert agent.errors[-1] == "kill_task: no task named nobody"
    finally:
        agent.stop()


def test_a_real_time_trace_conforms_up_to_a_kill() -> None:
    from teleor.runtime.tracecheck import replay_arbiter
    sink = ListSink()
    agent = RealTimeAgent(ONE_ARM, Recorder(), [("a", t(ONE_ARM, "makeTower([2, 1])")),
                                                ("b", t(ONE_ARM, "makeTower([4, 3])"))],
                          sink).start()
    try:
        agent.percepts([t(ONE_ARM, f) for f in TABLE])
        agent.wait_idle()
        agent.update(add=[t(ONE_ARM, "holding(arm1, 2)")], remove=[t(ONE_ARM, "on(2, table1)")])
        agent.wait_idle()
        agent.kill_task("a")
        agent.wait_idle()
        agent.percepts([t(ONE_ARM, f) for f in TABLE])
        agent.wait_idle()
    finally:
        agent.stop()
    r = replay_arbiter([e for e in sink.events if e["event"] == "arbiter"])
    assert r.updates >= 3 and r.lifecycle == 1     # the kill is a spec action: checked too
