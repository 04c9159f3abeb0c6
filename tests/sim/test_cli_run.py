"""`teleor run`: exit codes, outputs, and readable errors for bad input."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest
from PIL import Image

from teleor.cli import main
from tests.conftest import ROOT
from tests.needs import needs

TOWERS = str(ROOT / "examples" / "towers_two_arm.tr")


def test_run_builds_the_towers_and_writes_the_gif_and_trace(tmp_path: Path,
                                                           capsys: pytest.CaptureFixture[str]) -> None:
    gif, trace = tmp_path / "t.gif", tmp_path / "t.jsonl"
    code = main(["run", TOWERS, "--scenario", "paper", "--until-done", "--record", str(gif),
                 "--trace", str(trace)])
    out = capsys.readouterr().out
    assert code == 0, out
    assert "result: done: every task's goal holds" in out
    assert "safety: no arm contact; never both arms over shared" in out
    assert "table1: [1, 2, 3]" in out and "table2: [4, 5, 6]" in out
    with Image.open(gif) as im:
        assert im.n_frames > 20 and im.size[0] >= 600
    events = [json.loads(x) for x in trace.read_text().splitlines()]
    kinds = {e["event"] for e in events}
    assert {"percepts", "round", "arbiter", "summary"} <= kinds
    assert events[-1]["event"] == "summary" and events[-1]["done"] is True


def test_run_exits_1_with_the_reason_when_a_goal_does_not_hold(
        capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["run", TOWERS, "--scenario", "paper", "--max-sim-time", "3"])
    out = capsys.readouterr().out
    assert code == 1
    assert "result: out of time: task task1's goal does not hold after 3 s" in out


def test_run_takes_tasks_a_layout_and_disturbances(tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    layout = tmp_path / "l.json"
    layout.write_text('{"table1": [[2]], "shared": [[1]], "table2": []}')
    code = main(["run", TOWERS, "--layout", str(layout), "--task",
                 "left=makeTower(arm1, [1, 2], table1)", "--until-done",
                 "--disturb", "0.5: move 2 to table2"])
    out = capsys.readouterr().out
    assert code == 0, out
    assert "left: goal holds" in out and "table1: [1, 2]" in out


@pytest.mark.parametrize("args, message", [
    (["--layout", "MISSING.json"], "cannot read `MISSING.json`"),
    (["--disturb", "5: teleport 3"], "is not a disturbance"),
    (["--disturb", "5: move 3 to table9"], "no table `table9`"),
    (["--dropout", "2"], "--dropout is a probability"),
    (["--task", "makeTower(arm1, [1, X], table1)"], "is not a ground call"),
    (["--profile", "teleor1"], "declares actions the two-arm world's teleor1 profile does not have: "
                               "putdown/3; the paper profile has them (--profile paper)"),
])
def test_bad_input_is_an_error_message_not_a_traceback(
        args: list[str], message: str, capsys: pytest.CaptureFixture[str],
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    code = main(["run", TOWERS, *args])
    err = capsys.readouterr().err
    assert code == 2
    assert message in err and "Traceback" not in err


def test_a_bad_layout_file_names_the_problem(tmp_path: Path,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    layout = tmp_path / "l.json"
    layout.write_text('{"table1": [[1, 1]]}')
    assert main(["run", TOWERS, "--layout", str(layout)]) == 2
    assert "block 1 appears twice in the layout" in capsys.readouterr().err
    layout.write_text('{"table1": [[1, 2]')
    assert main(["run", TOWERS, "--layout", str(layout)]) == 2
    assert "not JSON" in capsys.readouterr().err
    layout.write_text('{"table1": [[1, 2]],\n "table9": [[3]]}')
    assert main(["run", TOWERS, "--layout", str(layout)]) == 2
    err = capsys.readouterr().err
    assert f"{layout}:2:2: error: unknown table `table9`" in err and "[bad-layout]" in err
    assert ' "table9": [[3]]}' in err and "Traceback" not in err


def test_conform_on_a_file_that_is_not_a_trace(tmp_path: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    trace = tmp_path / "t.jsonl"
    trace.write_text('{"event": "arbiter"}\n{oops\n')
    assert main(["conform", str(trace)]) == 2
    err = capsys.readouterr().err
    assert f"{trace}:2:2: error: not JSON" in err and "[bad-trace]" in err
    trace.write_text('{"event": "arbiter", "update": 1}\n')
    assert main(["conform", str(trace)]) == 2
    assert "not a trace of arbiter events" in capsys.readouterr().err


def test_conform_accepts_a_run_and_rejects_a_corrupted_trace(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    trace = tmp_path / "t.jsonl"
    assert main(["run", TOWERS, "--until-done", "--quiet", "--trace", str(trace)]) == 0
    capsys.readouterr()
    assert main(["conform", str(trace)]) == 0
    out = capsys.readouterr().out
    assert "every step is an action of spec/TaskArbiter.tla" in out
    lines = trace.read_text().splitlines()
    for i, line in enumerate(lines):       # a waiting task that takes what another holds
        ev = json.loads(line)
        if ev["event"] == "arbiter" and any(a == "WaitKeep" for _, a, _ in ev["sequence"]):
            ev["sequence"] = [[t, "Acquire", ev["tasks"][t]["need"]] if a == "WaitKeep"
                              else [t, a, r] for t, a, r in ev["sequence"]]
            lines[i] = json.dumps(ev)
            break
    else:
        raise AssertionError("no task waited")
    bad = tmp_path / "bad.jsonl"
    bad.write_text("\n".join(lines) + "\n")
    assert main(["conform", str(bad)]) == 1
    assert "rejected: update" in capsys.readouterr().out


def test_view_opens_a_window_when_pygame_is_installed(
        monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    needs(importlib.util.find_spec("pygame"), "pygame (the `view` extra; `dev` installs it)")
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    t0 = __import__("time").perf_counter()
    assert main(["run", TOWERS, "--scenario", "paper", "--view", "--quiet",
                 "--max-sim-time", "1"]) == 1
    assert __import__("time").perf_counter() - t0 >= 0.9      # paced to real time
    assert "result: out of time" in capsys.readouterr().out


def test_view_without_pygame_says_how_to_get_it(
        monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    import sys
    monkeypatch.setitem(sys.modules, "pygame", None)      # as if it were not installed
    monkeypatch.delitem(sys.modules, "sim2d.window", raising=False)
    assert main(["run", TOWERS, "--view", "--max-sim-time", "1"]) == 2
    assert "--view needs pygame: pip install 'teleor[view]'" in capsys.readouterr().err
