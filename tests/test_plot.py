"""`teleor plot`: the timeline read from traces of `teleor trace`, the Python agents (the
same events `teleor agent` writes) and the simulator, and the pictures written."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

import teleor
from teleor.cli import main
from teleor.plot import read_events, timeline
from teleor.runtime.trace import ListSink
from tests.conftest import ROOT

EX = ROOT / "examples"
TOWER_TASKS = ["--task", "t1=makeTower(arm1, [3, 1], table1)",
               "--task", "t2=makeTower(arm2, [5, 2], table2)",
               "--task", "t3=makeTower(arm1, [6, 4], table1)"]


def trace_events(capsys: pytest.CaptureFixture[str], program: str, script: str,
                 *tasks: str) -> list[dict[str, Any]]:
    main(["trace", str(EX / program), *tasks, "--percepts", str(EX / script),
          "--format", "jsonl"])
    return [json.loads(line) for line in capsys.readouterr().out.splitlines()]


def test_resource_and_task_lanes_follow_every_arbiter_event(capsys: pytest.CaptureFixture[str]) -> None:
    events = trace_events(capsys, "towers_two_arm.tr", "towers_percepts.jsonl", *TOWER_TASKS)
    tl = timeline(events)
    assert tl.tasks == ["t1", "t2", "t3"] and tl.multi_task
    assert set(tl.resources) == {"arm1", "arm2", "shared", "table1", "table2"}
    arbiter = [e for e in events if e["event"] == "arbiter"]
    for e in arbiter:
        t = e["time"] + 1e-9
        for name, st in e["tasks"].items():
            seg = tl.value_at(tl.lanes[name], t)
            if st["status"] == "waiting":
                assert seg is not None and (seg.value, seg.label) == ("waiting", f"#{st['order']}")
            elif st["status"] == "running":
                assert seg is not None and seg.value == "running"
            for r in st["holds"]:
                held = tl.value_at(tl.resources[r], t)
                assert held is not None and held.value == name
        for r, lane in tl.resources.items():  # a resource nobody holds is an empty lane
            if not any(r in st["holds"] for st in e["tasks"].values()):
                assert tl.value_at(lane, t) is None
    assert tl.updates == len([e for e in events if e["event"] == "percepts"])
    # the lanes show waiting somewhere: t3 needs arm1 while t1 holds it
    assert any(s.value == "waiting" for s in tl.lanes["t3"])


def test_ticks_mark_rule_changes_not_timed_steps_or_held_rules(capsys: pytest.CaptureFixture[str]) -> None:
    events = trace_events(capsys, "bottle.tr", "bottle_percepts.jsonl", "--task", "collect()")
    tl = timeline(events)
    ticks = [round(t, 2) for t in tl.rule_changes["collect()"]]
    for t in (0.0, 4.0, 5.3, 8.0, 8.8):      # search, approach (turn), approach (move), grab, goal
        assert t in ticks
    assert 3.0 not in ticks                   # the timed sequence's next step: the same firing
    assert 4.6 not in ticks                   # `until ... min 1` keeps the turning rule
    lane = tl.lanes["collect()"]
    assert tl.value_at(lane, 1.0).value == "running"  # type: ignore[union-attr]
    assert lane[-1].value == "idle" and lane[-1].start == pytest.approx(8.8)
    assert tl.resources == {}


def test_failures_started_and_killed_tasks_from_the_python_agent() -> None:
    prog = teleor.load(str(EX / "towers_two_arm.tr"))
    sink = ListSink()
    agent = teleor.Agent(prog, tasks=[("a", "makeTower(arm1, [2, 1], table1)")], trace=sink)
    agent.percepts(["on(1, table1)", "on(2, table1)"], time=0.0)
    agent.start_task("b", "makeTower(arm1, [1, 2], table1)")
    agent.percepts(["on(1, table1)", "on(2, table1)"], time=1.0)
    agent.kill_task("a")
    agent.percepts(["on(1, table1)", "on(2, table1)"], time=2.0)
    tl = timeline(sink.events)
    assert tl.tasks == ["a", "b"]
    assert tl.value_at(tl.lanes["a"], 0.5).value == "running"  # type: ignore[union-attr]
    assert tl.value_at(tl.lanes["a"], 2.0 + 1e-9).value == "killed"   # (its lane ended, before)
    assert tl.value_at(tl.lanes["b"], 1.5).value == "waiting"  # type: ignore[union-attr]
    assert tl.value_at(tl.resources["arm1"], 2.0 + 1e-9).value == "b"  # type: ignore[union-attr]


def test_failures_disturbances_and_world_events_are_marked(tmp_path: Path) -> None:
    events = [
        {"event": "percepts", "time": 0.0, "update": 1, "facts": [], "rejected": []},
        {"event": "round", "time": 0.0, "task": "f(a)", "stack": [{"call": "f(a)", "rule": 1,
         "bindings": {}, "new": True}], "actions": ["go(a)"], "controls": [], "error": None},
        {"event": "percepts", "time": 1.0, "update": 2, "facts": [],
         "rejected": [{"fact": "p(c)", "reason": "argument 1"}]},
        {"event": "disturbance", "time": 1.5, "disturbance": "1.5: move 2 to table2"},
        {"event": "world", "time": 1.7, "note": "arm1: missed its grasp of block 2"},
        {"event": "safety", "time": 1.8, "kind": "contact", "detail": "arm1 and arm2"},
        {"event": "round", "time": 2.0, "task": "f(a)", "stack": [], "actions": [],
         "controls": [], "error": {"code": "no-fireable-rule", "message": "no rule"}},
        {"event": "percepts", "time": 3.0, "update": 3, "facts": [], "rejected": []},
    ]
    tl = timeline(events)
    assert [m.time for m in tl.marks_of("disturbance")] == [1.5]
    assert [m.time for m in tl.marks_of("rejected")] == [1.0]
    assert [m.time for m in tl.marks_of("fault")] == [1.7]
    assert [m.time for m in tl.marks_of("safety")] == [1.8]
    assert [(m.time, m.task) for m in tl.marks_of("failure")] == [(2.0, "f(a)")]
    lane = tl.lanes["f(a)"]
    assert [(s.value, s.start, s.end) for s in lane] == [("running", 0.0, 2.0),
                                                         ("failed", 2.0, 3.0)]
    path = tmp_path / "t.jsonl"
    path.write_text("\n".join(json.dumps(e) for e in events) + "\n")
    assert main(["plot", str(path), "-o", str(tmp_path / "t.png")]) == 0


@pytest.mark.parametrize("suffix, magic", [(".png", b"\x89PNG"), (".svg", b"<?xml")])
def test_the_command_writes_the_picture(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                        suffix: str, magic: bytes) -> None:
    trace = tmp_path / "trace.jsonl"
    main(["trace", str(EX / "towers_two_arm.tr"), *TOWER_TASKS, "--percepts",
          str(EX / "towers_percepts.jsonl"), "--format", "jsonl"])
    trace.write_text(capsys.readouterr().out)
    out = tmp_path / f"timeline{suffix}"
    assert main(["plot", str(trace), "-o", str(out)]) == 0
    assert out.read_bytes().startswith(magic) and out.stat().st_size > 5000
    said = capsys.readouterr().out
    assert said.startswith(f"wrote {out}: 3 tasks, 5 resources, 16.0 s, 17 percept batches")


def test_bad_input_is_a_diagnostic_not_a_traceback(tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.jsonl"
    bad.write_text('{"event": "percepts", "time": 0.0, "facts": [], "rejected": []}\n{oops\n')
    assert main(["plot", str(bad), "-o", str(tmp_path / "x.png")]) == 2
    err = capsys.readouterr().err
    assert f"{bad}:2:2: error: not JSON" in err and "[bad-trace]" in err
    assert main(["plot", str(bad), "-o", str(tmp_path / "x.jpg")]) == 2
    assert ".png or an .svg" in capsys.readouterr().err
    assert main(["plot", str(tmp_path / "missing.jsonl"), "-o", str(tmp_path / "x.png")]) == 2
    assert "cannot read" in capsys.readouterr().err
    empty = tmp_path / "empty.jsonl"
    empty.write_text("\n")
    assert main(["plot", str(empty), "-o", str(tmp_path / "x.png")]) == 2
    assert "no events" in capsys.readouterr().err
    notime = tmp_path / "notime.jsonl"
    notime.write_text('{"event": "round"}\n')
    assert main(["plot", str(notime), "-o", str(tmp_path / "x.png")]) == 2
    assert "without a numeric time" in capsys.readouterr().err
    with pytest.raises(ValueError):
        read_events('[1, 2]\n')


def test_a_simulator_run_with_a_disturbance(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    trace = tmp_path / "run.jsonl"
    main(["run", str(EX / "towers_two_arm.tr"), "--world", "two-arm", "--scenario", "demo",
          "--until-done", "--trace", str(trace), "--disturb", "12: move 2 to table2"])
    capsys.readouterr()
    events = read_events(trace.read_text())
    tl = timeline(events)
    assert [m.text for m in tl.marks_of("disturbance")] == ["12: move 2 to table2"]
    assert len(tl.tasks) == 3 and len(tl.resources) == 5
    summary = next(e for e in events if e["event"] == "summary")
    assert tl.end == summary["time"]
    for name in tl.tasks:  # every goal holds at the end: each task ends idle
        assert tl.lanes[name][-1].value == "idle"
    out = tmp_path / "timeline.png"
    assert main(["plot", str(trace), "-o", str(out)]) == 0
    assert "1 disturbances" in capsys.readouterr().out


@pytest.mark.parametrize("event", [
    '{"event": "arbiter", "time": 1, "tasks": {"a": {"status": "waiting"}}, "failed": ["a"]}',
    '{"event": "arbiter", "time": 1, "tasks": {"a": 3}}',
    '{"event": "percepts", "time": 1, "rejected": 3}',
    '{"event": "arbiter", "time": 1, "tasks": [1]}',
])
def test_malformed_events_are_diagnostics_at_their_line(tmp_path: Path, event: str,
                                                        capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "t.jsonl"
    path.write_text('{"event": "percepts", "time": 0, "facts": [], "rejected": []}\n' + event + "\n")
    assert main(["plot", str(path), "-o", str(tmp_path / "t.png")]) == 2
    err = capsys.readouterr().err
    assert f"{path}:2:1: error:" in err and "[bad-trace]" in err and "Traceback" not in err
