"""The semantic suite: tests/semantics/cases/*.case, one small program, its tasks, a percept
script and the expected rounds per case (format below), each citing the section of the
paper or of the TeleoR 1.0 reference manual it follows.  The expected rounds were written
by reasoning from those definitions (and docs/semantics.md), not recorded from the code.

A case file has sections, each starting with a line ``== NAME``:

``== cite``      where the behaviour is defined (paper section / refman section)
``== paper`` and/or ``== teleor1``
                 the program in the paper's and in TeleoR 1.0's spelling; when both are
                 given, both must give the expected rounds
``== tasks``     one start call per line, ``NAME=CALL`` for several tasks
``== script``    the percept script (docs/percepts.md)
``== until``     (optional) run timers up to this time after the script
``== expect``    the rounds, one line per trace event as ``teleor trace`` prints it
                 (round, arbiter, hook, note, warning lines; percept lines left out),
                 spaces not significant; a line ``...`` skips any number of lines
``== check``     (instead of tasks/script/expect) the diagnostics ``teleor check --no-z3``
                 gives, one ``LINE:COL severity code`` per line

Every case runs with step 7 on and off: the two must give the same rounds (step 7 never
changes behaviour), and the run-time monitor is on.
"""

from __future__ import annotations

import json
import textwrap
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from teleor.check import check_program
from teleor.facts import term_of
from teleor.lang.parser import parse_query, parse_text
from teleor.runtime.evaluator import Program
from teleor.runtime.replay import AgentReplay, Replay, read_script
from teleor.runtime.trace import ListSink, text_line

HERE = Path(__file__).with_name("cases")


@dataclass
class Case:
    name: str
    sections: dict[str, str] = field(default_factory=dict)

    @property
    def programs(self) -> dict[str, str]:
        return {k: v for k, v in self.sections.items() if k in ("paper", "teleor1")}


def load(path: Path) -> Case:
    case = Case(path.stem)
    current = None
    lines: list[str] = []
    for raw in path.read_text().splitlines():
        if raw.startswith("== "):
            if current is not None:
                case.sections[current] = "\n".join(lines).strip("\n") + "\n"
            current, lines = raw[3:].strip(), []
        else:
            lines.append(raw)
    if current is not None:
        case.sections[current] = "\n".join(lines).strip("\n") + "\n"
    return case


CASES = [load(p) for p in sorted(HERE.glob("*.case"))]


def norm(line: str) -> str:
    return " ".join(line.split())


def run(case: Case, source: str, dialect: str, tmp: Path, step7: bool) -> list[str]:
    suffix = ".qlg" if dialect == "teleor1" else ".tr"
    result = parse_text(textwrap.dedent(source), f"case{suffix}")
    assert result.ok, [d.message for d in result.diagnostics]
    program = Program(result.program)
    script = tmp / "script.jsonl"
    script.write_text(case.sections["script"])
    lines = read_script(str(script), program)
    tasks = []
    for i, text in enumerate(case.sections["tasks"].split("\n")):
        if not text.strip():
            continue
        name, _, call = text.partition("=") if "=" in text.split("(")[0] else ("", "", text)
        term = term_of(parse_query(call.strip()), program.db)  # type: ignore[arg-type]
        tasks.append((name.strip() or f"task{i + 1}", term))
    sink = ListSink()
    until = float(case.sections["until"]) if "until" in case.sections else None
    if len(tasks) == 1 and not program.atomic:
        single = Replay(program, tasks[0][1], sink, step7=step7)
        for line in lines:
            single.feed(line)
        single.finish(until)
    else:
        multi = AgentReplay(program, tasks, sink, step7=step7, monitor=True)
        for line in lines:
            multi.feed(line)
        multi.finish(until)
    return [norm(text_line(e)) for e in sink.events if e["event"] not in ("percepts", "store")]


def matches(got: list[str], expected: list[str]) -> bool:
    """Expected lines in order; ``...`` stands for any number of lines."""
    if not expected:
        return not got
    if expected[0] == "...":
        return any(matches(got[i:], expected[1:]) for i in range(len(got) + 1))
    return bool(got) and got[0] == expected[0] and matches(got[1:], expected[1:])


def test_there_is_a_case_for_every_point_and_rule_form() -> None:
    names = {c.name for c in CASES}
    points = {n.split("-")[0] for n in names if n.startswith("p")}
    assert points >= {f"p{i:02d}" for i in range(1, 14) if i != 12}, sorted(points)
    forms = {n for n in names if n.startswith("form-")}
    assert len(forms) >= 10, sorted(forms)
    assert all("cite" in c.sections for c in CASES)
    both = [c.name for c in CASES if len(c.programs) == 2]
    assert len(both) >= 8, both


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_case(case: Case, tmp_path: Path) -> None:
    assert case.programs, "a case needs a program"
    if "check" in case.sections:
        for dialect, source in case.programs.items():
            result = parse_text(textwrap.dedent(source), "case.tr")
            assert result.ok, [d.message for d in result.diagnostics]
            checked = check_program(result.program, "case.tr", z3=False)
            got = [f"{d.span.line + 1}:{d.span.column + 1} {d.severity.value} {d.code.code}"
                   for d in checked.diagnostics]
            want = [norm(x) for x in case.sections["check"].splitlines() if x.strip()]
            assert got == want, (dialect, [d.message for d in checked.diagnostics])
        return
    expected = [norm(x) for x in case.sections["expect"].splitlines() if x.strip()]
    for dialect, source in case.programs.items():
        for step7 in (True, False):
            got = run(case, source, dialect, tmp_path, step7)
            assert matches(got, expected), (
                f"{dialect}, step 7 {'on' if step7 else 'off'}:\n" + "\n".join(got))


def test_cases_are_well_formed() -> None:
    """Every case has its sections, and every program of a run case passes
    ``teleor check`` without errors (the cases are programs a user could write)."""
    for case in CASES:
        if "check" in case.sections:
            continue
        for dialect, source in case.programs.items():
            result = parse_text(textwrap.dedent(source), "case.tr")
            assert result.ok, (case.name, dialect)
            errors = check_program(result.program, "case.tr", z3=False).errors
            assert not errors, (case.name, dialect, [d.message for d in errors])
        for key in ("tasks", "script", "expect"):
            assert key in case.sections, (case.name, key)
        for line in case.sections["script"].splitlines():
            if line.strip():
                json.loads(line)
