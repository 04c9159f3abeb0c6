"""Runs that explain themselves: task calls and layouts checked before anything runs,
the run stops once every goal holds and the world is still, stuck detection names the
task, the rule and why, and the summary tells done / stuck / failed / out of time."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from sim2d.world import World
from teleor.cli import main
from tests.conftest import ROOT
from tests.sim.helpers import program, run_in

TOWERS = str(ROOT / "examples" / "towers_two_arm.tr")
TOWERS1 = str(ROOT / "examples" / "towers_two_arm.qlg")


@pytest.mark.parametrize("task, message", [
    ("makeTower(arm3, [1, 2, 3], table1)",
     "argument 1 `arm3` is not of type `arm` ::= arm1 | arm2"),
    ("makeTower(arm1, [1, 20], table1)", "`20` is not of type `block` ::= 1..10"),
    ("makeTower(arm1, [1, 2], table7)", "argument 3 `table7` is not of type `table`"),
])
def test_a_task_call_outside_the_programs_types_is_a_usage_error(
        task: str, message: str, capsys: pytest.CaptureFixture[str],
        tmp_path: Path) -> None:
    trace = tmp_path / "t.jsonl"
    code = main(["run", TOWERS, "--task", task, "--trace", str(trace), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2
    assert message in err and "Traceback" not in err
    assert not trace.exists()                   # refused before anything ran


def test_a_layout_with_blocks_outside_the_programs_types_is_refused_with_the_names(
        capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    layout = tmp_path / "big.json"
    layout.write_text('{"table1": [[11, 1]], "table2": [[12], [2]]}')
    code = main(["run", TOWERS, "--layout", str(layout), "--task",
                 "makeTower(arm1, [1, 2], table1)", "--quiet"])
    err = capsys.readouterr().err
    assert code == 2
    assert "blocks 11, 12 outside the program's types" in err and "1..10" in err


def test_the_run_stops_once_every_goal_holds_unless_told_to_keep_running(
        capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["run", TOWERS, "--scenario", "paper", "--quiet"])
    out = capsys.readouterr().out
    assert code == 0 and "result: done: every task's goal holds" in out
    sim = float(out.split("simulated ")[1].split(" s")[0])
    assert sim < 40
    code = main(["run", TOWERS, "--scenario", "paper", "--quiet", "--keep-running",
                 "--max-sim-time", "60"])
    out = capsys.readouterr().out
    assert code == 0 and "simulated 60.0 s" in out


KNOCKED = {"table1": [[1, 2, 3]]}


def test_a_block_knocked_to_the_floor_makes_the_run_stop_as_stuck_and_say_why(
        capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    layout = tmp_path / "k.json"
    layout.write_text(json.dumps(KNOCKED))
    trace = tmp_path / "t.jsonl"
    code = main(["run", TOWERS, "--layout", str(layout), "--task",
                 "makeTower(arm1, [3, 2, 1], table1)", "--disturb", "1: knock 3 left",
                 "--stuck-after", "10", "--quiet", "--trace", str(trace)])
    out = capsys.readouterr().out
    assert code == 1
    last = next(x for x in out.splitlines() if x.startswith("result: "))
    assert last.startswith("result: stuck: task task1 is stuck: in rule 4 of "
                           "moveAcrossToLoc(arm1, 3, 2, table1)")
    assert "block 3 is on the floor, out of every arm's reach" in last
    sim = float(out.split("simulated ")[1].split(" s")[0])
    assert 10 < sim < 20                        # stopped 10 s after the last change
    summary = json.loads(trace.read_text().splitlines()[-1])
    assert summary["outcome"] == "stuck" and "task1" in summary["stuck"]


def test_without_stuck_detection_the_same_run_is_out_of_time() -> None:
    s, _, _ = run_in(World(KNOCKED), program("towers_two_arm.tr"),
                     ("makeTower(arm1, [3, 2, 1], table1)",), disturb=("1: knock 3 left",),
                     stuck_after=0, max_time=40)
    assert s.outcome == "out of time" and not s.done
    assert "after 40 s" in s.reason()


def test_a_task_that_fails_is_failed_in_the_summary() -> None:
    from teleor.lang.parser import parse_text
    from teleor.runtime.evaluator import Program
    src = (ROOT / "examples" / "towers_two_arm.tr").read_text().replace(
        "  true ~> ()\n}", "}", 1)              # moveAcrossToLoc without its last rule
    prog = Program(parse_text(src, "x.tr").program)
    s, _, _ = run_in(World(KNOCKED), prog, ("makeTower(arm1, [3, 2, 1], table1)",),
                     disturb=("1: knock 3 left",), max_time=60)
    assert s.outcome == "failed" and "task1" in s.failed
    assert s.task_outcome("task1").startswith("failed: ")
    assert s.sim_time < 10                      # nothing left could change: it stopped


def test_one_stuck_task_stops_the_run_once_the_others_are_done() -> None:
    prog = program("towers_two_arm.tr")
    s, _, run = run_in(World({"table1": [[1, 2, 3]], "table2": [[4]]}), prog,
                       ("makeTower(arm1, [3, 2, 1], table1)", "makeTower(arm2, [4], table2)"),
                       disturb=("1: knock 3 left",), stuck_after=8, max_time=60)
    assert s.goals["task2"] and s.outcome == "stuck"
    assert "block 3 is on the floor" in s.stuck["task1"] and "task2" not in s.stuck
    assert s.task_outcome("task2") == "done"
