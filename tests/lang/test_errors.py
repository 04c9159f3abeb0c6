"""Data-driven syntax errors: tests/lang/data/*.test (see the header of each file)."""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import pytest

from teleor.diagnostics import render_text
from teleor.lang.parser import parse_text

DATA = Path(__file__).with_name("data")
_INLINE = re.compile(r"%\s*E:(\d+)\s+\[([\w-]+)\]\s*(.*?)\s*$")
_HEADER = re.compile(r"--\s*E\s+(\d+):(\d+)\s+\[([\w-]+)\]\s*(.*?)\s*$")


@dataclass
class Case:
    name: str
    text: str
    expected: list[tuple[int, int, str, str]]


def load_cases(path: Path) -> list[Case]:
    cases: list[Case] = []
    name = None
    lines: list[str] = []
    expected: list[tuple[int, int, str, str]] = []

    def flush() -> None:
        if name is not None:
            cases.append(Case(name, "\n".join(lines) + "\n", expected))

    for raw in path.read_text().splitlines():
        m = re.match(r"\[case ([\w-]+)\]$", raw)
        if m:
            flush()
            name, lines, expected = m.group(1), [], []
            continue
        if name is None:
            continue
        h = _HEADER.match(raw)
        if h and not lines:
            expected.append((int(h.group(1)), int(h.group(2)), h.group(3), h.group(4)))
            continue
        lines.append(raw)
        i = _INLINE.search(raw)
        if i:
            expected.append((len(lines), int(i.group(1)), i.group(2), i.group(3)))
    flush()
    while cases and cases[-1].text.strip() == "":
        cases.pop()
    return cases


CASES = [c for f in sorted(DATA.glob("*.test")) for c in load_cases(f)]


def test_the_corpus_is_large_enough() -> None:
    assert len(CASES) >= 40


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_syntax_error(case: Case) -> None:
    result = parse_text(case.text, "case.tr")
    got = [(x.span.line + 1, x.span.column + 1, x.code.code, x.message)
           for x in result.diagnostics]
    assert case.expected, f"case {case.name} states no expected diagnostic"
    assert len(got) == len(case.expected), got
    for (line, col, code, words), (gline, gcol, gcode, gmsg) in zip(case.expected, got):
        assert (gline, gcol, gcode) == (line, col, code), gmsg
        assert words in gmsg
    # every diagnostic renders as file:line:col: error: message  [code] + source + caret
    for diag in result.diagnostics:
        text = render_text(diag, case.text)
        head, *rest = text.splitlines()
        assert head.startswith(f"case.tr:{diag.span.line + 1}:{diag.span.column + 1}: error: ")
        assert head.endswith(f"  [{diag.code.code}]")
        assert rest and "^" in rest[1]
