"""The package's public API: teleor.load, the agents' boundary (text or terms in, Action
objects out, bad input refused loudly), and the README's example run as it stands."""

from __future__ import annotations

import contextlib
import io
import os
import re
import threading
from pathlib import Path
from typing import Any

import pytest

import teleor
from teleor.diagnostics import DiagnosticError
from teleor.facts import term_of
from teleor.lang.parser import parse_query
from tests.conftest import ROOT

TOWERS = str(ROOT / "examples" / "towers_two_arm.tr")
ON_TABLE = ["on(1, table1)", "on(2, table1)", "on(3, table1)"]


class Recorder:
    def __init__(self) -> None:
        self.calls: list[tuple[str, Any]] = []
        self.done = threading.Event()

    def start(self, action: teleor.Action) -> None:
        self.calls.append(("start", action))
        self.done.set()

    def stop(self, action: teleor.Action) -> None:
        self.calls.append(("stop", action))

    def modify(self, old: teleor.Action, new: teleor.Action) -> None:
        self.calls.append(("modify", (old, new)))

    def do(self, action: teleor.Action) -> None:
        self.calls.append(("do", action))


@pytest.fixture(scope="module")
def towers() -> teleor.Program:
    return teleor.load(TOWERS)


def test_the_readme_python_example_runs_as_it_stands_and_prints_what_it_says() -> None:
    text = (ROOT / "README.md").read_text()
    section = text[text.index("## Using teleor from Python"):]
    code = re.search(r"```python\n(.*?)```", section, re.S)
    assert code is not None
    out = io.StringIO()
    cwd = os.getcwd()
    os.chdir(ROOT)
    try:
        with contextlib.redirect_stdout(out):
            exec(compile(code.group(1), "README.md", "exec"), {"__name__": "__readme__"})
    finally:
        os.chdir(cwd)
    printed = out.getvalue().splitlines()
    # every "# prints: X" / "# X" comment after a print says what that line printed
    assert printed[0] == "start pickup ('arm1', 2, 'table1')"
    assert printed[1] == "['arm1', 'table1']"
    assert printed[2] == "percept `on(1, table9)` refused: argument 2 `table9` is not of type `loc`"
    assert printed[3] == "[Command('start(pickup(arm1, 2, table1))')]"
    assert printed[4] == ("[Command('stop(pickup(arm1, 2, table1))'), "
                          "Command('start(putdown(arm1, 3, table1))')]")
    for line in printed[1:]:  # each printed line appears in the block's comments
        assert line in code.group(1) or line.startswith("start ")


def test_agent_takes_text_or_terms_and_returns_commands(towers: teleor.Program) -> None:
    robot = Recorder()
    agent = teleor.Agent(towers, robot)
    agent.start_task("a", "makeTower(arm1, [2, 1], table1)")
    sent = agent.percepts(["on(1, table1)", term_of(parse_query("on(2, table1)"), towers.db)],  # type: ignore[arg-type]
                          time=0.0)
    assert [str(c) for c in sent] == ["start(pickup(arm1, 2, table1))"]
    assert sent[0].kind == "start" and sent[0].action.name == "pickup"
    assert robot.calls == [("start", sent[0].action)]
    assert isinstance(robot.calls[0][1], teleor.Action)
    assert robot.calls[0][1].args == ("arm1", 2, "table1")
    assert agent.tasks == {"a": "makeTower(arm1, [2, 1], table1)"}
    assert agent.state["a"]["status"] == "running" and agent.failed == {}
    stops = agent.kill_task("a")
    assert [str(c) for c in stops] == ["stop(pickup(arm1, 2, table1))"]
    assert agent.tasks == {} and agent.state == {}


def test_update_adds_and_removes_and_time_moves_forward_only(towers: teleor.Program) -> None:
    agent = teleor.Agent(towers, tasks=[("a", "makeTower(arm1, [2, 1], table1)")])
    agent.percepts(["on(1, table1)", "on(2, table1)"], time=1.0)
    sent = agent.update(add=["holding(arm1, 2)"], remove=["on(2, _)"], time=2.0)
    assert [str(c) for c in sent] == ["stop(pickup(arm1, 2, table1))",
                                      "start(putdown(arm1, 1, table1))"]
    assert agent.time == 2.0
    with pytest.raises(ValueError, match="time goes back"):
        agent.advance(1.0)


