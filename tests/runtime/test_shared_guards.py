"""Guard answers shared by the tasks of one update (teleor/runtime/shared.py): a rule of a
procedure whose guards are pure is solved once per update for every task that asks it
with the same arguments.  It must never change what runs: every trace (rounds, controls,
arbiter events) is the same with sharing and without it, with and without step 7 at the
task level, over the semantic suite's programs, the two-arm tower world with duplicated
tasks and generated percept batches; a guard that reads the clock or random numbers is
never shared."""

from __future__ import annotations

import random
import textwrap
from pathlib import Path
from typing import Any

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from teleor.lang.parser import parse_text
from teleor.logic.terms import Term, term_text
from teleor.runtime.beliefs import Update
from teleor.runtime.evaluator import Program
from teleor.runtime.replay import AgentReplay, ScriptLine, read_script
from teleor.runtime.trace import ListSink
from tests.runtime.test_incremental import FACTS, WATCH, call, case_runs
from tests.semantics.test_cases import CASES

ROOT = Path(__file__).resolve().parent.parent.parent


def run(program: Program, tasks: list[tuple[str, Term]], lines: list[ScriptLine],
        shared: bool, incremental: bool = True, until: float | None = None
        ) -> tuple[list[dict[str, Any]], int]:
    """The trace, and how many guard answers were shared (memo hits)."""
    sink = ListSink()
    rep = AgentReplay(program, tasks, sink, monitor=True)
    rep.agent.shared = shared
    rep.agent.incremental = incremental
    rep.agent.share_rounds = False   # the guards alone (whole rounds: test_shared_rounds.py)
    for line in lines:
        rep.feed(line)
    rep.finish(until)
    return sink.events, rep.agent.guard_hits


def test_the_semantic_suite_runs_the_same_with_and_without_sharing(tmp_path: Path) -> None:
    compared = 0
    shared_total = 0
    for case in CASES:
        if "check" in case.sections:
            continue
        for program, tasks, lines, until in case_runs(case, tmp_path):
            for incremental in (True, False):
                with_sharing, hits = run(program, tasks, lines, True, incremental, until)
                without, none = run(program, tasks, lines, False, incremental, until)
                assert none == 0
                assert with_sharing == without, (case.name, incremental)
                shared_total += hits
                compared += 1
    assert compared >= 80
    assert shared_total > 0


def test_the_tower_world_with_duplicated_tasks_runs_the_same_with_and_without_sharing() -> None:
    program = Program(parse_text((ROOT / "examples" / "towers_two_arm.tr").read_text(),
                                 "towers_two_arm.tr").program)
    lines = read_script(str(ROOT / "examples" / "towers_percepts.jsonl"), program)
    calls = ["makeTower(arm1, [3, 1], table1)", "makeTower(arm2, [5, 2], table2)"]
    tasks = [(f"t{i}", call(program, calls[i % 2])) for i in range(6)]
    for incremental in (True, False):
        with_sharing, hits = run(program, tasks, lines, True, incremental)
        assert with_sharing == run(program, tasks, lines, False, incremental)[0]
        assert hits > 0     # the duplicated tasks did share answers


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.tuples(st.booleans(),
                          st.lists(st.sampled_from(FACTS), max_size=5, unique=True)),
                min_size=1, max_size=10))
def test_generated_batches_run_the_same_with_and_without_sharing(
        batches: list[tuple[bool, list[str]]]) -> None:
    program = Program(parse_text(WATCH, "watch.tr").program)
    tasks = [("ta", call(program, "watch_a()")), ("tb", call(program, "watch_b()")),
             ("tc", call(program, "watch_c()")), ("tb2", call(program, "watch_b()")),
             ("ta2", call(program, "watch_a()"))]
    lines = []
    for i, (full, facts) in enumerate(batches):
        terms = [call(program, f) for f in facts]
        lines.append(ScriptLine(i + 1, float(i), "percepts" if full else "delta", terms))
    assert run(program, tasks, lines, True)[0] == run(program, tasks, lines, False)[0]


IMPURE = """
percept s: (num)
durative go: (num)
rel pick(?num)
pick(X) <= s(N) & X = random_int(1, 1000000) + N
rel fresh(?num)
fresh(X) <= s(_) & X = now()
task_start p: ()
p() {
  pick(X) ~> go(X)
}
task_start q: ()
q() {
  fresh(T) & T < 0 ~> go(T)
  s(N) ~> go(N)
}
"""


def test_guards_that_read_random_numbers_or_the_clock_are_not_shared() -> None:
    program = Program(parse_text(IMPURE, "impure.tr").program)
    assert not any(r.shared for r in program.procs[("p", 0)].rules)
    assert not any(r.shared for r in program.procs[("q", 0)].rules)
    assert all(r.shared for r in Program(parse_text(WATCH, "watch.tr").program)
               .procs[("watch_a", 0)].rules)
    from teleor.runtime.agent import Agent
    random.seed(7)
    agent = Agent(program)
    for i in range(4):
        agent.start_task(f"t{i}", call(program, "p()"))
    change = agent.store.apply(Update(percepts=[call(program, "s(1)")], time=0.0,
                                      new_percepts=True))
    out = agent.step(0.0, change)
    # each task drew its own random number: four tasks, (almost surely) four values
    picked = {term_text(out.rounds[f"t{i}"].actions[0]) for i in range(4)}
    assert len(picked) == 4


