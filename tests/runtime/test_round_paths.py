"""The evaluator's short cuts give the rounds a full evaluation gives.

Step 7 keeps a whole stack when nothing it can read changed; a rule whose guard starts
with a query of a percept that has no facts is passed over without evaluating; action
rules are compiled once; "no rule applies" is an exception of its own.
"""

from __future__ import annotations

import textwrap

import pytest

from teleor.facts import ground_fact
from teleor.lang import parser
from teleor.lang.parser import parse_query
from teleor.logic.compile import FactTable
from teleor.logic.terms import Struct, Term, term_text
from teleor.runtime.beliefs import BeliefStore, Update
from teleor.runtime.evaluator import Evaluator, NoRuleApplies, Program, Round, TaskError, \
    run_action

TWO_LEVELS = """
percept near: (), see: (num), noise: (num), stop: ()
durative move: (num), turn: ()
top() {
  stop() ~> ()
  true ~> go()
}
go() {
  near() ~> ()
  see(D) ~> move(D)
  true ~> turn()
}
"""


def fact(prog: Program, text: str) -> Term:
    t = ground_fact(parse_query(text), prog.db)  # type: ignore[arg-type]
    assert t is not None
    return t


def texts(r: Round) -> tuple[list[str], list[str], list[tuple[str, bool]], str | None]:
    return ([c.text() for c in r.controls], [term_text(a) for a in r.actions],
            [(term_text(e.call), e.new) for e in r.stack],
            None if r.error is None else r.error.code)


def run_batches(step7: bool, batches: list[list[str]]) -> list[object]:
    prog = Program(parser.parse(textwrap.dedent(TWO_LEVELS)))
    store = BeliefStore(prog.ast)
    ev = Evaluator(prog, fact(prog, "top()"), step7=step7)
    out: list[object] = []
    for i, batch in enumerate(batches):
        change = store.apply(Update(percepts=[fact(prog, f) for f in batch], time=float(i),
                                    new_percepts=True))
        r = ev.step(store.snapshot(), float(i), changed=change.changed)
        out.append(texts(r))
        if i == 3:   # the agent stops the task's actions from outside (as a kill does)
            ev.last_actions = []
    return out


def test_step7_keeping_the_whole_stack_gives_the_rounds_of_a_full_evaluation() -> None:
    batches = [["see(3)"], ["see(3)", "noise(1)"], ["see(3)", "noise(2)"],
               ["see(3)", "noise(3)"], ["see(3)", "noise(4)"], ["see(2)", "noise(4)"],
               ["see(2)"], ["near()"], ["near()", "noise(5)"], ["stop()"]]
    kept = run_batches(True, batches)
    assert kept == run_batches(False, batches)
    # the rounds themselves: an unrelated percept sends nothing and marks nothing new; the
    # actions stopped from outside are started again by the next round, kept or not
    assert kept[1] == ([], ["move(3)"], [("top()", False), ("go()", False)], None)
    assert kept[4] == (["start(move(3))"], ["move(3)"],
                       [("top()", False), ("go()", False)], None)
    assert kept[5][0] == ["modify(move(3), move(2))"]


def test_step7_counts_every_call_it_keeps() -> None:
    prog = Program(parser.parse(textwrap.dedent(TWO_LEVELS)))
    store = BeliefStore(prog.ast)
    ev = Evaluator(prog, fact(prog, "top()"))
    store.apply(Update(percepts=[fact(prog, "see(3)")], new_percepts=True))
    ev.step(store.snapshot(), 0.0)
    change = store.apply(Update(add=[fact(prog, "noise(1)")], new_percepts=True))
    before = (ev.skipped, ev.evaluated)
    r = ev.step(store.snapshot(), 1.0, changed=change.changed)
    assert r.controls == [] and [term_text(a) for a in r.actions] == ["move(3)"]
    assert (ev.skipped, ev.evaluated) == (before[0] + 2, before[1])


def test_actions_stopped_in_place_from_outside_are_started_again_by_a_kept_round() -> None:
    prog = Program(parser.parse(textwrap.dedent(TWO_LEVELS)))
    store = BeliefStore(prog.ast)
    ev = Evaluator(prog, fact(prog, "top()"))
    store.apply(Update(percepts=[fact(prog, "see(3)")], new_percepts=True))
    ev.step(store.snapshot(), 0.0)
    ev.last_actions.clear()
    change = store.apply(Update(add=[fact(prog, "noise(1)")], new_percepts=True))
    r = ev.step(store.snapshot(), 1.0, changed=change.changed)
    assert [c.text() for c in r.controls] == ["start(move(3))"]


FIRST_QUERY = """
percept p: (num), q: ()
durative a: (num), b: ()
fun f: (num) -> num
f(X) -> X / 0
r() {
  p(f(1)) ~> a(1)
  q() ~> b()
}
"""


def test_a_rule_whose_first_query_has_no_facts_is_passed_over() -> None:
    prog = Program(parser.parse(textwrap.dedent(FIRST_QUERY)))
    ev = Evaluator(prog, fact(prog, "r()"))
    r = ev.step({("q", 0): FactTable([()])}, 0.0)
    assert r.error is None and [c.text() for c in r.controls] == ["start(b())"]


def test_a_present_empty_table_is_still_asked_when_the_query_computes_something() -> None:
    # the query's argument is evaluated before the (empty) table is searched: its fault is
    # reported, as a full evaluation of the guard reports it
    prog = Program(parser.parse(textwrap.dedent(FIRST_QUERY)))
    ev = Evaluator(prog, fact(prog, "r()"))
    r = ev.step({("p", 1): FactTable([]), ("q", 0): FactTable([()])}, 0.0)
    assert r.error is not None and r.error.code == "eval-error"


ACTS = """
percept seen: (num)
act note(num), outer(num), unknown_inside()
note(X) :: X > 0 ~> forget([seen(_)]) ; remember([seen(X)])
outer(X) ~> note(X)
unknown_inside() ~> fly_to(moon)
"""


def test_no_rule_applies_is_an_exception_of_its_own() -> None:
    prog = Program(parser.parse(textwrap.dedent(ACTS)))
    with pytest.raises(NoRuleApplies) as err:
        run_action(prog, Struct("note", (-1,)), {}, {})
    assert err.value.code == "eval-error" and "no rule of action note/1" in err.value.message
    with pytest.raises(NoRuleApplies):      # found inside another action rule: the same
        run_action(prog, Struct("outer", (-1,)), {}, {})
    with pytest.raises(TaskError) as other:  # an action nobody defines is another fault
        run_action(prog, Struct("unknown_inside", ()), {}, {})
    assert not isinstance(other.value, NoRuleApplies)


def test_action_rules_are_compiled_once_and_do_not_grow_with_use() -> None:
    prog = Program(parser.parse(textwrap.dedent(ACTS)))
    out = run_action(prog, Struct("note", (2,)), {}, {})
    assert [term_text(t) for t in out.remember] == ["seen(2)"] and len(out.forget) == 1
    rules = prog.action_rules(("note", 1))
    assert rules is not None and rules is prog.action_rules(("note", 1))
    size = rules[0].scope.size
    for i in range(1, 50):
        out = run_action(prog, Struct("note", (i,)), {}, {})
        assert [term_text(t) for t in out.remember] == [f"seen({i})"]
    assert rules[0].scope.size == size