@pytest.mark.parametrize("fact, reason", [
    ("on(1, table9)", "argument 2 `table9` is not of type `loc`"),
    ("on(1, ", "does not parse"),
    ("on(X, table1)", "must be ground"),
    ("seen(1)", "seen/1 is not a declared percept (declared: holding/2, on/2)"),
    ("on(1, table1, 2)", "on/3 is not a declared percept"),
    ("on(1 / 0, table1)", "cannot be evaluated"),
])
def test_a_bad_percept_raises_naming_the_fact_and_the_reason(towers: teleor.Program, fact: str,
                                                             reason: str) -> None:
    robot = Recorder()
    agent = teleor.Agent(towers, robot, tasks=[("a", "makeTower(arm1, [2, 1], table1)")])
    with pytest.raises(ValueError) as err:
        agent.percepts(["on(2, table1)", fact], time=0.0)
    assert f"`{fact}`" in str(err.value) and reason in str(err.value)
    assert robot.calls == [] and agent.time == 0.0  # nothing of the batch was used


def test_other_bad_input_is_refused_loudly(towers: teleor.Program) -> None:
    agent = teleor.Agent(towers)
    with pytest.raises(ValueError, match="not one fact"):
        agent.percepts("on(1, table1)")       # a string where a list belongs
    with pytest.raises(ValueError, match="neither program text nor a term"):
        agent.percepts([("on", 1, "table1")])  # type: ignore[list-item]
    with pytest.raises(ValueError, match="not a ground call of a procedure"):
        agent.start_task("a", "noSuchProc(1)")
    with pytest.raises(ValueError, match="not a ground call"):
        teleor.Agent(towers, tasks=[("a", "makeTower(arm1, L, table1)")])
    agent.start_task("a", "makeTower(arm1, [1], table1)")
    with pytest.raises(ValueError, match="exists already"):
        agent.start_task("a", "makeTower(arm1, [1], table1)")
    with pytest.raises(ValueError, match="no task named b"):
        agent.kill_task("b")


def test_action_args_are_python_values() -> None:
    from teleor.logic.terms import Atom, Struct, make_list
    act = teleor.Action(Struct("go", (Atom("left"), 2.5, "a string", make_list([1, 2]),
                                      Struct("()", (1, Atom("b"))), Struct("at", (3, 4)))))
    assert act.name == "go"
    assert act.args[:5] == ("left", 2.5, "a string", [1, 2], (1, "b"))
    assert isinstance(act.args[5], teleor.Compound)
    assert act.args[5].name == "at" and act.args[5].args == (3, 4)
    assert str(act) == 'go(left, 2.5, "a string", [1, 2], (1, b), at(3, 4))'
    assert act == teleor.Action(act.term) and hash(act) == hash(teleor.Action(act.term))
    assert teleor.Action(Atom("halt")).args == ()


def test_real_time_agent_reads_text_and_hands_the_robot_actions(towers: teleor.Program) -> None:
    robot = Recorder()
    agent = teleor.RealTimeAgent(towers, robot, tasks=[("t1", "makeTower(arm1, [1, 2, 3], table1)")])
    agent.start()
    try:
        agent.percepts(ON_TABLE)
        assert agent.wait_idle() and robot.done.wait(5)
        kind, action = robot.calls[0]
        assert (kind, str(action), action.args) == ("start", "pickup(arm1, 2, table1)",
                                                    ("arm1", 2, "table1"))
        assert agent.state["t1"]["holds"] == ["arm1", "table1"]
        with pytest.raises(ValueError, match=r"`on\(1, table9\)` refused"):
            agent.percepts(["on(1, table9)"])
        assert agent.rejected == 0 and agent.errors == [] and agent.failed == {}
    finally:
        agent.stop()


def test_a_sensor_thread_can_have_bad_facts_reported_and_counted(towers: teleor.Program) -> None:
    seen: list[tuple[str, str]] = []
    robot = Recorder()
    agent = teleor.RealTimeAgent(towers, robot, tasks=[("t1", "makeTower(arm1, [1, 2, 3], table1)")],
                                 on_rejected=lambda fact, why: seen.append((fact, why)))
    agent.start()
    try:
        agent.percepts([*ON_TABLE, "on(1, table9)", "wet(floor)"])  # two bad, three good
        assert agent.wait_idle() and robot.done.wait(5)
        assert agent.rejected == 2
        assert [f for f, _ in seen] == ["on(1, table9)", "wet(floor)"]
        assert "is not of type `loc`" in seen[0][1] and "not a declared percept" in seen[1][1]
        assert str(robot.calls[0][1]) == "pickup(arm1, 2, table1)"  # the good facts were used
    finally:
        agent.stop()


