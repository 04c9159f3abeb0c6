"""What the trace says for its views (docs/trace.md): the text and line of each new
firing's rule, `store` events (what each update changed in the BeliefStore), and `task`
events where a run without arbiter events starts or kills a task."""

from __future__ import annotations

import pytest

from teleor.facts import term_of
from teleor.lang.parser import parse, parse_query
from teleor.logic.terms import Term
from teleor.runtime.driver import Driver
from teleor.runtime.evaluator import Program
from teleor.runtime.trace import ListSink, text_line
from tests.conftest import ROOT

PROGRAM = """\
percept see: (num), near: ()
durative move: (num)
discrete beep: ()
int count := 0
dyn seen: (num)
dyn note: (atom)
note(start)
go: ()
go() {
  near() ~> () ++ forget([note(_)])
  see(D) & D > 1 ~> move(D) ++ remember([seen(D)]); count +:= 1
  true ~> beep()
}
"""


def _driver(text: str = PROGRAM, path: str = "prog.tr") -> tuple[Driver, ListSink, Program]:
    program = Program(parse(text, path))
    sink = ListSink()
    call = term_of(parse_query("go()"), program.db)
    return Driver(program, [("main", call)], sink), sink, program 


def _t(program: Program, text: str) -> Term:
    return term_of(parse_query(text), program.db)


def test_a_new_firing_gives_its_rule_s_text_and_line_a_continued_one_does_not() -> None:
    d, sink, p = _driver()
    d.percepts([_t(p, "see(3)")], 0.0)
    d.percepts([_t(p, "see(3)")], 1.0)
    d.percepts([_t(p, "see(5)")], 2.0)
    rounds = [e for e in sink.events if e["event"] == "round" and e["cause"] == "percepts"]
    first, again, other = (r["stack"][0] for r in rounds[:3])
    assert first["new"] and first["rule"] == 2 and first["line"] == 11
    assert first["text"] == ("see(D) & D > 1 ~> move(D) ++ remember([seen(D)]) ; "
                             "count +:= 1")
    assert not again["new"] and "text" not in again and "line" not in again
    assert other["new"] and other["text"] == first["text"]        # new bindings


def test_a_teleor1_program_s_rules_are_printed_in_its_own_spelling() -> None:
    one = (ROOT / "examples" / "towers_one_arm.qlg")
    program = Program(parse(one.read_text(), str(one)))
    texts = [rc.text() for proc in program.procs.values() for rc in proc.rules]
    assert any("~>" in t for t in texts) and all("\n" not in t for t in texts)
    # the paper's spelling of the same program differs where the spellings do
    paper = Program(parse((ROOT / "examples" / "towers_one_arm.tr").read_text(),
                          "towers_one_arm.tr"))
    assert [rc.line for proc in program.procs.values() for rc in proc.rules][0] is not None
    assert {rc.dialect for proc in program.procs.values() for rc in proc.rules} == {"teleor1"}
    assert {rc.dialect for proc in paper.procs.values() for rc in proc.rules} == {"paper"}


def test_store_events_give_what_each_update_changed() -> None:
    d, sink, p = _driver()
    first = sink.events[0]           # the initial facts and globals, before any update
    assert first["event"] == "store" and first["update"] == 0
    assert first["beliefs"]["add"] == ["note(start)"] and first["globals"] == {"count": 0}
    d.percepts([_t(p, "see(3)")], 0.0)
    d.percepts([_t(p, "see(3)"), _t(p, "near()")], 1.0)
    d.percepts([_t(p, "near()")], 2.0)
    stores = [e for e in sink.events if e["event"] == "store"][1:]
    # a batch replaces the percepts: what came and what went
    assert stores[0]["percepts"] == {"add": ["see(3)"], "remove": []}
    # the firing's ++ update is the next update: remembered, and the global set
    assert stores[1]["beliefs"] == {"add": ["seen(3)"], "remove": []}
    assert stores[1]["globals"] == {"count": 1}
    assert stores[2]["percepts"] == {"add": ["near()"], "remove": []}
    # the goal's `forget(note(_))` forgets by pattern: the belief that went is named
    assert stores[3]["beliefs"] == {"add": [], "remove": ["note(start)"]}
    assert stores[4]["percepts"] == {"add": [], "remove": ["see(3)"]}
    # the coordination facts (time_ ...) are never in them; the update numbers are the
    # store's
    for e in stores:
        facts = [f for part in ("percepts", "beliefs") for k in ("add", "remove")
                 for f in e[part][k]]
        assert not any(f.startswith(("time_", "seen_", "running_")) for f in facts)
    assert [e["update"] for e in stores] == [1, 1, 2, 2, 3]
    assert "percepts + see(3)" in text_line(stores[0])


def test_an_update_that_changes_nothing_in_the_store_gives_no_store_event() -> None:
    d, sink, p = _driver()
    d.percepts([_t(p, "see(1)")], 0.0)
    before = len([e for e in sink.events if e["event"] == "store"])
    d.percepts([_t(p, "see(1)")], 1.0)
    assert len([e for e in sink.events if e["event"] == "store"]) == before


def test_a_run_without_arbiter_events_says_when_a_task_is_killed_or_started() -> None:
    d, sink, p = _driver()
    d.percepts([_t(p, "see(3)")], 0.0)
    d.kill_task("main")
    kill = sink.events[-1]
    assert kill == {"event": "task", "time": 0.0, "task": "main", "call": "go()",
                    "what": "kill"}
    assert text_line(kill) == "    0.00s  kill task main: go()"
    assert not any(e["event"] == "arbiter" for e in sink.events)


def test_with_arbiter_events_the_arbiter_event_says_it() -> None:
    d, sink, p = _driver()
    d.start_task("other", _t(p, "go()"))          # a second task: arbiter events begin
    d.kill_task("other")
    assert [e["event"] for e in sink.events[-2:]] == ["arbiter", "arbiter"]
    assert sink.events[-1]["sequence"] == [["other", "Kill", None]]


def test_teleor_trace_text_leaves_store_events_out(capsys: pytest.CaptureFixture[str],
                                                   tmp_path: object) -> None:
    from teleor import cli
    code = cli.main(["trace", str(ROOT / "examples" / "bottle.tr"), "--task", "collect()",
                     "--percepts", str(ROOT / "examples" / "bottle_percepts.jsonl")])
    out = capsys.readouterr().out
    assert code == 0 and "store" not in out
