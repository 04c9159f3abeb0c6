"""Whole rounds shared by the tasks of one update that are in the same state
(teleor/runtime/twins.py): a task whose state is that of a task evaluated earlier in the
update, and that gets the same answer from the arbiter, takes that round over.  It must
never change what runs: every trace (rounds, controls, arbiter events) and every task's
state after every update (stack, firings with their sends, ``++`` and timed-step marks,
running actions, step 7's steady state, counters) is the same with the sharing and
without it -- over the semantic suite's programs with every task run twice, the two-arm
tower world with duplicated tasks, programs with timers, ``wait ... repeat``, timed
sequences and ``++`` parts, and generated percept batches."""

from __future__ import annotations

import textwrap
from pathlib import Path
from typing import Any

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from teleor.lang.parser import parse_text
from teleor.logic.terms import Term, term_text
from teleor.runtime.agent import Agent
from teleor.runtime.beliefs import Update
from teleor.runtime.evaluator import Program, describe_stack
from teleor.runtime.replay import AgentReplay, ScriptLine, read_script
from teleor.runtime.trace import ListSink
from tests.runtime.test_incremental import FACTS, WATCH, call, case_runs
from tests.semantics.test_cases import CASES

ROOT = Path(__file__).resolve().parent.parent.parent


def state(agent: Agent) -> list[Any]:
    """Every task's state, as far as a round can tell it apart."""
    out: list[Any] = []
    for name, ev in agent.tasks.items():
        firings = [(e.firing.rule, [term_text(t) for t in e.firing.theta], e.firing.started,
                    e.firing.sends, e.firing.error_added, e.firing.aux_done, e.firing.step,
                    [term_text(t) for t in e.firing.values], e.new) for e in ev.stack]
        out.append((name, describe_stack(ev.stack), firings,
                    [term_text(a) for a in ev.last_actions], ev.steady is not None,
                    ev.skipped, ev.evaluated))
    return out


def run(program: Program, tasks: list[tuple[str, Term]], lines: list[ScriptLine],
        share: bool, incremental: bool = True, guards: bool = True,
        until: float | None = None) -> tuple[list[dict[str, Any]], list[Any], int]:
    """The trace, the tasks' states after each line, and how many rounds were taken over."""
    sink = ListSink()
    rep = AgentReplay(program, tasks, sink, monitor=True)
    rep.agent.share_rounds = share
    rep.agent.incremental = incremental
    rep.agent.shared = guards
    states = []
    for line in lines:
        rep.feed(line)
        states.append(state(rep.agent))
    rep.finish(until)
    states.append(state(rep.agent))
    return sink.events, states, rep.agent.rounds_shared


def twice(tasks: list[tuple[str, Term]]) -> list[tuple[str, Term]]:
    """Every task, and a second one of the same call."""
    return tasks + [(f"{name}_2", c) for name, c in tasks]


def test_the_semantic_suite_runs_the_same_with_and_without_shared_rounds(
        tmp_path: Path) -> None:
    compared = 0
    shared_total = 0
    for case in CASES:
        if "check" in case.sections:
            continue
        for program, tasks, lines, until in case_runs(case, tmp_path):
            for incremental, guards in ((True, True), (False, False)):
                for ts in (tasks, twice(tasks)):
                    trace, states, shared = run(program, ts, lines, True, incremental,
                                                guards, until)
                    trace_off, states_off, none = run(program, ts, lines, False, incremental,
                                                      guards, until)
                    assert none == 0
                    assert trace == trace_off, (case.name, incremental, len(ts))
                    assert states == states_off, (case.name, incremental, len(ts))
                    shared_total += shared
                    compared += 1
    assert compared >= 160
    assert shared_total > 0


def tower_tasks(program: Program, n: int) -> list[tuple[str, Term]]:
    calls = ["makeTower(arm1, [3, 1], table1)", "makeTower(arm2, [5, 2], table2)",
             "makeTower(arm1, [6, 4], table1)"]
    return [(f"t{i}", call(program, calls[i % len(calls)])) for i in range(n)]


