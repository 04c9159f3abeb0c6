"""teleor check: data-driven cases in tests/check/data/*.test, one file per pass (the
file's name says which), each case a program with the expected diagnostics as comments
on the lines they point at (format: tests/lang/data)."""

from __future__ import annotations

from pathlib import Path
from typing import Callable

import pytest

from teleor.check import check_program
from teleor.check.analysis import analyse
from teleor.check.messages import check_messages
from teleor.check.modes import check_modes
from teleor.check.resources import check_resources
from teleor.check.symbols import check_names, check_unused
from teleor.check.types import check_types
from teleor.diagnostics import Diagnostic
from teleor.lang import ast as A
from teleor.lang.parser import parse_text
from tests.conftest import EXAMPLES
from tests.lang.test_errors import Case, load_cases

PASSES: dict[str, Callable[[A.Program, str], list[Diagnostic]]] = {
    "names": check_names,
    "unused": check_unused,
    "types": check_types,
    "modes": check_modes,
    "resources": check_resources,
    "messages": check_messages,
    "guards": lambda prog, file: analyse(prog, file).diagnostics,
}
CASES = [(f.stem, c) for f in sorted(Path(__file__).with_name("data").glob("*.test"))
         for c in load_cases(f)]


def test_every_pass_has_cases_and_there_are_thirty() -> None:
    assert {stem for stem, _ in CASES} == set(PASSES)
    assert len(CASES) >= 30


@pytest.mark.parametrize("stem, case", CASES, ids=[f"{s}:{c.name}" for s, c in CASES])
def test_case(stem: str, case: Case) -> None:
    result = parse_text(case.text, "case.tr")
    assert result.ok, [x.message for x in result.diagnostics]
    diags = sorted(PASSES[stem](result.program, "case.tr"),
                   key=lambda x: (x.span.line, x.span.column))
    got = [(x.span.line + 1, x.span.column + 1, x.code.code, x.message) for x in diags]
    assert len(got) == len(case.expected), got
    for (line, col, code, words), (gline, gcol, gcode, gmsg) in zip(case.expected, got):
        assert (gline, gcol, gcode) == (line, col, code), gmsg
        assert words in gmsg, gmsg


def test_the_examples_check_with_no_errors_and_no_warnings() -> None:
    for path in EXAMPLES:
        result = parse_text(path.read_text(), str(path))
        checked = check_program(result.program, str(path))
        assert [x.message for x in checked.diagnostics] == [], path.name
        # every procedure of every example is analysed (none skipped)
        assert checked.guards is not None and not checked.guards.skipped, \
            (path.name, checked.guards.skipped if checked.guards else None)


def test_the_tower_examples_declare_world_constraints_and_need_them() -> None:
    """Without their side files the tower programs get warnings about states the world
    cannot be in (a block on itself, blocks stacked in a cycle)."""
    for name in ("towers_two_arm.tr", "towers_two_arm.qlg", "towers_one_arm.tr",
                 "towers_one_arm.qlg"):
        path = next(p for p in EXAMPLES if p.name == name)
        result = parse_text(path.read_text(), str(path))
        checked = check_program(result.program, str(path), z3=False)
        assert checked.world is not None and checked.world.constraints, name
        assert checked.world.ok, [x.message for x in checked.world.diagnostics]
        if name in ("towers_two_arm.tr", "towers_one_arm.qlg"):
            bare = analyse(result.program, name)
            assert "not-universal" in {x.code.code for x in bare.diagnostics}, name


def test_the_papers_make_tower_regresses_and_always_has_a_rule() -> None:
    for name in ("towers_two_arm.tr", "towers_one_arm.tr"):
        path = next(p for p in EXAMPLES if p.name == name)
        result = parse_text(path.read_text(), str(path))
        report = analyse(result.program, name)
        assert any(a.startswith("makeTower/") for a in report.analysed)
        lines = {x.span.line for x in report.diagnostics}
        tower = next(it for it in result.program.items if isinstance(it, A.Procedure)
                     and it.head.name == "makeTower")
        assert not lines & set(range(tower.span.line, tower.span.end_line + 1))
