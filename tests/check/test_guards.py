"""The Z3 guard analysis finds defects seeded into the paper's two-arm program, reports
counterexample states, and says "inconclusive" rather than hang."""

from __future__ import annotations

import json

import pytest

from teleor.check.analysis import analyse
from teleor.cli import main
from teleor.lang.parser import parse_text
from tests.conftest import ROOT

TOWERS = (ROOT / "examples" / "towers_two_arm.tr").read_text()


def codes_at(text: str, proc: str) -> list[tuple[str, str]]:
    result = parse_text(text, "seeded.tr")
    assert result.ok, [d.message for d in result.diagnostics]
    report = analyse(result.program, "seeded.tr")
    lines = text.splitlines()
    # (a callee's counterexample may name its caller: "..., as rule 2 of `p` calls it")
    return [(x.code.code, x.message) for x in report.diagnostics
            if f"`{proc}`" in x.message.split(", as rule ")[0]
            or lines[x.span.line].startswith(proc)]


def test_the_unseeded_make_tower_has_no_guard_warnings() -> None:
    assert codes_at(TOWERS, "makeTower") == []


def test_a_missing_catch_all_rule_is_not_universal() -> None:
    seeded = TOWERS.replace("  true ~> makeTower(Arm, Blks, TowerTab)\n", "")
    found = codes_at(seeded, "makeTower")
    assert [c for c, _ in found] == ["not-universal"]
    assert "no rule of `makeTower` fires for makeTower(" in found[0][1]


def test_a_rule_shadowed_by_an_earlier_one_is_dead() -> None:
    seeded = TOWERS.replace(
        "  Blks = [] ~> moveAcrossToLoc(Arm, Blk, TowerTab, TowerTab)\n",
        "  Blks = [] ~> moveAcrossToLoc(Arm, Blk, TowerTab, TowerTab)\n"
        "  Blks = [] & on(Blk, TowerTab) ~> makeClear(Arm, Blk, TowerTab)\n")
    found = codes_at(seeded, "makeTower")
    assert ("dead-rule", "rule 4 of `makeTower` never fires: wherever its guard holds, an "
            "earlier rule's guard holds too") in found


def test_a_move_to_the_wrong_place_does_not_regress() -> None:
    # rule 4 puts Blk on the table instead of on top of the tower built so far
    seeded = TOWERS.replace("~> moveAcrossToLoc(Arm, Blk, TopBlk, TowerTab)",
                            "~> moveAcrossToLoc(Arm, Blk, TowerTab, TowerTab)")
    found = codes_at(seeded, "makeTower")
    assert [c for c, _ in found] == ["no-regression"]
    assert "when `moveAcrossToLoc(Arm, Blk, TowerTab, TowerTab)` achieves its goal" in found[0][1]


def test_a_query_out_of_time_is_inconclusive_not_a_hang() -> None:
    result = parse_text(TOWERS, "towers.tr")
    report = analyse(result.program, "towers.tr", timeout_ms=1)
    assert any(x.code.code == "inconclusive" and "within 1 ms (inconclusive)" in x.message
               for x in report.diagnostics)


