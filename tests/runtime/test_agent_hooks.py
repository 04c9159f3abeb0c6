"""The agent's hooks: handle_message / handle_invalid_message, resources_hook; messages in
multi-task percept scripts are delivered, never dropped."""

from __future__ import annotations

from teleor.facts import term_of
from teleor.lang.parser import parse_query, parse_text
from teleor.logic.terms import Atom, Term, term_text
from teleor.runtime.evaluator import Program
from teleor.runtime.replay import AgentReplay, ScriptLine
from teleor.runtime.trace import ListSink
from tests.conftest import ROOT

HOOKS = """
dyn told(term)
dyn journal(term)
act handle_message(term, agent_handle)
act handle_invalid_message(term, agent_handle)
act resources_hook()
handle_message(tell(F), _From) ~> remember([told(F)])
handle_invalid_message(M, From) ~> remember([journal(bad(M, From))])
resources_hook() :: get_active_resources([res_(T, L)]) ~> remember([journal(active(T, L))])
"""


def program(extra: str = HOOKS) -> Program:
    text = (ROOT / "examples" / "towers_one_arm.tr").read_text() + extra
    result = parse_text(text)
    assert result.ok, [d.message for d in result.diagnostics]
    return Program(result.program)


def t(p: Program, text: str) -> Term:
    return term_of(parse_query(text), p.db)  # type: ignore[arg-type]


def facts(r: AgentReplay, name: str) -> list[str]:
    return sorted(term_text(f) for f in r.agent.store.snapshot().all_facts()
                  if term_text(f).startswith(name + "("))


def test_messages_go_to_handle_message_and_the_rest_to_handle_invalid_message() -> None:
    p = program()
    sink = ListSink()
    r = AgentReplay(p, [("a", t(p, "makeTower([2, 1])"))], sink)
    r.feed(ScriptLine(1, 0.0, "percepts", [t(p, "on(1, table1)"), t(p, "on(2, table1)")]))
    r.feed(ScriptLine(2, 1.0, "message", message=t(p, "tell(hello)"), sender=Atom("bob")))
    r.feed(ScriptLine(3, 2.0, "message", message=t(p, "gibberish(3)"), sender=Atom("eve")))
    assert facts(r, "told") == ["told(hello)"]
    assert "journal(bad(gibberish(3), eve))" in facts(r, "journal")
    hooks = [e["hook"] for e in sink.events if e["event"] == "hook"]
    assert hooks.count("handle_message") == 1 and hooks.count("handle_invalid_message") == 1


def test_a_message_nobody_handles_is_remembered_not_dropped() -> None:
    # TeleoR 1.0's default message handler: received_message(Msg, From, Time)
    p = program("")
    sink = ListSink()
    r = AgentReplay(p, [("a", t(p, "makeTower([2, 1])"))], sink)
    r.feed(ScriptLine(1, 0.0, "message", message=t(p, "tell(x)"), sender=Atom("bob")))
    notes = [e["note"] for e in sink.events if e["event"] == "note"]
    assert notes == ["message tell(x) from bob remembered as received_message/3: the "
                     "program defines no handle_message"]
    assert facts(r, "received_message") == ["received_message(tell(x), bob, 0.0)"]


def test_resources_hook_runs_after_each_change_of_who_holds_what() -> None:
    p = program()
    sink = ListSink()
    r = AgentReplay(p, [("a", t(p, "makeTower([2, 1])")), ("b", t(p, "makeTower([4, 3])"))],
                    sink)
    table = [t(p, f) for f in ("on(1, table1)", "on(2, table1)", "on(3, table1)",
                               "on(4, table1)")]
    r.feed(ScriptLine(1, 0.0, "percepts", table))
    assert facts(r, "journal") == ["journal(active(a, [arm1]))"]
    hooks = lambda: [e for e in sink.events if e["event"] == "hook"]  # noqa: E731
    assert len(hooks()) == 1
    # nothing changes for the arbiter: the hook does not run again
    r.feed(ScriptLine(2, 1.0, "percepts", table))
    assert len(hooks()) == 1
    # a's move is done (2 is on 1): the arm passes to b, and the hook sees b hold it
    r.feed(ScriptLine(3, 2.0, "percepts", [t(p, f) for f in (
        "on(1, table1)", "on(2, 1)", "on(3, table1)", "on(4, table1)")]))
    assert r.agent.state()["b"]["status"] == "running"
    assert "journal(active(b, [arm1]))" in facts(r, "journal")


def test_a_faulty_hook_is_a_note_and_the_tasks_carry_on() -> None:
    p = program(HOOKS.replace("remember([journal(active(T, L))])", "remember(L)").replace(
        "get_active_resources([res_(T, L)])", "L = 3"))
    sink = ListSink()
    r = AgentReplay(p, [("a", t(p, "makeTower([2, 1])"))], sink)
    r.feed(ScriptLine(1, 0.0, "percepts", [t(p, "on(1, table1)"), t(p, "on(2, table1)")]))
    notes = [e["note"] for e in sink.events if e["event"] == "note"]
    assert notes and notes[0].startswith("resources_hook failed: remember needs a list")
    assert r.agent.state()["a"]["status"] == "running" and not r.failed
