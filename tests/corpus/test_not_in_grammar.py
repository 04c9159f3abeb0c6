"""`~` is not an operator of TeleoR 1.0 (neither its EBNF nor its operator table has one):
a program using it is a syntax error with a readable diagnostic, and docs/coverage.md says
why it is not supported."""

from __future__ import annotations

from pathlib import Path

from teleor.lang import parser

DOC = Path(__file__).resolve().parent.parent.parent / "docs" / "coverage.md"


def test_a_prefix_tilde_is_an_unexpected_character() -> None:
    result = parser.parse_text("rel p(!int)\np(X) <= ~ q(X)\n")
    assert not result.ok
    d = [x for x in result.diagnostics if x.is_error][0]
    assert d.code.code == "unexpected-char" and "`~`" in d.message
    assert (d.span.line, d.span.column) == (1, 8)


def test_the_coverage_table_says_why() -> None:
    row = [ln for ln in DOC.read_text().splitlines() if ln.startswith("| `~` (prefix)")]
    assert len(row) == 1 and "not supported" in row[0] and "operator table" in row[0]