def solved_guards(shared: bool) -> tuple[int, list[str]]:
    """Five tasks of one call, one update: how many guards were solved, and the steps."""
    from teleor.runtime.agent import Agent
    from teleor.runtime.evaluator import Evaluator
    program = Program(parse_text(textwrap.dedent(WATCH), "watch.tr").program)
    agent = Agent(program)
    agent.shared = shared
    agent.share_rounds = False   # the guards alone (whole rounds: test_shared_rounds.py)
    for i in range(5):
        agent.start_task(f"t{i}", call(program, "watch_c()"))
    solved = 0
    original = Evaluator._solve

    def solve(rule: Any, args: Any, ctx: Any) -> Any:
        nonlocal solved
        solved += 1
        return original(rule, args, ctx)
    Evaluator._solve = staticmethod(solve)  # type: ignore[method-assign]
    try:
        change = agent.store.apply(Update(percepts=[call(program, "seen_c(4)")], time=0.0,
                                          new_percepts=True))
        out = agent.step(0.0, change)
    finally:
        Evaluator._solve = staticmethod(original)  # type: ignore[method-assign]
    return solved, sorted(out.steps.values())


def test_duplicated_tasks_solve_each_guard_once_per_update() -> None:
    alone, steps = solved_guards(False)
    together, same_steps = solved_guards(True)
    assert steps == same_steps == ["IdleEnter"] + ["IdleWait"] * 4
    # each task asks watch_c's first rule and probe(c, 4)'s goal rule, the one that enters
    # also probe's second rule (its goal again, while choosing): 12; shared, each of the
    # three distinct questions is solved once for all five
    assert (alone, together) == (12, 3)


NUMBERS = """
percept s: (num)
durative go: (num)
task_start p: (num)
p(X) {
  s(Y) & Y > X ~> go(X)
  true ~> go(X)
}
"""


def test_calls_equal_as_keys_but_of_other_number_types_are_not_shared() -> None:
    """``p(1)`` and ``p(1.0)`` are equal dict keys, but 1 and 1.0 do not unify: each task
    gets its own answer and its own action."""
    from teleor.runtime.agent import Agent
    program = Program(parse_text(NUMBERS, "numbers.tr").program)
    texts = {}
    for shared in (True, False):
        agent = Agent(program)
        agent.shared = shared
        for i, c in enumerate(["p(1)", "p(1.0)", "p(1)", "p(1.0)"]):
            agent.start_task(f"t{i}", call(program, c))
        change = agent.store.apply(Update(percepts=[call(program, "s(5)")], time=0.0,
                                          new_percepts=True))
        out = agent.step(0.0, change)
        texts[shared] = [term_text(out.rounds[f"t{i}"].actions[0]) for i in range(4)]
    assert texts[True] == texts[False] == ["go(1)", "go(1.0)", "go(1)", "go(1.0)"]


def test_the_memo_rests_after_an_update_that_shared_nothing_and_is_tried_again() -> None:
    """Tasks that ask nothing alike (different tower calls) share no guard answer: after
    an update with the memo and no hit the next MEMO_REST updates run without it (it only
    costs then), and the one after tries it again; an update with a hit keeps it on."""
    from teleor.lang.parser import parse_file
    from teleor.runtime.agent import MEMO_REST, Agent

    program = Program(parse_file(str(ROOT / "examples" / "towers_two_arm.tr")).program)
    common = ["on(1, table2)", "on(2, table1)", "on(3, table1)", "on(4, table2)",
              "on(5, table2)"]
    batches = [[call(program, f) for f in common + [last]]    # each update changes a percept
               for last in ("on(6, table1)", "holding(arm1, 6)")]

    def updates(agent: Agent, n: int) -> list[tuple[bool, int]]:
        """Per update: did it have the memo, and how many hits."""
        seen = []
        for k in range(n):
            used, hits = agent.memo_updates, agent.guard_hits
            agent.step(float(k), agent.store.apply(Update(percepts=batches[k % 2],
                                                          time=float(k), new_percepts=True)))
            seen.append((agent.memo_updates > used, agent.guard_hits - hits))
        return seen

    def follows_the_rule(seen: list[tuple[bool, int]]) -> None:
        assert seen[0][0]
        k = 0
        while k < len(seen) - 1:
            used, hits = seen[k]
            assert used, k
            if hits:
                k += 1
                continue
            rest = seen[k + 1:k + 1 + MEMO_REST]
            assert all(not u and h == 0 for u, h in rest), k
            k += 1 + MEMO_REST

    distinct = Agent(program)
    for i, c in enumerate(["makeTower(arm1, [3, 1], table1)", "makeTower(arm2, [5, 2], table2)"]):
        distinct.start_task(f"t{i}", call(program, c))
    seen = updates(distinct, 3 * MEMO_REST)
    follows_the_rule(seen)
    assert sum(u for u, _ in seen) <= 5            # it rested most of the time

    alike = Agent(program)
    alike.share_rounds = False        # the tasks' guards are shared, not their rounds
    for i in range(3):
        alike.start_task(f"t{i}", call(program, "makeTower(arm1, [3, 1], table1)"))
    seen = updates(alike, 6)
    follows_the_rule(seen)
    assert all(u and h > 0 for u, h in seen)       # hits every update: never rests
