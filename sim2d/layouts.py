"""Reading a layout file (``teleor run --layout``) for any world: the file's text and its
JSON value, or a ``bad-layout`` diagnostic that points at what is wrong.

The world's own loader (``sim2d.scenarios`` for the arm worlds, ``sim2d.bottles``) then
checks the value and frames its complaints with :func:`layout_error` and :func:`span_of`.
"""

from __future__ import annotations

import json

from teleor import diagnostics as d
from teleor.diagnostics import Diagnostic, DiagnosticError, Span
from teleor.validate import JsonError, loads


def layout_error(path: str, span: Span, msg: str) -> DiagnosticError:
    """A ``bad-layout`` error at ``span`` of file ``path``."""
    return DiagnosticError([Diagnostic.error(d.BAD_LAYOUT, span, msg, path)])


def span_of(text: str, needle: str) -> Span:
    """Where ``needle`` first stands in ``text`` (the file's start if nowhere)."""
    at = text.find(needle)
    if at < 0:
        return Span(0, 0, 0, 1)
    line = text.count("\n", 0, at)
    col = at - (text.rfind("\n", 0, at) + 1)
    return Span(line, col, line, col + len(needle))


def read_layout(path: str) -> tuple[str, object]:
    """The text of layout file ``path`` and its JSON value, read with the validating
    reader (no NaN/Infinity, no repeated keys, no runaway nesting); a DiagnosticError
    (``bad-layout``) if it cannot be read or is not plain JSON.  A repeated key is pointed
    at where it stands the second time."""
    try:
        text = open(path, encoding="utf-8").read()
    except (OSError, UnicodeDecodeError) as err:
        raise layout_error(path, Span(0, 0, 0, 1), f"cannot read `{path}`: {err}") from None
    try:
        return text, loads(text)
    except JsonError as err:
        if err.key is not None:
            needle = json.dumps(err.key)
            first = text.find(needle)
            second = text.find(needle, first + 1)
            span = span_of(text, needle) if second < 0 else span_of(
                text[:second].replace(needle, " " * len(needle)) + text[second:], needle)
            raise layout_error(path, span, err.message) from None
        raise layout_error(path, Span.point(err.line - 1, err.column - 1),
                           f"not JSON: {err.message}") from None
