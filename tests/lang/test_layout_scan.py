"""The layout pass (teleor/lang/layout.py) cuts text into the same items, comments and
lexical errors as the scan it replaced (``layout_reference.py``), which visited every word
and newline: over every program in the repository, over generated fragments of the
characters the layout cares about, and on the cases where the two differ on purpose."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from hypothesis import given, settings
from hypothesis import strategies as st

from teleor.lang import layout
from teleor.lang.parser import parse_text
from tests.lang import layout_reference as reference

ROOT = Path(__file__).resolve().parents[2]
PROGRAMS = sorted(p for ext in ("tr", "qlg", "case", "test")
                  for p in ROOT.glob(f"**/*.{ext}") if ".venv" not in p.parts)

FRAGMENTS = ["a", "b", "X", " ", "  ", "\t", "\n", "\n", "\n  ", "\r", "\f", "\v", "é", "(",
             ")", "[", "]", "{", "}", ".", "..", ". ", ".\n", "%", "% c\n", "/*", "*/", "/",
             "*", '"', "'", "\\", ">>>", "<<<", "  <<< m\n", "x.y", "1.", "p(X) {", "}\n",
             "~>", "<=", "&", ",", '"s"', "'q'"]


def _shape(lay: layout.Layout) -> Any:
    return ([(i.start, i.end, i.line, i.column, i.unclosed, i.last, i.failed)
             for i in lay.items], lay.comments, lay.diagnostics)


def _newline_in_quotes(text: str) -> bool:
    """The reference's known fault (see layout_reference.py): a quoted token that spans
    a line."""
    return any("\n" in m[0] for m in reference._SCAN.finditer(text)
               if m.lastgroup in ("str", "stru", "qa", "qau"))


def test_programs_in_the_repository() -> None:
    assert len(PROGRAMS) >= 60
    for path in PROGRAMS:
        text = path.read_text(encoding="utf-8", errors="replace")
        assert _shape(layout.split_items(text)) == _shape(reference.split_items(text)), path


@settings(max_examples=3000, deadline=None)
@given(st.lists(st.sampled_from(FRAGMENTS), max_size=40).map("".join))
def test_generated_fragments(text: str) -> None:
    if _newline_in_quotes(text):
        return
    assert _shape(layout.split_items(text)) == _shape(reference.split_items(text))


def test_some_layouts_by_hand() -> None:
    """A word after a full stop starts an item; a word in column 0 inside braces does not;
    a marker line is a comment; an item's last character skips trailing comments."""
    src = "a. b\np {\nq ~> r\n}\n  >>> m\nc % x\n  d\n"
    lay = layout.split_items(src)
    assert [src[i.start:i.end] for i in lay.items] == ["a", "b\n", "p {\nq ~> r\n}\n  >>> m\n",
                                                       "c % x\n  d\n"]
    assert [(i.line, i.column) for i in lay.items] == [(0, 0), (0, 3), (1, 0), (5, 0)]
    assert [c.text for c in lay.comments] == [">>> m", "% x"]
    assert [c.own_line for c in lay.comments] == [True, False]
    assert lay.items[-1].last is not None and lay.items[-1].last.line == 6


def test_a_quoted_newline_does_not_shift_later_lines() -> None:
    """Where the reference miscounted: after a string with a backslash before a newline,
    the next items keep their real lines (the string itself is refused by the lexer)."""
    text = 'p("a\\\nb").\nq(1.\nr.\n'
    lay = layout.split_items(text)
    assert [(i.line, i.column) for i in lay.items] == [(0, 0), (2, 0), (3, 0)]
    spans = [(x.span.line, x.span.column) for x in parse_text(text).diagnostics]
    assert (2, 3) in spans  # `q(1.`: the missing `)` is reported on line 3, column 4
