"""teleor trace: the bottle story, determinism, bad scripts, and step 7 changing nothing."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from teleor import cli
from teleor.facts import term_of
from teleor.lang.parser import parse, parse_query
from teleor.runtime.evaluator import Program
from teleor.runtime.replay import Replay, ScriptLine
from teleor.runtime.trace import ListSink
from tests.conftest import ROOT

BOTTLE = str(ROOT / "examples" / "bottle.tr")
SCRIPT = str(ROOT / "examples" / "bottle_percepts.jsonl")


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = cli.main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_the_bottle_trace_tells_search_approach_grab(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run(capsys, "trace", BOTTLE, "--task", "collect()", "--percepts", SCRIPT,
                         "--format", "jsonl")
    assert code == 0, err
    rounds = [e for e in map(json.loads, out.splitlines()) if e["event"] == "round"]
    procs = [[s["call"].split("(")[0] for s in e["stack"]] for e in rounds]
    first = {p[-1]: i for i, p in reversed(list(enumerate(procs)))}
    assert first["search"] < first["approach"] < procs.index(["collect"])
    controls = [c for e in rounds for c in e["controls"]]
    assert "start(move(0.8))" in controls and "do(grab())" in controls
    assert any(c.startswith("start(turn(left") for c in controls)
    assert rounds[-1]["stack"][0]["rule"] == 1  # holding(bottle): the goal
    # the approach turned until centred (at least 1 s), then drove: no fluttering
    approach = [e for e in rounds if len(e["stack"]) == 2 and e["stack"][1]["call"] ==
                "approach(bottle)"]
    rules = [e["stack"][1]["rule"] for e in approach]
    assert rules == sorted(rules, reverse=True)


def test_the_same_input_gives_the_same_bytes(capsys: pytest.CaptureFixture[str]) -> None:
    outs = [run(capsys, "trace", BOTTLE, "--task", "collect()", "--percepts", SCRIPT,
                "--format", fmt)[1] for fmt in ("jsonl", "jsonl", "text", "text")]
    assert outs[0] == outs[1] and outs[2] == outs[3] and outs[0] != outs[2]


def test_bad_scripts_and_tasks_are_diagnostics(tmp_path: Path,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.jsonl"
    bad.write_text('{"t": 0, "percepts": ["see(bottle, left, 1.0)"]}\n{"t": "x"}\n'
                   '{"t": 1, "percepts": ["see(X, left, 1)"]}\nnot json\n')
    code, _, err = run(capsys, "trace", BOTTLE, "--task", "collect()", "--percepts", str(bad))
    assert code == 2
    assert f"{bad}:2:1: error:" in err and "[bad-script]" in err
    assert "is not ground" in err and "not JSON" in err
    code, _, err = run(capsys, "trace", BOTTLE, "--task", "nosuch()", "--percepts", SCRIPT)
    assert code == 2 and "not a ground call of a procedure" in err


def test_a_failing_task_exits_1(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    prog = tmp_path / "p.tr"
    prog.write_text("percept g: ()\np() {\n  g() ~> ()\n}\n")
    script = tmp_path / "s.jsonl"
    script.write_text('{"t": 0, "percepts": ["g()"]}\n{"t": 1, "percepts": []}\n')
    code, out, err = run(capsys, "trace", str(prog), "--task", "p()", "--percepts", str(script))
    assert code == 1 and "no-fireable-rule" in out and "failed" in err


STEP7 = parse("""
dir ::= left | right
percept see: (dir), near: (), other: (num), flag: ()
durative move: (num), turn: (dir), idle: ()
rel close_by()
close_by() <= near() & not flag()
top() {
  close_by() ~> idle()
  see(D) ~> go(D)
  true ~> turn(left)
}
go(D) {
  near() ~> move(1)
  true ~> turn(D)
}
""")
FACTS = ["see(left)", "see(right)", "near()", "other(1)", "other(2)", "flag()"]


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.lists(st.sampled_from(FACTS), max_size=4, unique=True), min_size=1,
                max_size=12))
def test_step7_on_and_off_give_identical_traces(batches: list[list[str]]) -> None:
    program = Program(STEP7)
    traces = []
    skipped = []
    for step7 in (True, False):
        sink = ListSink()
        call = term_of(parse_query("top()"), program.db)  # type: ignore[arg-type]
        rep = Replay(program, call, sink, step7=step7)
        for i, batch in enumerate(batches):
            facts = [term_of(parse_query(f), program.db) for f in batch]  # type: ignore[arg-type]
            rep.feed(ScriptLine(i, float(i), "percepts", facts))
        traces.append([e for e in sink.events if e["event"] == "round"])
        skipped.append(rep.task.skipped)
    assert traces[0] == traces[1]
    assert skipped[1] == 0


def test_step7_skips_calls_an_update_cannot_affect() -> None:
    program = Program(STEP7)
    call = term_of(parse_query("top()"), program.db)  # type: ignore[arg-type]
    rep = Replay(program, call, ListSink())
    for i, batch in enumerate([["see(left)"], ["see(left)", "other(1)"], ["see(left)", "other(2)"]]):
        rep.feed(ScriptLine(i, float(i), "percepts",
                            [term_of(parse_query(f), program.db) for f in batch]))  # type: ignore[arg-type]
    # other/1 is read by no rule: top() and go(left) are both kept without evaluation twice
    assert rep.task.skipped == 4


TWO_ARM = str(ROOT / "examples" / "towers_two_arm.tr")
TOWERS = str(ROOT / "examples" / "towers_percepts.jsonl")
TASKS = ["--task", "t1=makeTower(arm1, [3, 1], table1)",
         "--task", "t2=makeTower(arm2, [5, 2], table2)",
         "--task", "t3=makeTower(arm1, [6, 4], table1)"]


def test_several_tasks_show_who_holds_and_who_waits(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run(capsys, "trace", TWO_ARM, *TASKS, "--percepts", TOWERS,
                         "--format", "jsonl")
    assert code == 0, err
    events = [json.loads(x) for x in out.splitlines()]
    arbiter = [e for e in events if e["event"] == "arbiter"]
    assert len(arbiter) == 17
    first = arbiter[0]["tasks"]
    assert first["t1"] == {"status": "running", "holds": ["arm2", "shared", "table2"],
                           "need": ["arm2", "shared", "table2"], "order": 0}
    assert first["t2"]["status"] == "waiting" and first["t2"]["order"] == 1
    for e in arbiter:
        held = [r for st in e["tasks"].values() for r in st["holds"]]
        assert len(held) == len(set(held)), e          # nobody shares an arm or a table
    assert all(st["status"] == "idle" for st in arbiter[-1]["tasks"].values())
    code, text, _ = run(capsys, "trace", TWO_ARM, *TASKS, "--percepts", TOWERS)
    assert "arbiter: t1 running holding arm2, shared, table2; t2 waiting #1 for arm1, " \
           "shared, table1" in text
