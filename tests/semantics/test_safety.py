"""Point 1 of issue 13 (paper section 3; docs/semantics.md section 7): a
task-atomic call that still has a firing on the stack -- an ``until`` firing kept ahead of
a goal that holds -- is still entered and keeps its resources.  The run-time monitor's
safety invariant ("no robot action with a resource argument runs for a task that does not
hold that resource") and ``teleor conform``'s check of the trace catch the old entry rule,
reintroduced here in a test double."""

from __future__ import annotations

import textwrap
from typing import Any

import pytest

from teleor.facts import term_of
from teleor.lang.parser import parse, parse_query
from teleor.logic.compile import Context
from teleor.logic.terms import Struct, Term, deref
from teleor.runtime.agent import Agent, MonitorError
from teleor.runtime.evaluator import Evaluator, Firing, ProcC, Program
from teleor.runtime.replay import AgentReplay, ScriptLine
from teleor.runtime.trace import ListSink
from teleor.runtime.tracecheck import TraceRejected, replay_arbiter

SRC = """
arm ::= arm1 | arm2
resource arm
percept clean: (arm), finished: (arm), polished: (arm)
durative wipe: (arm), polish: (arm)
task_start ta: (arm)
ta(A) {
  true ~> work(A)
}
task_atomic work
work: (arm)
work(A) {
  clean(A) ~> ()
  true until finished(A) ~> wipe(A)
}
task_start tb: (arm)
tb(A) {
  true ~> buff(A)
}
task_atomic buff
buff: (arm)
buff(A) {
  polished(A) ~> ()
  true ~> polish(A)
}
"""


class OldEntryRule(Evaluator):
    """The entry rule before the fix: the call is left as soon as its goal holds, even
    when an until firing is kept ahead of the goal and its action still runs."""

    def _entry(self, proc: ProcC, call: Term, prev: Firing | None, ctx: Context, now: float,
               changed_keys: Any) -> tuple[frozenset[Term] | None, Firing | None]:
        c = deref(call)
        args = tuple(c.args) if isinstance(c, Struct) else ()
        goal = self._try_rule(proc.rules[0], args, ctx, now) is not None
        return (None if goal else self.program.resources_of(call)), None


def setup(old: bool) -> tuple[Agent, Program]:
    program = Program(parse(textwrap.dedent(SRC)))
    agent = Agent(program, monitor=True)
    for name, text in (("a", "ta(arm1)"), ("b", "tb(arm1)")):
        call = term_of(parse_query(text), program.db)  # type: ignore[arg-type]
        agent.start_task(name, call)
        if old and name == "a":
            agent.tasks[name] = OldEntryRule(program, call)
    return agent, program


def perceive(agent: Agent, program: Program, now: float, *facts: str) -> dict[str, list[str]]:
    from teleor.runtime.beliefs import Update
    terms = [term_of(parse_query(f), program.db) for f in facts]  # type: ignore[arg-type]
    change = agent.store.apply(Update(percepts=terms, time=now, new_percepts=True))
    r = agent.step(now, change)
    return {n: [c.text() for c in rr.controls] for n, rr in r.rounds.items()}


def test_an_until_firing_kept_ahead_of_the_goal_keeps_the_resource() -> None:
    agent, program = setup(old=False)
    assert perceive(agent, program, 0) == {"a": ["start(wipe(arm1))"], "b": []}
    assert agent.state()["b"]["status"] == "waiting"
    # the goal clean(arm1) holds, but the until firing is kept ahead of it: a stays inside
    # work(arm1), keeps the arm, wipe goes on; b still waits
    assert perceive(agent, program, 1, "clean(arm1)") == {"a": [], "b": []}
    assert agent.state()["a"] == {"status": "running", "holds": ["arm1"], "need": ["arm1"],
                                  "order": 0}
    assert agent.state()["b"]["status"] == "waiting"
    # finished: the until no longer holds, the goal rule fires, the arm passes to b
    sent = perceive(agent, program, 2, "clean(arm1)", "finished(arm1)")
    assert sent == {"a": ["stop(wipe(arm1))"], "b": ["start(polish(arm1))"]}
    assert agent.state()["a"]["status"] == "idle"
    assert agent.state()["b"]["holds"] == ["arm1"]


def test_the_monitor_catches_the_old_entry_rule() -> None:
    agent, program = setup(old=True)
    perceive(agent, program, 0)
    with pytest.raises(MonitorError, match=r"ResourceSafety: a runs wipe\(arm1\) without "
                                           r"holding arm1"):
        perceive(agent, program, 1, "clean(arm1)")


def test_the_trace_check_catches_the_old_entry_rule(monkeypatch: pytest.MonkeyPatch) -> None:
    events = {}
    for old in (False, True):
        monkeypatch.setenv("TELEOR_MONITOR", "0")   # let the old rule run to make a trace
        program = Program(parse(textwrap.dedent(SRC)))
        sink = ListSink()
        calls = [(n, term_of(parse_query(c), program.db)) for n, c in  # type: ignore[arg-type]
                 (("a", "ta(arm1)"), ("b", "tb(arm1)"))]
        rep = AgentReplay(program, calls, sink, monitor=False)
        if old:
            rep.agent.tasks["a"] = OldEntryRule(program, calls[0][1])
        for i, facts in enumerate([[], ["clean(arm1)"], ["clean(arm1)", "finished(arm1)"]]):
            rep.feed(ScriptLine(i + 1, float(i), "percepts",
                                [term_of(parse_query(f), program.db)  # type: ignore[arg-type]
                                 for f in facts]))
        events[old] = [e for e in sink.events if e["event"] == "arbiter"]
    assert events[False][1]["acting"] == {"a": ["wipe(arm1)"], "b": []}
    assert events[False][1]["uses"] == {"a": ["arm1"], "b": []}
    assert replay_arbiter(events[False]).updates == 3
    assert events[True][1]["acting"] == {"a": ["wipe(arm1)"], "b": ["polish(arm1)"]}
    with pytest.raises(TraceRejected, match=r"update 2: ResourceSafety: a runs wipe\(arm1\) "
                                            r"without holding arm1"):
        replay_arbiter(events[True])


def test_the_monitor_is_on_for_every_agent_in_the_tests() -> None:
    program = Program(parse(textwrap.dedent(SRC)))
    assert Agent(program, monitor=False).monitor    # TELEOR_MONITOR=1, from tests/conftest.py
