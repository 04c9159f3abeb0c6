"""One driver for one task or many: a single task is an agent with one task.  Its inputs are
terms (percepts, changes, messages, told beliefs, time), the same whether they come from a
script, the API, the real-time thread or the simulator."""

from __future__ import annotations

import contextlib
import io
import os
import re
import textwrap
from pathlib import Path
from typing import Any

from teleor.lang.parser import parse_query, parse_text
from teleor.logic.ground import term_of
from teleor.logic.terms import Atom, Term, term_text
from teleor.runtime.driver import Driver
from teleor.runtime.evaluator import Program
from teleor.runtime.replay import AgentReplay, Replay, ScriptLine, read_script
from teleor.runtime.trace import ListSink
from tests.semantics.test_cases import CASES

ROOT = Path(__file__).resolve().parent.parent.parent


def t(p: Program, text: str) -> Term:
    return term_of(parse_query(text), p.db)  # type: ignore[arg-type]


def test_the_readme_driver_example_runs_and_prints_what_it_says() -> None:
    text = (ROOT / "README.md").read_text()
    section = text[text.index("## One driver for one task or many"):]
    match = re.search(r"```python\n(.*?)```", section, re.S)
    assert match is not None
    code = match.group(1)
    out = io.StringIO()
    cwd = os.getcwd()
    os.chdir(ROOT)
    try:
        with contextlib.redirect_stdout(out):
            exec(compile(code, "README.md", "exec"), {"__name__": "__readme__"})
    finally:
        os.chdir(cwd)
    said = [m.strip() for m in re.findall(r"#\s*(\[.*\])\s*$", code, re.M)]
    assert out.getvalue().splitlines() == said


def strip_agent(events: list[dict[str, Any]]) -> list[dict[str, Any]]:
    return [{k: v for k, v in e.items() if k != "task_name"} for e in events
            if e["event"] != "arbiter"]


def test_a_single_task_run_is_the_agent_run_of_that_task(tmp_path: Path) -> None:
    """Over the semantic suite's one-task cases: the single-task trace is the multi-task
    trace of the same task, less the arbiter events and task names."""
    compared = 0
    for case in CASES:
        if "check" in case.sections or len([x for x in case.sections["tasks"].split("\n")
                                            if x.strip()]) != 1:
            continue
        for dialect, source in case.programs.items():
            program = Program(parse_text(textwrap.dedent(source), "case.qlg" if dialect ==
                                         "teleor1" else "case.tr").program)
            if program.atomic:
                continue
            script = tmp_path / "s.jsonl"
            script.write_text(case.sections["script"])
            lines = read_script(str(script), program)
            text = case.sections["tasks"].strip()
            call = t(program, text.split("=", 1)[1] if "=" in text.split("(")[0] else text)
            until = float(case.sections["until"]) if "until" in case.sections else None
            single, multi = ListSink(), ListSink()
            one = Replay(program, call, single)
            agent = AgentReplay(program, [("task1", call)], multi)
            agent.multi = True
            for line in lines:
                one.feed(line)
                agent.feed(line)
            one.finish(until)
            agent.finish(until)
            assert not any(e["event"] == "arbiter" or "task_name" in e for e in single.events)
            assert any(e["event"] == "arbiter" for e in multi.events), case.name
            assert single.events == strip_agent(multi.events), case.name
            compared += 1
    assert compared >= 20


HOOKS = """
dyn told(term)
dyn journal(term)
act handle_message(term, agent_handle)
act handle_invalid_message(term, agent_handle)
handle_message(tell(F), _From) ~> remember([told(F)])
handle_invalid_message(M, From) ~> remember([journal(bad(M, From))])
"""


def test_a_message_no_rule_accepts_reaches_handle_invalid_message_in_a_single_task_run() -> None:
    text = (ROOT / "examples" / "towers_one_arm.tr").read_text() + HOOKS
    p = Program(parse_text(text).program)
    sink = ListSink()
    r = Replay(p, t(p, "makeTower([2, 1])"), sink)
    r.feed(ScriptLine(1, 0.0, "percepts", [t(p, "on(1, table1)"), t(p, "on(2, table1)")]))
    r.feed(ScriptLine(2, 1.0, "message", message=t(p, "gibberish(3)"), sender=Atom("eve")))
    hooks = [e for e in sink.events if e["event"] == "hook"]
    assert [h["hook"] for h in hooks] == ["handle_invalid_message"]
    assert hooks[0]["remember"] == ["journal(bad(gibberish(3), eve))"]
    rounds = [e for e in sink.events if e["event"] == "round"]
    assert [e["cause"] for e in rounds if e["time"] == 1.0] == ["message"]


def test_script_lines_and_term_inputs_give_the_same_run() -> None:
    program = Program(parse_text((ROOT / "examples" / "towers_two_arm.tr").read_text(),
                                 "towers_two_arm.tr").program)
    lines = read_script(str(ROOT / "examples" / "towers_percepts.jsonl"), program)
    tasks = [("t1", t(program, "makeTower(arm1, [3, 1], table1)")),
             ("t2", t(program, "makeTower(arm2, [5, 2], table2)"))]
    by_script, by_terms = ListSink(), ListSink()
    rep = AgentReplay(program, tasks, by_script)
    drv = Driver(program, tasks, by_terms)
    for line in lines:
        rep.feed(line)
        if line.kind == "percepts":
            drv.percepts(line.facts, line.t)
        elif line.kind == "delta":
            drv.update(line.facts, line.remove, line.t)
        elif line.kind == "message":
            assert line.message is not None and line.sender is not None
            drv.message(line.message, line.sender, line.t)
        else:
            drv.advance(line.t)
    assert by_script.events == by_terms.events
    assert any(e["event"] == "round" and e["controls"] for e in by_terms.events)


GO = """
percept see: (num)
durative move: (num)
task_start go: (num)
go(N) {
  see(N) ~> ()
  true ~> move(N)
}
"""


def test_a_task_started_between_rounds_is_in_the_trace_and_runs() -> None:
    program = Program(parse_text(GO, "go.tr").program)
    sink = ListSink()
    drv = Driver(program, [("a", t(program, "go(1)"))], sink)
    drv.percepts([t(program, "see(2)")], 0.0)
    assert not any(e["event"] == "arbiter" for e in sink.events)   # one task: no arbiter
    assert [e.get("task_name") for e in sink.events if e["event"] == "round"] == [None]
    drv.start_task("b", t(program, "go(3)"))
    assert sink.events[-1]["event"] == "arbiter"
    assert sink.events[-1]["sequence"] == [["b", "Start", None]]
    drv.advance(1.0)
    rounds = [e for e in sink.events if e["event"] == "round" and e["time"] == 1.0]
    assert {e["task_name"]: e["actions"] for e in rounds} == {"a": ["move(1)"],
                                                              "b": ["move(3)"]}
    stops = drv.kill_task("a")
    assert [c.text() for c in stops] == ["stop(move(1))"]
