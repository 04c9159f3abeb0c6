"""World constraints: the side file's diagnostics (data-driven, tests/check/data/world),
the documented examples of their codes, and the analysis assuming them."""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import pytest

from teleor.check import check_program
from teleor.check.world import side_file
from teleor.diagnostics import render_text
from teleor.lang.parser import parse_text

DATA = Path(__file__).with_name("data") / "world"
DOCS = Path(__file__).resolve().parent.parent.parent / "docs"
_INLINE = re.compile(r"%\s*E:(\d+)\s+\[([\w-]+)\]\s*(.*?)\s*$")


@dataclass
class WorldCase:
    name: str
    program: str
    constraints: str
    expected: list[tuple[str, int, int, str, str]]   # part, line, col, code, words


def load(path: Path) -> list[WorldCase]:
    cases: list[WorldCase] = []
    for block in re.split(r"^\[case ", path.read_text(), flags=re.M)[1:]:
        name, _, body = block.partition("]\n")
        prog, _, cons = body.partition("--- constraints\n")
        expected = []
        for part, text in (("program", prog), ("constraints", cons)):
            for n, line in enumerate(text.splitlines(), start=1):
                m = _INLINE.search(line)
                if m:
                    expected.append((part, n, int(m.group(1)), m.group(2), m.group(3)))
        cases.append(WorldCase(name, prog, cons, expected))
    return cases


CASES = [c for f in sorted(DATA.glob("*.test")) for c in load(f)]


def check(tmp: Path, program: str, constraints: str) -> tuple[list[tuple[str, int, int, str,
                                                                        str]], list[str]]:
    prog = tmp / "case.tr"
    prog.write_text(program)
    (tmp / "case.constraints").write_text(constraints)
    result = parse_text(program, str(prog))
    assert result.ok, [x.message for x in result.diagnostics]
    checked = check_program(result.program, str(prog))
    got = []
    shown = []
    for x in checked.diagnostics:
        part = "program" if x.file == str(prog) else "constraints"
        got.append((part, x.span.line + 1, x.span.column + 1, x.code.code, x.message))
        shown.append(render_text(x, program if part == "program" else constraints))
    return got, shown


def test_there_are_enough_cases() -> None:
    assert len(CASES) >= 12


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_world_case(case: WorldCase, tmp_path: Path) -> None:
    got, shown = check(tmp_path, case.program, case.constraints)
    assert len(got) == len(case.expected), got
    for (part, line, col, code, words), g in zip(case.expected, got):
        assert (part, line, col, code) == g[:4], g
        assert words in g[4], g
    for text, g in zip(shown, got):
        # file:line:col: severity: message  [code], the source line and a caret
        head = text.splitlines()[0]
        assert f":{g[1]}:{g[2]}: " in head and head.endswith(f"[{g[3]}]")
        if g[0] == "constraints":
            assert head.startswith(str(tmp_path / "case.constraints"))
            assert "^" in text


DOC_EXAMPLE = re.compile(r"```program\n(.*?)```\s*```constraints\n(.*?)```", re.S)
SECTION = re.compile(r"^### `([\w-]+)`[^\n]*\n(.*?)(?=^### |^## |\Z)", re.M | re.S)


def test_the_documented_constraint_examples_give_their_codes(tmp_path: Path) -> None:
    seen = 0
    for m in SECTION.finditer((DOCS / "diagnostics.md").read_text()):
        for prog, cons in DOC_EXAMPLE.findall(m.group(2)):
            got, _ = check(tmp_path, prog, cons)
            assert m.group(1) in {g[3] for g in got}, (m.group(1), got)
            seen += 1
    assert seen >= 2


def test_the_language_reference_examples_check_as_they_say(tmp_path: Path) -> None:
    text = (DOCS / "constraints.md").read_text()
    examples = DOC_EXAMPLE.findall(text)
    assert examples
    for prog, cons in examples:
        got, _ = check(tmp_path, prog, cons)
        assert got == [], got


def test_the_side_file_is_found_next_to_the_program(tmp_path: Path) -> None:
    prog = tmp_path / "robot.qlg"
    prog.write_text("")
    assert side_file(str(prog)) is None
    (tmp_path / "robot.constraints").write_text("")
    assert side_file(str(prog)) == str(tmp_path / "robot.constraints")
    (tmp_path / "robot.qlg.constraints").write_text("")
    assert side_file(str(prog)) == str(tmp_path / "robot.qlg.constraints")


def test_an_unreadable_constraints_file_is_a_diagnostic(tmp_path: Path) -> None:
    prog = tmp_path / "p.tr"
    prog.write_text("block ::= 1..3\npercept on: (block, block)\n")
    result = parse_text(prog.read_text(), str(prog))
    checked = check_program(result.program, str(prog), constraints=str(tmp_path / "none"))
    assert [x.code.code for x in checked.errors] == ["file-unreadable"]
    assert checked.z3_skipped == "the world constraints have errors"