def test_check_cli_no_z3_and_json(capsys: pytest.CaptureFixture[str]) -> None:
    path = str(ROOT / "examples" / "towers_two_arm.tr")
    assert main(["check", path, "--no-z3"]) == 0
    out = capsys.readouterr().out
    assert "guards not analysed (--no-z3)" in out and "0 errors, 0 warnings" in out
    assert main(["check", path, "--format", "json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report[0]["errors"] == 0 and report[0]["warnings"] == 0
    assert sorted(report[0]["guards"]["analysed"]) == [
        "makeClear/3", "makeTower/3", "moveAcrossToLoc/4", "moveToLoc/5"]
    assert report[0]["guards"]["constraints"] == 7
    assert report[0]["constraints"].endswith("towers_two_arm.constraints")
    assert main(["check", path, "--strict"]) == 0      # no warnings, with the constraints
    empty = capsys.readouterr()
    del empty


def test_check_cli_summary_without_constraints(capsys: pytest.CaptureFixture[str],
                                               tmp_path: pytest.TempPathFactory) -> None:
    prog = tmp_path / "towers.tr"                      # type: ignore[operator]
    prog.write_text(TOWERS)
    assert main(["check", str(prog), "--strict"]) == 1      # the warnings count
    out = capsys.readouterr().out
    assert "guards of 4 of 4 procedures analysed with Z3 (" in out
    assert "block over 1..5 of 1..10" in out and "world constraint" not in out
    assert main(["check", str(prog), "--strict", "--constraints",
                 str(ROOT / "examples" / "towers_two_arm.constraints")]) == 0
    assert "7 world constraints assumed" in capsys.readouterr().out


def test_every_procedure_of_the_guard_cases_is_analysed() -> None:
    """No case passes by being skipped: each procedure's guards are encoded."""
    from pathlib import Path

    from tests.lang.test_errors import load_cases
    for case in load_cases(Path(__file__).with_name("data") / "guards.test"):
        result = parse_text(case.text, "case.tr")
        report = analyse(result.program, "case.tr")
        assert report.skipped == {}, (case.name, report.skipped)
        assert report.analysed, case.name


def test_counterexamples_are_the_same_on_every_run(tmp_path: pytest.TempPathFactory) -> None:
    """Different hash seeds (the order Python iterates sets in), same output: the
    smallest distinct values, here a two-block list without a repeated block."""
    import os
    import subprocess
    import sys
    prog = tmp_path / "towers.tr"                      # type: ignore[operator]
    prog.write_text(TOWERS.replace("~> moveAcrossToLoc(Arm, Blk, TopBlk, TowerTab)",
                                   "~> moveAcrossToLoc(Arm, Blk, TowerTab, TowerTab)"))
    (tmp_path / "towers.constraints").write_text(     # type: ignore[operator]
        (ROOT / "examples" / "towers_two_arm.constraints").read_text())
    outs = []
    for seed in ("1", "2", "3"):
        env = dict(os.environ, PYTHONHASHSEED=seed)
        run = subprocess.run([sys.executable, "-m", "teleor.cli", "check", str(prog)],
                             capture_output=True, text=True, env=env, timeout=120)
        outs.append([line for line in run.stdout.splitlines() if "warning:" in line])
    assert outs[0] == outs[1] == outs[2]
    assert any("makeTower(arm1, [1, 2], table1) with on(1, table1), on(2, table1)" in line
               for line in outs[0]), outs[0]


def test_the_summary_never_contradicts_the_warnings(capsys: pytest.CaptureFixture[str],
                                                    tmp_path: pytest.TempPathFactory) -> None:
    """A procedure given up on part-way (here at lists of two, after a state with no rule
    was found at the empty list) has no warnings: it is counted as not analysed, with
    the reason in a user's words."""
    prog = tmp_path / "p.tr"                            # type: ignore[operator]
    prog.write_text("block ::= 1..3\n"
                    "durative wait: (), go: ()\n"
                    "task_start p: ([block])\n"
                    "p(L) {\n"
                    "  L = [_] ~> wait()\n"
                    "  L = [X, Y, .._] & sqrt(X) > Y ~> go()\n"
                    "}\n")
    assert main(["check", str(prog)]) == 0
    out = capsys.readouterr().out
    assert "warning:" not in out and "0 errors, 0 warnings" in out
    assert (f"{prog}: guards of 0 of 1 procedure analysed with Z3 (" in out and
            "1 not analysed: p/1, as its guards use the function sqrt/1" in out), out
    assert main(["check", str(prog), "--format", "json"]) == 0
    report = json.loads(capsys.readouterr().out)[0]
    assert report["warnings"] == 0 and report["guards"]["analysed"] == []
    assert "sqrt/1" in report["guards"]["skipped"]["p/1"]


def test_the_scope_of_a_range_is_stated_and_can_be_set(
        capsys: pytest.CaptureFixture[str]) -> None:
    path = str(ROOT / "examples" / "towers_one_arm.tr")
    assert main(["check", path, "--z3-scope", "3"]) == 0
    out = capsys.readouterr().out
    assert "block over 1..3 of 1..10" in out and "0 errors, 0 warnings" in out