def test_the_tower_world_with_duplicated_tasks_runs_the_same_with_and_without() -> None:
    program = Program(parse_text((ROOT / "examples" / "towers_two_arm.tr").read_text(),
                                 "towers_two_arm.tr").program)
    lines = read_script(str(ROOT / "examples" / "towers_percepts.jsonl"), program)
    tasks = tower_tasks(program, 9)
    for incremental in (True, False):
        for guards in (True, False):
            trace, states, shared = run(program, tasks, lines, True, incremental, guards)
            assert (trace, states) == run(program, tasks, lines, False, incremental,
                                          guards)[:2]
            assert shared > 0


TIMED = """
percept s: (num), t: (num)
durative go: (num), turn: (num), beep: ()
discrete note: (num)
task_start a: ()
a() {
  s(X) & X > 5 ~> go(X) for 2; turn(X) for 1
  s(X) while t(_) min 1.5 ~> go(X)
  true ~> beep()
}
task_start b: ()
b() {
  t(X) & X > 3 ~> note(X) wait 1 repeat 2
  t(X) ~> go(X) ++ remember([seen(X)])
  true ~> turn(0)
}
task_start c: ()
c() {
  s(X) until t(X) ~> go(X)
  t(X) or_while min_time 2 ~> turn(X)
  true ~> ()
}
"""

FEED = ["s", "t"]


def timed_lines(program: Program, batches: list[tuple[float, list[tuple[str, int]]]]
                ) -> list[ScriptLine]:
    lines = []
    for i, (t, facts) in enumerate(batches):
        terms = [call(program, f"{k}({v})") for k, v in facts]
        lines.append(ScriptLine(i + 1, t, "percepts", terms))
        lines.append(ScriptLine(i + 1, t + 0.5, "time", []))
    return lines


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.tuples(st.floats(0.2, 2.0), st.lists(
    st.tuples(st.sampled_from(FEED), st.integers(0, 8)), max_size=3, unique_by=lambda x: x[0])),
    min_size=1, max_size=8))
def test_timers_sequences_and_plus_parts_run_the_same_with_and_without(
        batches: list[tuple[float, list[tuple[str, int]]]]) -> None:
    program = Program(parse_text(TIMED, "timed.tr").program)
    tasks = [(f"{c}{i}", call(program, f"{c}()")) for i in range(3) for c in "abc"]
    t = 0.0
    timed = []
    for dt, facts in batches:
        t += dt
        timed.append((t, facts))
    lines = timed_lines(program, timed)
    trace, states, _ = run(program, tasks, lines, True)
    assert (trace, states) == run(program, tasks, lines, False)[:2]


def test_tasks_of_one_call_and_state_take_over_the_round() -> None:
    """Six tasks of one call waiting at one atomic call: after the first update, one
    holds the resources and five wait; from then on one task of each state is evaluated
    and the other waiters take its round over."""
    program = Program(parse_text((ROOT / "examples" / "towers_two_arm.tr").read_text(),
                                 "towers_two_arm.tr").program)
    world = ["on(1, table2)", "on(2, table1)", "on(3, table1)", "on(4, table2)",
             "on(5, table2)", "on(6, table1)", "on(7, table1)", "on(8, table1)"]
    agents = []
    for share in (True, False):
        agent = Agent(program)
        agent.share_rounds = share
        for i in range(6):
            agent.start_task(f"t{i}", call(program, "makeTower(arm1, [3, 1], table1)"))
        rounds = []
        for k in range(3):
            facts = world if k % 2 == 0 else world[:-1] + ["holding(arm1, 8)"]
            change = agent.store.apply(Update(percepts=[call(program, f) for f in facts],
                                              time=float(k), new_percepts=True))
            out = agent.step(float(k), change)
            rounds.append((out.sequence, {n: (describe_stack(r.stack),
                                              [term_text(a) for a in r.actions],
                                              [str(c) for c in r.controls], r.waiting,
                                              r.wakeup)
                                          for n, r in out.rounds.items()}))
        agents.append((agent, rounds, state(agent)))
    (on, rounds_on, state_on), (off, rounds_off, state_off) = agents
    assert rounds_on == rounds_off and state_on == state_off
    assert [s for _, s, _ in rounds_on[0][0]] == ["IdleEnter"] + ["IdleWait"] * 5
    # update 1: t1 evaluated, t2..t5 take its round; updates 2 and 3: t0 and t1 evaluated
    assert on.rounds_shared == 4 + 4 + 4 and off.rounds_shared == 0


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.tuples(st.booleans(),
                          st.lists(st.sampled_from(FACTS), max_size=5, unique=True)),
                min_size=1, max_size=10))
