"""A relation called through its name (``call(pick, X)``, ``call(p(A), B)``) is followed
by the read sets: step 7 re-evaluates a rule whose guard reads a percept through it, and
the tasks of an update do not share a guard that reaches the clock or random numbers
through it.  (Round 2's read sets followed only direct calls: step 7 kept a stale firing.)"""

from __future__ import annotations

import random

from teleor.lang.parser import parse_text
from teleor.logic.terms import term_text
from teleor.runtime.agent import Agent
from teleor.runtime.beliefs import Update
from teleor.runtime.evaluator import Program
from tests.runtime.test_incremental import call

STALE = """\
percept s(num)
durative go(num)
rel via(?num)
via(X) <= s(X)
task_start p: ()
p() {
  call(via, X) ~> go(X)
  true ~> ()
}
"""

RANDOM = """\
percept s(num)
durative go(num)
rel pick(?num)
pick(X) <= s(N) & X = random_int(1, 1000000) + N
task_start p: ()
p() {
  call(pick, X) ~> go(X)
  true ~> ()
}
"""


def actions(agent: Agent, program: Program, fact: str, t: float) -> list[str]:
    change = agent.store.apply(Update(percepts=[call(program, fact)], time=t,
                                      new_percepts=True))
    out = agent.step(t, change)
    return [term_text(out.rounds[name].actions[0]) for name in sorted(out.rounds)]


def test_step7_follows_a_relation_called_through_its_name() -> None:
    program = Program(parse_text(STALE, "stale.tr").program)
    for step7 in (True, False):
        agent = Agent(program, step7=step7)
        agent.start_task("t", call(program, "p()"))
        seen = [actions(agent, program, f"s({i})", float(i)) for i in (1, 2, 3)]
        assert seen == [["go(1)"], ["go(2)"], ["go(3)"]], (step7, seen)


def test_a_guard_reaching_random_numbers_through_a_name_is_not_shared() -> None:
    program = Program(parse_text(RANDOM, "random.tr").program)
    assert not any(r.shared for r in program.procs[("p", 0)].rules)
    random.seed(7)
    agent = Agent(program)
    for i in range(4):
        agent.start_task(f"t{i}", call(program, "p()"))
    # each task draws its own number: four tasks, (almost surely) four values
    assert len(set(actions(agent, program, "s(1)", 0.0))) == 4
