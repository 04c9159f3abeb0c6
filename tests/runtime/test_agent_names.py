"""The agent's names as a program asks for them: this_process_name/1 and this_agent_name/1
(the name the driver is given: ``teleor agent --name``, else TeleoR 1.0's default
``agent``), this_task_name/1 and this_thread_name/1 (the task asking; 1.0's thread names)."""

from __future__ import annotations

from typing import cast

from teleor.lang import ast as A
from teleor.lang.parser import parse_query, parse_text
from teleor.logic.ground import term_of
from teleor.logic.terms import Atom, Term, term_text
from teleor.runtime.driver import DEFAULT_PROCESS_NAME, Driver, process_name
from teleor.runtime.evaluator import Program, run_action
from teleor.runtime.messages import InProcessRouter
from teleor.runtime.trace import ListSink

PROGRAM = """\
def info ::= me(atom, atom, atom, atom)
tel_percept go_on()
tel_action move()
tel_start t()
t() {
  go_on() & this_process_name(P) & this_agent_name(A) & this_task_name(T)
      & this_thread_name(H) ~> move() ++ me(P, A, T, H) to monitor
  true ~> ()
}
act report_name()
report_name() :: this_process_name(P) & this_thread_name(H) ~> me(P, P, none, H) to monitor
"""


def program() -> Program:
    result = parse_text(PROGRAM, "names.qlg")
    assert result.ok, [d.message for d in result.diagnostics]
    return Program(result.program)


def t(p: Program, text: str) -> Term:
    return term_of(cast(A.Expr, parse_query(text)), p.db)


def sent(router: InProcessRouter) -> list[str]:
    return [term_text(m.message) for m in router.sent]


def test_an_agent_without_an_address_is_named_agent_as_in_teleor1() -> None:
    p = program()
    router = InProcessRouter()
    d = Driver(p, [("task1", t(p, "t()"))], ListSink(), router=router)
    assert d.process_name == DEFAULT_PROCESS_NAME == "agent"
    d.percepts([t(p, "go_on()")], time=0.0)
    # TeleoR 1.0 (the oracle) gives agent, task1 and eval_handler_ for these; it declares
    # this_agent_name but does not define it (a call is an undefined-predicate fault
    # there): teleor answers the process name
    assert sent(router) == ["me(agent, agent, task1, eval_handler_)"]


def test_the_name_comes_from_the_address_or_is_given() -> None:
    assert process_name(Atom("robot7@lab")) == "robot7"
    assert process_name(Atom("log:robot7@lab")) == "robot7"
    assert process_name(None) == "agent"
    p = program()
    router = InProcessRouter()
    d = Driver(p, [("job", t(p, "t()"))], ListSink(), router=router, me=Atom("arm2@lab"))
    d.percepts([t(p, "go_on()")], time=0.0)
    d.name_process("renamed")
    d.percepts([], time=1.0)
    d.percepts([t(p, "go_on()")], time=2.0)
    assert sent(router) == ["me(arm2, arm2, job, eval_handler_)",
                            "me(renamed, renamed, job, eval_handler_)"]


def test_outside_a_task_there_is_no_task_name_and_the_thread_is_thread0() -> None:
    p = program()
    d = Driver(p, [], ListSink())
    facts = d.agent.store.snapshot()
    out = run_action(p, Atom("report_name"), facts, {})
    assert [term_text(m) for m, _ in out.messages] == ["me(agent, agent, none, thread0)"]
    q = parse_query("this_task_name(T)")
    from teleor.logic.solve import Query
    assert list(Query(p.db, q).answers(facts)) == []


def test_two_tasks_in_the_same_state_each_get_their_own_name() -> None:
    # the tasks of one update share pure guards' answers (shared.py) and a task in the
    # same state as another takes its round over (twins.py): a guard asking
    # this_task_name is not pure
    result = parse_text("tel_percept go_on()\ntel_action move(atom)\ntel_start t()\n"
                        "t() {\n  go_on() & this_task_name(T) ~> move(T)\n  true ~> ()\n}\n",
                        "twins.qlg")
    p = Program(result.program)
    d = Driver(p, [("a", t(p, "t()")), ("b", t(p, "t()"))], ListSink())
    d.percepts([t(p, "go_on()")], time=0.0)
    assert {n: [term_text(x) for x in r.actions] for n, r in d.last.items()} == \
        {"a": ["move(a)"], "b": ["move(b)"]}
