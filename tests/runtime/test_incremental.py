"""Step 7 at the task level (Agent._kept): a task whose call cannot read anything an update
changed keeps its round without being evaluated.  It must never change what runs: every
trace (rounds, controls, arbiter events) is the same with the skip and without it, over
the semantic suite's programs, the two-arm tower world and generated percept batches."""

from __future__ import annotations

import textwrap
from pathlib import Path
from typing import Any

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from teleor.lang.parser import parse_query, parse_text
from teleor.logic.ground import term_of
from teleor.logic.terms import Term, term_text
from teleor.runtime.evaluator import Program
from teleor.runtime.replay import AgentReplay, ScriptLine, read_script
from teleor.runtime.trace import ListSink
from tests.semantics.test_cases import CASES, Case

ROOT = Path(__file__).resolve().parent.parent.parent


def call(program: Program, text: str) -> Term:
    return term_of(parse_query(text), program.db)  # type: ignore[arg-type]


def run(program: Program, tasks: list[tuple[str, Term]], lines: list[ScriptLine],
        incremental: bool, until: float | None = None) -> tuple[list[dict[str, Any]], int]:
    sink = ListSink()
    rep = AgentReplay(program, tasks, sink, monitor=True)
    rep.agent.incremental = incremental
    for line in lines:
        rep.feed(line)
    rep.finish(until)
    return sink.events, rep.agent.kept


def case_runs(case: Case, tmp: Path) -> list[tuple[Program, list[tuple[str, Term]],
                                                    list[ScriptLine], float | None]]:
    out = []
    for dialect, source in case.programs.items():
        result = parse_text(textwrap.dedent(source), "case.qlg" if dialect == "teleor1"
                            else "case.tr")
        program = Program(result.program)
        script = tmp / "script.jsonl"
        script.write_text(case.sections["script"])
        tasks = []
        for i, text in enumerate(case.sections["tasks"].split("\n")):
            if text.strip():
                name, _, c = text.partition("=") if "=" in text.split("(")[0] else ("", "", text)
                tasks.append((name.strip() or f"task{i + 1}", call(program, c.strip())))
        until = float(case.sections["until"]) if "until" in case.sections else None
        out.append((program, tasks, read_script(str(script), program), until))
    return out


def test_the_semantic_suite_runs_the_same_with_and_without_the_skip(tmp_path: Path) -> None:
    kept_total = 0
    compared = 0
    for case in CASES:
        if "check" in case.sections:
            continue
        for program, tasks, lines, until in case_runs(case, tmp_path):
            with_skip, kept = run(program, tasks, lines, True, until)
            without, none = run(program, tasks, lines, False, until)
            assert none == 0
            assert with_skip == without, case.name
            kept_total += kept
            compared += 1
    assert compared >= 40
    assert kept_total > 0      # the skip did happen somewhere in the suite


WATCH = """
sensor ::= a | b | c
resource sensor
percept seen_a: (num), seen_b: (num), seen_c: (num), go: ()
durative look: (sensor, num), stare: (num)
discrete beep: ()
task_start watch_a: ()
watch_a() {
  seen_a(N) & N > 2 ~> ()
  seen_a(N) ~> probe(a, N)
  true ~> beep
}
task_start watch_b: ()
watch_b() {
  seen_b(N) & go ~> probe(b, N)
  seen_b(N) ~> stare(N)
  true ~> ()
}
task_start watch_c: ()
watch_c() {
  seen_c(N) ~> probe(c, N)
  true ~> ()
}
task_atomic probe
probe: (sensor, num)
probe(S, N) {
  N > 5 ~> ()
  true ~> look(S, N)
}
"""

FACTS = ["seen_a(1)", "seen_a(3)", "seen_a(7)", "seen_b(2)", "seen_b(6)", "seen_c(4)",
         "seen_c(9)", "go"]


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.tuples(st.booleans(),
                          st.lists(st.sampled_from(FACTS), max_size=5, unique=True)),
                min_size=1, max_size=10))
def test_generated_batches_run_the_same_with_and_without_the_skip(
        batches: list[tuple[bool, list[str]]]) -> None:
    program = Program(parse_text(WATCH, "watch.tr").program)
    tasks = [("ta", call(program, "watch_a()")), ("tb", call(program, "watch_b()")),
             ("tc", call(program, "watch_c()")), ("tb2", call(program, "watch_b()"))]
    lines = []
    for i, (full, facts) in enumerate(batches):
        terms = [call(program, f) for f in facts]
        lines.append(ScriptLine(i + 1, float(i), "percepts" if full else "delta", terms))
    with_skip, _ = run(program, tasks, lines, True)
    without, _ = run(program, tasks, lines, False)
    assert with_skip == without


def test_a_task_that_reads_nothing_of_a_batch_is_not_evaluated() -> None:
    program = Program(parse_text(WATCH, "watch.tr").program)
    tasks = [("ta", call(program, "watch_a()")), ("tc", call(program, "watch_c()"))]
    rep = AgentReplay(program, tasks, ListSink(), monitor=True)
    rep.feed(ScriptLine(1, 0.0, "percepts", [call(program, "seen_a(1)"), call(program, "seen_c(4)")]))
    tc = rep.agent.tasks["tc"]
    evaluated = tc.evaluated
    rep.feed(ScriptLine(2, 1.0, "delta", [call(program, "seen_a(3)")], [call(program, "seen_a(1)")]))
    # only seen_a changed: watch_c's round is kept, its probe(c, 4) still runs and holds c
    assert tc.evaluated == evaluated and rep.agent.kept == 1
    assert [term_text(a) for a in rep.last["tc"].actions] == ["look(c, 4)"]
    assert rep.agent.state()["tc"]["holds"] == ["c"]


def test_the_tower_world_runs_the_same_with_and_without_the_skip() -> None:
    program = Program(parse_text((ROOT / "examples" / "towers_two_arm.tr").read_text(),
                                 "towers_two_arm.tr").program)
    lines = read_script(str(ROOT / "examples" / "towers_percepts.jsonl"), program)
    tasks = [("t1", call(program, "makeTower(arm1, [3, 1], table1)")),
             ("t2", call(program, "makeTower(arm2, [5, 2], table2)"))]
    assert run(program, tasks, lines, True)[0] == run(program, tasks, lines, False)[0]
