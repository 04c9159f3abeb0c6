"""The teleor command line: output lines, exit codes, formats."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from teleor import cli
from teleor.lang import parser
from tests.conftest import EXAMPLES, ROOT


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = cli.main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_parse_prints_one_line_per_file(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "parse", *map(str, EXAMPLES))
    assert code == 0
    lines = out.splitlines()
    assert len(lines) == len(EXAMPLES)
    assert any(line.endswith("towers_two_arm.tr  ok  37 items") for line in lines)


def test_parse_reports_errors_and_exits_1(tmp_path: Path,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.tr"
    bad.write_text("p {\n  q(X) r(X)\n}\n")
    good = tmp_path / "good.tr"
    good.write_text("p.\n")
    code, out, _ = run(capsys, "parse", str(bad), str(good))
    assert code == 1
    assert f"{bad}:2:8: error: expected `~>` after the guard; found `r`  [missing-arrow]" in out
    assert "      q(X) r(X)\n           ^" in out
    assert out.rstrip().endswith(f"{good}  ok  1 item")


def test_parse_json(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.tr"
    bad.write_text("foo(a b)\n")
    code, out, _ = run(capsys, "parse", "--format", "json", str(bad))
    assert code == 1
    report = json.loads(out)
    assert report[0]["ok"] is False
    assert report[0]["diagnostics"][0]["code"] == "syntax"
    assert (report[0]["diagnostics"][0]["line"], report[0]["diagnostics"][0]["column"]) == (1, 7)


def test_usage_errors_exit_2(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        cli.main(["parse"])
    assert exc.value.code == 2
    with pytest.raises(SystemExit) as exc:
        cli.main(["frobnicate"])
    assert exc.value.code == 2


def test_fmt_prints_canonical_text_in_either_dialect(capsys: pytest.CaptureFixture[str]) -> None:
    src = ROOT / "examples" / "towers_one_arm.tr"
    code, paper, _ = run(capsys, "fmt", str(src))
    assert code == 0 and "task_atomic moveTo: (arm, block, loc)" in paper
    code, teleor1, _ = run(capsys, "fmt", "--dialect", "teleor1", str(src))
    assert code == 0 and "tel_atomic moveTo(arm, block, loc)" in teleor1
    assert "or_while holding(arm1, Top)" in teleor1
    assert parser.parse(paper) == parser.parse(teleor1) == parser.parse_file(str(src)).program
    # comments survive formatting
    assert "% Nilsson's one-arm tower builder" in teleor1


def test_fmt_default_dialect_follows_the_file(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "fmt", str(ROOT / "examples" / "towers_one_arm.qlg"))
    assert code == 0 and "tel_start makeTower(list(block))" in out


def test_fmt_check_and_in_place(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "p.tr"
    f.write_text("p(X)<=q(X)&r(X).\n% kept\n")
    code, out, _ = run(capsys, "fmt", "--check", str(f))
    assert code == 1 and "would be reformatted" in out
    code, _, _ = run(capsys, "fmt", "-i", str(f))
    assert code == 0
    assert f.read_text() == "p(X) <= q(X) & r(X)\n% kept\n"
    code, _, _ = run(capsys, "fmt", "--check", str(f))
    assert code == 0


def test_fmt_refuses_a_file_with_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "p.tr"
    f.write_text("p <= &\n")
    code, out, err = run(capsys, "fmt", "-i", str(f))
    assert code == 1 and out == "" and "not formatted" in err
    assert f.read_text() == "p <= &\n"


def test_console_script_and_module_entry_points() -> None:
    proc = subprocess.run([sys.executable, "-m", "teleor", "parse",
                           str(ROOT / "examples" / "bottle.tr")], capture_output=True, text=True)
    assert proc.returncode == 0 and "ok  19 items" in proc.stdout


def test_check_reports_names_and_exit_codes(tmp_path: Path,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.tr"
    bad.write_text("percept on: (num, num)\nq(X) <= on(X)\nr(X, Y) <= on(X, _)\n")
    code, out, _ = run(capsys, "check", str(bad))
    assert code == 1
    assert f"{bad}:2:9: error: `on` takes 2 arguments, not 1  [arity-mismatch]" in out
    assert "[singleton-variable]" in out and "failed  1 error, 1 warning  (" in out
    warn = tmp_path / "warn.tr"
    warn.write_text("percept on: (num, num)\nr(X, Y) <= on(X, _)\n")
    assert run(capsys, "check", str(warn))[0] == 0
    assert run(capsys, "check", "--strict", str(warn))[0] == 1
    code, out, _ = run(capsys, "check", "--format", "json", str(warn))
    assert sorted(d["code"] for d in json.loads(out)[0]["diagnostics"]) == [
        "singleton-variable", "unused-definition"]
    code, out, _ = run(capsys, "check", "--no-z3", *map(str, EXAMPLES))
    assert code == 0 and out.count("ok  0 errors, 0 warnings") == len(EXAMPLES)
