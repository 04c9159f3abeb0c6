"""The package's public API: teleor.load and the names DESIGN.md promises."""

from __future__ import annotations

from pathlib import Path

import pytest

import teleor
from teleor.diagnostics import DiagnosticError
from teleor.facts import term_of
from teleor.lang.parser import parse_query
from teleor.runtime.beliefs import Update
from tests.conftest import ROOT


def test_load_runs_a_program_under_the_agent() -> None:
    program = teleor.load(str(ROOT / "examples" / "towers_one_arm.tr"))
    agent = teleor.Agent(program)
    agent.start_task("a", term_of(parse_query("makeTower([2, 1])"), program.db))  # type: ignore[arg-type]
    facts = [term_of(parse_query(f), program.db) for f in ("on(1, table1)", "on(2, table1)")]  # type: ignore[arg-type]
    r = agent.step(0.0, agent.store.apply(Update(percepts=facts, time=0.0, new_percepts=True)))
    assert [c.text() for c in r.rounds["a"].controls] == ["start(pickup(arm1, 2, table1))"]
    assert teleor.SimClock and teleor.WallClock and teleor.RealTimeAgent and teleor.RobotInterface


def test_load_reports_every_error_as_diagnostics(tmp_path: Path) -> None:
    bad = tmp_path / "bad.tr"
    bad.write_text("percept on: (num, num)\nq(X) <= on(X)\np: ()\np() {\n  true ~> fly()\n}\n")
    with pytest.raises(DiagnosticError) as err:
        teleor.load(str(bad))
    assert sorted(d.code.code for d in err.value.diagnostics) == ["arity-mismatch",
                                                                  "undefined-action"]
    with pytest.raises(AttributeError):
        teleor.no_such_thing  # noqa: B018
