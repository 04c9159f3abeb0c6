"""teleor check, names: data-driven cases in tests/check/data/*.test."""

from __future__ import annotations

from pathlib import Path

import pytest

from teleor.check.symbols import check_names
from teleor.lang.parser import parse_text
from tests.conftest import EXAMPLES
from tests.lang.test_errors import Case, load_cases

CASES = [c for f in sorted(Path(__file__).with_name("data").glob("*.test")) for c in load_cases(f)]


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_names(case: Case) -> None:
    result = parse_text(case.text, "case.tr")
    assert result.ok, [x.message for x in result.diagnostics]
    got = [(x.span.line + 1, x.span.column + 1, x.code.code, x.message)
           for x in check_names(result.program, "case.tr")]
    assert len(got) == len(case.expected), got
    for (line, col, code, words), (gline, gcol, gcode, gmsg) in zip(case.expected, got):
        assert (gline, gcol, gcode) == (line, col, code), gmsg
        assert words in gmsg


def test_the_examples_check_clean() -> None:
    for path in EXAMPLES:
        result = parse_text(path.read_text(), str(path))
        assert check_names(result.program, str(path)) == [], path.name
