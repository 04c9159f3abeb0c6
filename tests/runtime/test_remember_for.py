"""remember_for(Facts, Secs): the facts are remembered now and forgotten Secs seconds later
by the driver's timers (TeleoR 1.0's create_timer(forget(Facts), Secs)); the tasks see
both changes as updates of their own."""

from __future__ import annotations

from typing import cast

from teleor.lang import ast as A
from teleor.lang.parser import parse_query, parse_text
from teleor.logic.ground import term_of
from teleor.logic.terms import Term, term_text
from teleor.runtime.driver import Driver
from teleor.runtime.evaluator import Program, run_action
from teleor.runtime.trace import ListSink

PROGRAM = """\
def thing ::= bottle | can
tel_percept see(thing)
tel_action beep(), turn()
dyn recent(thing)
tel_start watch()
watch() {
  recent(T) ~> beep()
  see(T) ~> turn() ++ remember_for([recent(T)], 2.5)
  true ~> ()
}
act mark(!thing, !num)
mark(T, S) ~> remember_for([recent(T)], S)
"""


def program() -> Program:
    result = parse_text(PROGRAM, "watch.qlg")
    assert result.ok, [d.message for d in result.diagnostics]
    return Program(result.program)


def t(p: Program, text: str) -> Term:
    return term_of(cast(A.Expr, parse_query(text)), p.db)


def beliefs(d: Driver, key: tuple[str, int]) -> list[str]:
    return sorted(term_text(f) for f in d.agent.store.snapshot().facts(key))


def actions(d: Driver) -> list[str]:
    return [term_text(a) for a in d.last["t"].actions]


def test_a_remembered_fact_is_forgotten_after_its_time_and_the_task_responds() -> None:
    p = program()
    sink = ListSink()
    d = Driver(p, [("t", t(p, "watch()"))], sink)
    d.percepts([t(p, "see(can)")], time=0.0)
    # the ++ of the firing remembers recent(can): the next round (same time) sees it
    assert beliefs(d, ("recent", 1)) == ["recent(can)"]
    assert actions(d) == ["beep()"]
    assert d.wakeup == 2.5                       # the expiry is the driver's next timer
    d.percepts([], time=1.0)
    assert beliefs(d, ("recent", 1)) == ["recent(can)"] and actions(d) == ["beep()"]
    d.advance(2.0)
    assert beliefs(d, ("recent", 1)) == ["recent(can)"]
    d.advance(3.0)                               # the timer fell due at 2.5
    assert beliefs(d, ("recent", 1)) == []
    assert actions(d) == []
    timers = [e for e in sink.events if e.get("event") == "round"
              and e.get("cause") == "timer"]
    assert [e["time"] for e in timers] == [2.5]


def test_the_fact_goes_at_the_time_even_when_time_jumps_past_it() -> None:
    p = program()
    d = Driver(p, [("t", t(p, "watch()"))], ListSink())
    d.percepts([t(p, "see(bottle)")], time=0.0)
    d.percepts([], time=0.5)
    assert beliefs(d, ("recent", 1)) == ["recent(bottle)"]
    d.percepts([], time=10.0)                   # the expiry at 2.5 ran first
    assert beliefs(d, ("recent", 1)) == []
    assert actions(d) == []


def test_an_input_at_the_expiry_time_sees_the_fact_gone() -> None:
    p = program()
    d = Driver(p, [("t", t(p, "watch()"))], ListSink())
    d.percepts([t(p, "see(bottle)")], time=0.0)
    d.percepts([], time=1.0)
    d.percepts([], time=2.5)
    assert beliefs(d, ("recent", 1)) == [] and actions(d) == []


def test_while_the_percept_stays_each_new_firing_remembers_it_again() -> None:
    # the fact goes at 2.5; the rule that remembered it fires anew (its guard holds
    # again once recent(T) is gone) and remembers it for another 2.5 s
    p = program()
    d = Driver(p, [("t", t(p, "watch()"))], ListSink())
    d.percepts([t(p, "see(bottle)")], time=0.0)
    d.advance(3.0)
    assert beliefs(d, ("recent", 1)) == ["recent(bottle)"]
    assert d.wakeup == 5.0


def test_an_action_rule_records_the_expiry_in_its_round() -> None:
    p = program()
    out = run_action(p, t(p, "mark(bottle, 4)"), {}, {})
    assert [term_text(f) for f in out.remember] == ["recent(bottle)"]
    assert [(term_text(f), s) for f, s in out.expiring] == [("recent(bottle)", 4.0)]


def test_remember_for_needs_a_list_and_a_number() -> None:
    from teleor.runtime.evaluator import TaskError
    p = program()
    try:
        run_action(p, t(p, "remember_for(recent(can), 1)"), {}, {})
    except TaskError as err:
        assert err.code == "eval-error" and "a list of facts" in err.message
    else:
        raise AssertionError("remember_for of a fact, not a list, ran")