def test_load_reports_every_error_as_diagnostics(tmp_path: Path) -> None:
    bad = tmp_path / "bad.tr"
    bad.write_text("percept on: (num, num)\nq(X) <= on(X)\np: ()\np() {\n  true ~> fly()\n}\n")
    with pytest.raises(DiagnosticError) as err:
        teleor.load(str(bad))
    assert sorted(d.code.code for d in err.value.diagnostics) == ["arity-mismatch",
                                                                  "undefined-action"]
    with pytest.raises(AttributeError):
        teleor.no_such_thing  # noqa: B018
    assert teleor.SimClock and teleor.WallClock and teleor.RobotInterface is teleor.Robot


def test_messages_and_agent_addresses_as_text_and_timers_by_advance() -> None:
    program = teleor.load(str(ROOT / "examples" / "task_wrapper.tr"))
    sink_events: list[dict[str, Any]] = []

    class Sink:
        def emit(self, event: dict[str, Any]) -> None:
            sink_events.append(event)
    agent = teleor.Agent(program, tasks=[("t", "task_wrapper(collect_bottle(), bill@phone.home)")],
                         trace=Sink())
    assert [str(c) for c in agent.percepts(["see(bottle, centre, 0.05)"], time=0.0)] == \
        ["do(close_gripper())"]
    assert agent.wakeup == 2.0
    assert [str(c) for c in agent.advance(10.0)] == ["do(close_gripper())"] * 3  # 3 repeats
    sent = [m for e in sink_events if e["event"] == "round" for m in e["messages"]]
    assert sent == [{"message": "help(close_gripper(), wait(2, repeat(3)))",
                     "to": "bill@phone.home"}]
    # Bill's agent answers; handle_message forgets the error and collecting starts again
    again = agent.message("retry(close_gripper())", "bill@phone.home", time=11.0)
    assert [str(c) for c in again] == ["do(close_gripper())"]
    with pytest.raises(ValueError, match="message `retry\\(` does not parse"):
        agent.message("retry(", "bill@phone.home")
    with pytest.raises(ValueError, match="not ground"):
        agent.message("retry(X)", "bill@phone.home")


def test_a_percept_script_message_from_an_agent_address(tmp_path: Path,
                                                        capsys: pytest.CaptureFixture[str]) -> None:
    from teleor.cli import main
    script = tmp_path / "s.jsonl"
    script.write_text('{"t": 0.0, "percepts": []}\n'
                      '{"t": 1.0, "message": "retry(close_gripper())", "from": "bill@phone.home"}\n'
                      '{"t": 2.0, "percepts": ["on(1, table1) & on(2, table1)"]}\n')
    status = main(["trace", str(ROOT / "examples" / "task_wrapper.tr"), "--task",
                   "task_wrapper(collect_bottle(), bill@phone.home)", "--percepts", str(script)])
    err = capsys.readouterr().err
    assert status == 2 and "s.jsonl:3:1" in err and "conjunction (`&`) cannot be used as a term" in err
    assert "s.jsonl:2" not in err   # the address after "from" reads as a term


def test_the_engines_own_round_is_still_reachable(towers: teleor.Program) -> None:
    from teleor.runtime.beliefs import Update
    agent = teleor.Agent(towers)
    agent.start_task("a", term_of(parse_query("makeTower(arm1, [2, 1], table1)"), towers.db))  # type: ignore[arg-type]
    facts = [term_of(parse_query(f), towers.db) for f in ("on(1, table1)", "on(2, table1)")]  # type: ignore[arg-type]
    r = agent.step(0.0, agent.store.apply(Update(percepts=facts, time=0.0, new_percepts=True)))
    assert [c.text() for c in r.rounds["a"].controls] == ["start(pickup(arm1, 2, table1))"]
    assert agent.runtime.arbiter.status["a"] == "running"


def test_texts_read_before_are_checked_again_every_time(towers: teleor.Program) -> None:
    from teleor.api import Reader
    reader = Reader(towers)
    first = reader.percept("on(1, table1)")
    assert reader.percept("on(1, table1)") is first        # read once, shared (ground)
    for _ in range(2):
        with pytest.raises(ValueError, match="not of type `loc`"):
            reader.percept("on(1, table9)")
    pattern = reader.pattern("on(X, _)")
    assert reader.pattern("on(X, _)") is not pattern       # variables are never shared
