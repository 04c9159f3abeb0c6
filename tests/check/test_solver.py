"""One Z3 context for the whole check: ``--no-z3`` makes no solver at all, and
``--z3-timeout`` is the time limit of every solver and optimiser the check makes."""

from __future__ import annotations

from typing import Any

import pytest
import z3

from teleor.check import check_program
from teleor.check.solver import Z3, Z3Off
from teleor.lang.parser import parse
from tests.conftest import ROOT

# the resources pass has to ask Z3 whether the guard `T = t1` makes `Tab` a parameter
GUARD_EQUAL = """
arm ::= arm1 | arm2
table ::= t1 | t2
block ::= 1..3
percept on: (block, table)
resource arm | table
durative pickup: (arm, block, table)
task_start go: (arm, table)
go(A, T) {
  on(1, T) ~> ()
  true ~> move(A, 1, T)
}
task_atomic move
move: (arm, block, table)
move(A, B, T) {
  on(B, T) ~> ()
  on(B, Tab) & not on(B, t2) & T = t1 ~> pickup(A, B, Tab)
  true ~> ()
}
"""

TOWERS = (ROOT / "examples" / "towers_two_arm.tr").read_text()


def _refuse(*args: Any, **kwargs: Any) -> Any:
    raise AssertionError("a Z3 solver was made although the check runs without Z3")


@pytest.mark.parametrize("text", [GUARD_EQUAL, TOWERS])
def test_without_z3_no_solver_is_made(monkeypatch: pytest.MonkeyPatch, text: str) -> None:
    prog = parse(text, "p.tr")
    monkeypatch.setattr(z3, "Solver", _refuse)
    monkeypatch.setattr(z3, "Optimize", _refuse)
    monkeypatch.setattr(z3, "SolverFor", _refuse)
    out = check_program(prog, "p.tr", z3=False)
    assert out.guards is None and out.z3_skipped == "--no-z3"


def test_without_z3_an_equality_only_z3_can_prove_is_reported() -> None:
    prog = parse(GUARD_EQUAL, "p.tr")
    with_z3 = check_program(prog, "p.tr", z3=True)
    assert not [x for x in with_z3.diagnostics if x.code.code == "resource-escape"]
    without = check_program(prog, "p.tr", z3=False)
    escapes = [x for x in without.diagnostics if x.code.code == "resource-escape"]
    assert len(escapes) == 1 and "`Tab`, argument 3 of robot action" in escapes[0].message


def test_the_context_that_is_off_refuses_a_solver() -> None:
    with pytest.raises(Z3Off):
        Z3(enabled=False).solver()
    with pytest.raises(Z3Off):
        Z3(enabled=False).optimize()


class _Recorder:
    """Stands in for z3.Solver / z3.Optimize, recording the timeout each one is given."""

    def __init__(self, real: Any, seen: list[tuple[str, int | None]], kind: str) -> None:
        self.real = real
        self.seen = seen
        self.kind = kind

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        obj = self.real(*args, **kwargs)
        entry = [self.kind, None]
        self.seen.append(entry)  # type: ignore[arg-type]
        real_set = obj.set

        def set_(*a: Any, **kw: Any) -> Any:
            if a and a[0] == "timeout":
                entry[1] = a[1]
            return real_set(*a, **kw)
        obj.set = set_
        return obj


@pytest.mark.parametrize("timeout", [777, 3100])
def test_every_solver_gets_the_timeout(monkeypatch: pytest.MonkeyPatch, timeout: int) -> None:
    seen: list[tuple[str, int | None]] = []
    monkeypatch.setattr(z3, "Solver", _Recorder(z3.Solver, seen, "solver"))
    monkeypatch.setattr(z3, "Optimize", _Recorder(z3.Optimize, seen, "optimize"))
    # a counterexample (an optimiser), a resources question and the guard analysis
    seeded = TOWERS.replace("  true ~> makeTower(Arm, Blks, TowerTab)\n", "")
    for text in (GUARD_EQUAL, seeded):
        check_program(parse(text, "p.tr"), "p.tr", z3=True, timeout_ms=timeout)
    kinds = {k for k, _ in seen}
    assert kinds == {"solver", "optimize"}
    assert all(t == timeout for _, t in seen), seen
