"""teleor.view.fold: trace events folded into the state a view shows, and the timeline of
teleor plot (the same lanes, ticks and marks as plot's own reading of a trace)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

import teleor
from teleor.cli import main
from teleor.plot import Timeline, read_events, timeline
from teleor.runtime.trace import ListSink
from teleor.view.fold import Fold, problem
from tests.conftest import ROOT

EX = ROOT / "examples"
TOWER_TASKS = ["--task", "t1=makeTower(arm1, [3, 1], table1)",
               "--task", "t2=makeTower(arm2, [5, 2], table2)",
               "--task", "t3=makeTower(arm1, [6, 4], table1)"]


def trace(capsys: pytest.CaptureFixture[str], program: str, script: str,
          *tasks: str) -> list[dict[str, Any]]:
    main(["trace", str(EX / program), *tasks, "--percepts", str(EX / script),
          "--format", "jsonl"])
    return [json.loads(line) for line in capsys.readouterr().out.splitlines()]


def plot_json(tl: Timeline) -> dict[str, object]:
    def seg(lane: list[Any]) -> list[list[object]]:
        return [[s.start, s.end, s.value, s.label] for s in lane]
    return {"start": tl.start, "end": tl.end, "multi": tl.multi_task, "tasks": tl.tasks,
            "calls": tl.calls, "resources": {r: seg(v) for r, v in tl.resources.items()},
            "lanes": {n: seg(v) for n, v in tl.lanes.items()}, "rules": tl.rule_changes,
            "marks": [[m.time, m.kind, m.text, m.task] for m in tl.marks],
            "updates": tl.updates}


def test_the_state_after_each_arbiter_event_is_that_event_s(
        capsys: pytest.CaptureFixture[str]) -> None:
    events = trace(capsys, "towers_two_arm.tr", "towers_percepts.jsonl", *TOWER_TASKS)
    fold = Fold()
    seen_wait = False
    for ev in events:
        fold.apply(ev)
        if ev["event"] != "arbiter":
            continue
        st = fold.state()
        tasks: dict[str, Any] = st["tasks"]
        res: dict[str, Any] = st["resources"]
        for name, a in ev["tasks"].items():
            assert tasks[name]["arbiter"] == a["status"] and tasks[name]["holds"] == a["holds"]
            for r in a["holds"]:
                assert res[r]["holder"] == name
            if a["status"] == "waiting":
                seen_wait = True
                for r in a["need"]:            # the waiters of a resource, in wait order
                    orders = [ev["tasks"][w]["order"] for w in res[r]["waiters"]]
                    assert name in res[r]["waiters"] and orders == sorted(orders)
    assert seen_wait and st["order"] == ["t1", "t2", "t3"]
    last = next(e for e in reversed(events) if e["event"] == "round" and e["task_name"] == "t1")
    t1 = tasks["t1"]
    assert [f["rule"] for f in t1["stack"]] == [s["rule"] for s in last["stack"]]
    assert all(f["text"] for f in t1["stack"])    # texts carried over from the new firings


@pytest.mark.parametrize("which", ["towers", "bottle", "demo-like"])
def test_the_timeline_is_teleor_plot_s(which: str, capsys: pytest.CaptureFixture[str]) -> None:
    if which == "towers":
        events = trace(capsys, "towers_two_arm.tr", "towers_percepts.jsonl", *TOWER_TASKS)
    elif which == "bottle":
        events = trace(capsys, "bottle.tr", "bottle_percepts.jsonl", "--task", "collect()")
    else:
        from tests.sim.helpers import program, run_in
        from sim2d.scenarios import DEMO
        from sim2d.world import World
        _s, events, _r = run_in(World(DEMO.layout), program("towers_two_arm.tr"), DEMO.tasks,
                                disturb=("3: move 7 to shared",), max_time=12,
                                until_done=False)
    assert Fold().apply_all(events).timeline() == plot_json(timeline(events))


def test_beliefs_come_from_store_events_and_old_traces_still_give_them(
        capsys: pytest.CaptureFixture[str]) -> None:
    lines = [
        {"event": "store", "update": 0, "time": 0.0, "percepts": {"add": [], "remove": []},
         "beliefs": {"add": ["note(a)"], "remove": []}, "globals": {"n": 0}},
        {"event": "percepts", "update": 1, "time": 1.0, "facts": ["p(1)", "q(x)"],
         "rejected": [{"fact": "q(x)", "reason": "bad"}]},
        {"event": "store", "update": 1, "time": 1.0, "percepts": {"add": ["p(1)"], "remove": []},
         "beliefs": {"add": [], "remove": []}, "globals": {}},
        {"event": "store", "update": 1, "time": 1.0, "percepts": {"add": [], "remove": []},
         "beliefs": {"add": ["seen(1)"], "remove": ["note(a)"]}, "globals": {"n": 1}},
    ]
    f = Fold().apply_all(lines)
    st = f.state()
    assert st["percepts"] == ["p(1)"] and st["beliefs"] == ["seen(1)"]
    assert st["globals"] == {"n": 1} and st["exact"]
    # the last update's changes, all of its store events together
    assert st["changed"] == {"update": 1, "time": 1.0, "add": ["p(1)", "seen(1)"],
                             "remove": ["note(a)"], "globals": ["n"]}
    # a trace written before store events: the batches as given (less what was rejected),
    # the rounds' remember and forget
    old = [lines[1], {"event": "round", "update": 1, "time": 1.0, "task": "go()",
                      "stack": [], "actions": [], "controls": [], "remember": ["seen(1)"],
                      "forget": [], "error": None}]
    st = Fold().apply_all(old).state()
    assert st["percepts"] == ["p(1)"] and st["beliefs"] == ["seen(1)"] and not st["exact"]


def test_killed_failed_and_durative_actions() -> None:
    prog = teleor.load(str(EX / "towers_two_arm.tr"))
    sink = ListSink()
    agent = teleor.Agent(prog, tasks=[("a", "makeTower(arm1, [2, 1], table1)")], trace=sink)
    agent.percepts(["on(1, table1)", "on(2, table1)"], time=0.0)
    agent.start_task("b", "makeTower(arm1, [1, 2], table1)")
    agent.percepts(["on(1, table1)", "on(2, table1)"], time=1.0)
    f = Fold().apply_all(sink.events)
    a = f.state()["tasks"]["a"]
    assert a["durative"] == ["pickup(arm1, 2, table1)"] == a["actions"]
    agent.kill_task("a")
    agent.percepts(["on(1, table1)", "on(2, table1)"], time=2.0)
    f = Fold().apply_all(sink.events)
    st = f.state()
    assert st["tasks"]["a"]["status"] == "killed"
    assert st["tasks"]["a"]["durative"] == [] and st["tasks"]["a"]["holds"] == []
    assert st["resources"]["arm1"]["holder"] == "b"
    tl = f.timeline()
    lanes: dict[str, Any] = tl["lanes"]
    assert lanes["a"][-1][2:] == ["killed", ""] and lanes["a"][-1][1] >= tl["end"]
    assert [m[1:] for m in tl["marks"] if m[1] == "killed"] == [["killed", "a killed", "a"]]


def test_a_modify_keeps_a_durative_action_running_under_its_new_arguments() -> None:
    rounds = [{"event": "round", "time": float(i), "task": "go()", "stack": [],
               "actions": acts, "controls": ctl, "error": None}
              for i, (acts, ctl) in enumerate([
                  (["move(3)", "beep()"], ["start(move(3))", "do(beep())"]),
                  (["move(2)", "beep()"], ["modify(move(3), move(2))"]),
                  (["turn(f(a, b))"], ["stop(move(2))", "start(turn(f(a, b)))"]),
                  (["turn(f(a, c))"], ["modify(turn(f(a, b)), turn(f(a, c)))"])])]
    seen = []
    f = Fold()
    for r in rounds:
        f.apply(r)
        seen.append(f.state()["tasks"]["go()"]["durative"])
    assert seen == [["move(3)"], ["move(2)"], ["turn(f(a, b))"], ["turn(f(a, c))"]]


def test_events_whose_fields_are_wrong_are_named_and_not_folded() -> None:
    assert problem({"event": "round", "time": 0.0, "task": 3}) is not None
    assert "numeric time" in str(problem({"event": "percepts", "time": "x"}))
    assert "without `tasks`" in str(problem({"event": "arbiter", "time": 0.0}))
    assert problem({"event": "something-new", "time": 1.0}) is None
    f = Fold()
    f.apply({"event": "arbiter", "time": 0.0, "tasks": {"t": "no"}})
    assert f.count == 0 and f.state()["tasks"] == {}


def test_a_fold_of_a_recorded_run_reads_the_demo_trace_format(tmp_path: Path) -> None:
    text = "\n".join(json.dumps(e) for e in [
        {"event": "percepts", "update": 1, "time": 0.0, "facts": [], "rejected": []},
        {"event": "disturbance", "time": 0.5, "disturbance": "0.5: move 2 to table2",
         "result": "block 2 moved"},
        {"event": "safety", "time": 0.6, "kind": "contact", "detail": "arm1 and arm2"},
        {"event": "summary", "time": 0.7, "done": True, "outcome": "done"}])
    st = Fold().apply_all(read_events(text)).state()
    assert [n for _, n in st["notes"]] == [
        "disturbance 0.5: move 2 to table2: block 2 moved", "SAFETY contact: arm1 and arm2"]
    assert st["summary"]["outcome"] == "done" and st["time"] == 0.6


def test_a_fold_loaded_from_its_dump_folds_on_as_the_fold_would(
        capsys: pytest.CaptureFixture[str]) -> None:
    """What a page that joins late gets (the snapshot) lets it go on as if it had seen
    every event: dumped halfway, through JSON, loaded, and fed the rest."""
    events = trace(capsys, "towers_two_arm.tr", "towers_percepts.jsonl", *TOWER_TASKS)
    events += [{"event": "disturbance", "time": 20.0, "disturbance": "x", "result": "y"}]
    whole = Fold().apply_all(events)
    for cut in (0, 1, 7, len(events) // 2, len(events) - 1):
        half = Fold().apply_all(events[:cut])
        again = Fold.load(json.loads(json.dumps(half.dump())))
        assert again.dump() == half.dump()
        again.apply_all(events[cut:])
        assert again.snapshot() == whole.snapshot() and again.dump() == whole.dump()
