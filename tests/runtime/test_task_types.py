"""A task call outside its procedure's declared types is refused at every door a task comes
in by: `teleor trace`, `teleor agent`, the shell's `start`, the Python API's `start_task`
(and `teleor run`, tests/sim/test_run_explains.py), with the same message; a well-typed
call starts."""

from __future__ import annotations

import io
from pathlib import Path

import pytest

import teleor
from teleor import cli
from teleor.shell import Shell
from tests.conftest import ROOT

TOWERS = str(ROOT / "examples" / "towers_two_arm.tr")

BAD = [
    ("makeTower(arm3, [1, 2, 3], table1)",
     "argument 1 `arm3` is not of type `arm` ::= arm1 | arm2"),
    ("makeTower(arm1, [1, 20], table1)", "`20` is not of type `block` ::= 1..10"),
    ("makeTower(arm1, [1, 2], table7)", "argument 3 `table7` is not of type `table`"),
]


@pytest.mark.parametrize("task, message", BAD)
def test_trace_refuses_an_ill_typed_task_call_before_anything_runs(
        task: str, message: str, capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    script = tmp_path / "p.jsonl"
    script.write_text('{"t": 0.0, "percepts": ["on(1, table1)"]}\n')
    code = cli.main(["trace", TOWERS, "--task", task, "--percepts", str(script)])
    out, err = capsys.readouterr()
    assert code == 2
    assert message in err and "Traceback" not in err
    assert out == ""                            # no round ran, no control was printed


@pytest.mark.parametrize("task, message", BAD)
def test_agent_refuses_an_ill_typed_task_call_before_it_connects(
        task: str, message: str, capsys: pytest.CaptureFixture[str]) -> None:
    # the port is one nothing listens on: the call is refused before any connection
    code = cli.main(["agent", TOWERS, "--name", "a", "--host", "lab", "--task", task,
                     "--broker", "mqtt://127.0.0.1:9"])
    err = capsys.readouterr().err
    assert code == 2
    assert message in err and "Traceback" not in err


@pytest.mark.parametrize("task, message", BAD)
def test_the_api_refuses_an_ill_typed_task_call(task: str, message: str) -> None:
    agent = teleor.Agent(teleor.load(TOWERS))
    with pytest.raises(ValueError, match="task call refused") as err:
        agent.start_task("t", task)
    assert message in str(err.value)
    agent.start_task("t", "makeTower(arm1, [1, 2], table1)")   # a good one starts


def test_the_shell_refuses_an_ill_typed_task_call() -> None:
    out = io.StringIO()
    sh = Shell(out)
    assert sh.load(TOWERS)
    sh.run(iter(["start a = makeTower(arm3, [1], table1)", "tasks",
                 "start b = makeTower(arm1, [1], table1)", "tasks"]))
    lines = out.getvalue().splitlines()[1:]
    assert lines[0] == ("error: `makeTower(arm3, [1], table1)`: argument 1 `arm3` is not of "
                        "type `arm` ::= arm1 | arm2")
    assert lines[1] == "no tasks"
    assert lines[2] == "started b: makeTower(arm1, [1], table1)"
