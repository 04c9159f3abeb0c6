"""teleor query: answers, exit codes and diagnostics."""

from __future__ import annotations

from pathlib import Path

import pytest

from teleor import cli
from tests.conftest import ROOT

TWO_ARM = str(ROOT / "examples" / "towers_two_arm.tr")


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = cli.main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture()
def world(tmp_path: Path) -> str:
    f = tmp_path / "world.facts"
    f.write_text("% blocks 3, 2, 1 stacked on table1; 6 on table2; 5 on shared\n"
                 "on(3, table1)\non(2, 3)\non(1, 2)\non(6, table2)\non(5, shared)\n")
    return str(f)


def test_tower_query_on_the_two_arm_program(world: str, capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run(capsys, "query", TWO_ARM, "tower(L, table1)", "--facts", world)
    assert (code, out, err) == (0, "L = [1, 2, 3]\n", "")
    code, out, _ = run(capsys, "query", TWO_ARM, "tower(L, T)", "--facts", world, "--all")
    # Prolog order: tower/2 tries clear(Blk) first, which enumerates blocks 1..10
    assert out.splitlines() == ["L = [1, 2, 3], T = table1", "L = [5], T = shared",
                                "L = [6], T = table2"]
    code, out, _ = run(capsys, "query", TWO_ARM, "can_reach_block(Arm, 5, T)", "--facts", world,
                       "--limit", "5")
    assert out.splitlines() == ["Arm = arm1, T = shared", "Arm = arm2, T = shared"]


def test_true_false_and_exit_codes(world: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert run(capsys, "query", TWO_ARM, "clear(1)", "--facts", world)[:2] == (0, "true\n")
    assert run(capsys, "query", TWO_ARM, "clear(2)", "--facts", world)[:2] == (1, "false\n")


def test_errors_are_diagnostics_with_positions(world: str, tmp_path: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run(capsys, "query", TWO_ARM, "X = 1 / 0")
    assert code == 2 and "<query>:1:5: error: division by zero: `1 / 0`  [eval-error]" in err
    code, _, err = run(capsys, "query", TWO_ARM, "tower(L, ")
    assert code == 2 and "[unclosed-bracket]" in err
    code, out, err = run(capsys, "query", TWO_ARM, "towr(L)")
    assert code == 1 and "[unknown-relation]" in err and out == "false\n"
    bad = tmp_path / "bad.facts"
    bad.write_text("on(3, table9)\non(X, 1)\n")
    code, _, err = run(capsys, "query", TWO_ARM, "on(A, B)", "--facts", str(bad))
    assert code == 2 and "[bad-fact]" in err and "[rejected-fact]" in err
    broken = tmp_path / "broken.tr"
    broken.write_text("p <= &\n")
    code, _, err = run(capsys, "query", str(broken), "p")
    assert code == 2 and "[syntax]" in err