def test_generated_batches_run_the_same_with_and_without_shared_rounds(
        batches: list[tuple[bool, list[str]]]) -> None:
    program = Program(parse_text(textwrap.dedent(WATCH), "watch.tr").program)
    tasks = [(f"{c}{i}", call(program, f"watch_{c}()")) for i in range(3) for c in "abc"]
    lines = []
    for i, (full, facts) in enumerate(batches):
        terms = [call(program, f) for f in facts]
        lines.append(ScriptLine(i + 1, float(i), "percepts" if full else "delta", terms))
    for incremental in (True, False):
        trace, states, _ = run(program, tasks, lines, True, incremental)
        assert (trace, states) == run(program, tasks, lines, False, incremental)[:2]


def test_tasks_with_timers_and_plus_parts_share_what_they_may() -> None:
    """Rounds of timed firings (a timed sequence, ``while ... min``, ``wait ... repeat``) are
    taken over; those with a ``++`` part on the stack are not (each task runs its own)."""
    program = Program(parse_text(TIMED, "timed.tr").program)
    tasks = [(f"{c}{i}", call(program, f"{c}()")) for i in range(3) for c in "abc"]
    lines = timed_lines(program, [(1.0, [("s", 7)]), (2.0, [("s", 2), ("t", 1)]),
                                  (3.5, [("t", 5)]), (4.0, [("t", 2)]), (6.0, [])])
    trace, states, shared = run(program, tasks, lines, True)
    assert (trace, states) == run(program, tasks, lines, False)[:2]
    assert shared > 0
    # b's ++ part ran in each b task, once per firing
    plus = sorted(e["task_name"] for e in trace if e["event"] == "round"
                  and str(e["task_name"]).startswith("b") and e["remember"])
    assert plus and plus == sorted(["b0", "b1", "b2"] * (len(plus) // 3))


RANDOM = """
percept s: (num)
durative go: (num)
rel pick(?num)
pick(X) <= s(N) & X = random_int(1, 1000000) + N
task_start p: ()
p() {
  pick(X) ~> go(X)
  true ~> ()
}
task_start q: ()
q() {
  s(N) ~> go(random_int(1, 1000000) + N)
  true ~> ()
}
"""


def test_rounds_that_read_random_numbers_are_not_taken_over() -> None:
    import random
    program = Program(parse_text(RANDOM, "random.tr").program)
    random.seed(11)
    agent = Agent(program)
    for i in range(4):
        agent.start_task(f"p{i}", call(program, "p()"))
        agent.start_task(f"q{i}", call(program, "q()"))
    change = agent.store.apply(Update(percepts=[call(program, "s(1)")], time=0.0,
                                      new_percepts=True))
    out = agent.step(0.0, change)
    # each task drew its own number: (almost surely) four values per call
    for c in "pq":
        assert len({term_text(out.rounds[f"{c}{i}"].actions[0]) for i in range(4)}) == 4
    assert agent.rounds_shared == 0


LINES = """
percept s: (num)
durative go: (num)
task_start p: ()
p() {
  s(X) & X > 5 ~> go(X) ++ remember([seen(X)])
  s(X) ~> go(X)
  true ~> ()
}
"""


def test_a_task_leaves_its_lineage_when_its_state_changes_otherwise() -> None:
    """A task is in the lineage of the shared round it gave or took over only while its
    stack and actions are the lists that round left: a round not shared (a ``++`` part
    ran) or a driver replacing its actions takes it out, and its state is compared."""
    from teleor.runtime.twins import lineage
    program = Program(parse_text(LINES, "lines.tr").program)
    agent = Agent(program)
    for i in range(3):
        agent.start_task(f"p{i}", call(program, "p()"))

    def batch(v: int, t: float) -> None:
        change = agent.store.apply(Update(percepts=[call(program, f"s({v})")], time=t,
                                          new_percepts=True))
        agent.step(t, change)
    batch(1, 0.0)
    lines = [lineage(ev) for ev in agent.tasks.values()]
    assert lines[0] is not None and lines == [lines[0]] * 3 and agent.rounds_shared == 2
    batch(7, 1.0)      # p's first rule runs its ++ part: no round is shared
    assert [lineage(ev) for ev in agent.tasks.values()] == [None] * 3
    assert agent.rounds_shared == 2
    batch(2, 2.0)
    assert all(lineage(ev) is not None for ev in agent.tasks.values())
    agent.tasks["p1"].last_actions = []     # as a driver that stops its actions
    assert lineage(agent.tasks["p1"]) is None
    assert lineage(agent.tasks["p0"]) is not None


def test_a_negative_zero_is_not_taken_for_a_zero() -> None:
    """-0.0 == 0.0 as numbers, but a task started with one must send it, not the other:
    the task-call, guard-answer and round sharing all tell them apart."""
    program = Program(parse_text(textwrap.dedent("""\
        durative go: (num)
        task_start p: (num)
        p(X) {
          X > 1 ~> ()
          true ~> go(X)
        }
        """), "zero.tr").program)
    for shared in (True, False):
        agent = Agent(program)
        agent.shared = agent.share_rounds = shared
        agent.start_task("a", call(program, "p(0.0)"))
        agent.start_task("b", call(program, "p(-0.0)"))
        out = agent.step(0.0, agent.store.apply(Update(time=0.0)))
        sent = {n: [c.text() for c in r.controls] for n, r in out.rounds.items()}
        assert sent == {"a": ["start(go(0.0))"], "b": ["start(go(-0.0))"]}, shared


def test_a_shared_state_asking_other_resources_stops_the_agent(monkeypatch: Any) -> None:
    """If two states were ever taken for one wrongly (planted here: every state matches
    the first), the task that then asks the arbiter for other resources trips the
    monitor, and the monitor stops the agent: it is not turned into a quiet task fault."""
    import pytest

    from teleor.runtime import twins
    from teleor.runtime.agent import MonitorError

    program = Program(parse_text(textwrap.dedent("""\
        arm ::= arm1 | arm2
        resource arm
        percept s: (num)
        durative go: (arm)
        task_start a: (arm)
        a(A) {
          true ~> w(A)
        }
        task_atomic w: (arm)
        w(A) {
          s(1) ~> ()
          true ~> go(A)
        }
        """), "planted.tr").program)

    def first(self: Any, ev: Any, line: Any) -> Any:
        return next((s for states in self.states.values() for s in states), None)

    monkeypatch.setattr(twins.Before, "same", lambda self, ev: True)
    monkeypatch.setattr(twins.Twins, "find", first)
    monkeypatch.setattr(Agent, "_same_roots", lambda self: True)
    agent = Agent(program)
    agent.start_task("a1", call(program, "a(arm1)"))
    agent.start_task("a2", call(program, "a(arm2)"))
    with pytest.raises(MonitorError, match="shared state"):
        agent.step(0.0, agent.store.apply(Update(percepts=[], time=0.0, new_percepts=True)))
