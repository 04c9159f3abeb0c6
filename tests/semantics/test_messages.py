"""Points 7 and 10 of issue 13, at the router: what handle_message sends is sent in a
single-task run as in a multi-task one (paper section 1.1, Figure 1), and a ++ message send
of a firing above a waiting atomic call reaches the router when the task enters, once
(paper section 1.1: executed "when the primitive actions (eventually) determined by that
firing are executed")."""

from __future__ import annotations

import textwrap

from teleor.facts import term_of
from teleor.lang.parser import parse, parse_query
from teleor.logic.terms import Term, term_text
from teleor.runtime.evaluator import Program
from teleor.runtime.messages import InProcessRouter
from teleor.runtime.replay import AgentReplay, Replay, ScriptLine
from teleor.runtime.trace import ListSink

SINGLE = """
percept see: (num)
durative move: (num)
dyn told(term)
act handle_message(term, agent_handle)
handle_message(tell(F), From) ~> remember([told(F)]) ; thanks(F) to From
p: ()
p() {
  told(go) ~> move(1)
  true ~> ()
}
"""

MULTI = """
arm ::= arm1
resource arm
percept clean: (arm), polished: (arm)
durative wipe: (arm), polish: (arm)
task_start ta: (arm)
ta(A) {
  true ~> work(A)
}
task_atomic work
work: (arm)
work(A) {
  clean(A) ~> ()
  true ~> wipe(A)
}
task_start tb: (arm)
tb(A) {
  true ~> buff(A) ++ got(A) to boss@base
}
task_atomic buff
buff: (arm)
buff(A) {
  polished(A) ~> ()
  true ~> polish(A)
}
"""


def term(program: Program, text: str) -> Term:
    return term_of(parse_query(text), program.db)  # type: ignore[arg-type]


def sent(router: InProcessRouter) -> list[str]:
    return [f"{term_text(m.message)} to {term_text(m.to)}" for m in router.sent]


def test_a_single_task_run_sends_what_handle_message_sends() -> None:
    program = Program(parse(textwrap.dedent(SINGLE)))
    router = InProcessRouter()
    rep = Replay(program, term(program, "p()"), ListSink(), router=router)
    rep.feed(ScriptLine(1, 0.0, "percepts", []))
    msg = term_of(parse_query("x_(bill@phone.home)").args[0], program.db)  # type: ignore[union-attr]
    rep.feed(ScriptLine(2, 1.0, "message", message=term(program, "tell(go)"), sender=msg))
    assert sent(router) == ["thanks(go) to bill@phone.home"]
    assert [term_text(a) for a in rep.rounds[-1].actions] == ["move(1)"]


def test_a_send_above_a_waiting_atomic_call_goes_out_when_the_task_enters() -> None:
    program = Program(parse(textwrap.dedent(MULTI)))
    router = InProcessRouter()
    rep = AgentReplay(program, [("a", term(program, "ta(arm1)")), ("b", term(program, "tb(arm1)"))],
                      ListSink(), router=router)
    rep.feed(ScriptLine(1, 0.0, "percepts", []))
    rep.feed(ScriptLine(2, 1.0, "percepts", []))
    assert sent(router) == []                       # b waits: its actions are not executed
    rep.feed(ScriptLine(3, 2.0, "percepts", [term(program, "clean(arm1)")]))
    assert sent(router) == ["got(arm1) to boss@base"]
    rep.feed(ScriptLine(4, 3.0, "percepts", [term(program, "clean(arm1)")]))
    assert sent(router) == ["got(arm1) to boss@base"]   # once per firing
