"""The layout rule: cut program text into items before the grammar sees it.

A program item starts in column 0; continuation lines are indented; a full stop at the end
of an item is optional.  Inside ``{ ... }`` nothing starts an item, so procedure rules may
begin in any column.  This pass also keeps every comment (and ``>>>``/``<<<`` marker line)
so that ``teleor fmt`` loses nothing, and it finds the lexical faults that a user should
hear about in their own words: unterminated strings and comments, brackets that are never
closed or never opened, and nesting too deep to be a real program.

It is one regular-expression sweep over the text that stops only at brackets, quotes,
comments, full stops and words at the start of a line, so a 50 MB file is cut in seconds.
"""

from __future__ import annotations

import re
from bisect import bisect_right
from dataclasses import dataclass, field

from teleor import diagnostics as d
from teleor.diagnostics import Diagnostic, Span
from teleor.lang.ast import Comment

MAX_DEPTH = 100
"""Brackets nested deeper than this are reported as ``too-deep`` (no real program comes near)."""

_WORD_START = r"""(?:[^ \t\r\f\n%/"'()\[\]{}.]|/(?!\*)|\.(?!\.|[ \t\r\f\n%]|\Z))"""
_MARKER = r"[ \t]*(?:>>>|<<<)[^\n]*"
_SCAN = re.compile(
    rf"""
     \A(?P<marker0>{_MARKER})
    |\A(?P<w00>)(?={_WORD_START})
    |(?:[^\n%/"'()\[\]{{}}.]++|/(?!\*)|\.(?!\.|[ \t\r\f\n%]|\Z)
        |\n(?!{_WORD_START}|[ \t]*(?:>>>|<<<)))*+
     (?:(?P<open>[(\[{{])
        |(?P<close>[)\]}}])
        |\n(?P<marker>{_MARKER})
        |\n(?P<w0>)(?={_WORD_START})
        |(?P<lc>%[^\n]*)
        |(?P<bc>/\*.*?\*/)
        |(?P<bcu>/\*)
        |(?P<str>"(?:\\.|[^"\\\n])*")
        |(?P<stru>"(?:\\.|[^"\\\n])*)
        |(?P<qa>'(?:\\.|[^'\\\n])*')
        |(?P<qau>'(?:\\.|[^'\\\n])*)
        |(?P<dots>\.\.)
        |(?P<stop>\.(?=[ \t\r\f\n%]|\Z))
        |(?P<eof>\Z))
    """,
    re.VERBOSE | re.DOTALL,
)
"""What the layout must see, each after the run of word characters before it (skipped in
one possessive match).  A word is a run of ordinary characters, blanks and newlines between
two of these, looked at only where it matters (a word that starts an item after a full
stop, an item's last character, code before a comment); a word at the start of a line is
seen (``w0``, zero width) because it may start an item."""

_NEWLINE = re.compile("\n")
_KIND = {"marker0": "marker", "w00": "w0"}  # the text's first line: the same kinds

_CLOSER = {"(": ")", "[": "]", "{": "}"}
_SPACE = " \t\r\f\n"  # what is not a word's character, between two scanned things


@dataclass(slots=True)
class ItemText:
    """One program item: ``text[start:end]``, starting at (0-based) ``line``, ``column``."""

    start: int
    end: int
    line: int
    column: int
    unclosed: list[tuple[str, Span]] = field(default_factory=list)
    last: Span | None = None  # the item's last character that is not a comment
    failed: bool = False  # a lexical error was already reported for this item


@dataclass(slots=True)
class Layout:
    items: list[ItemText]
    comments: list[Comment]
    diagnostics: list[Diagnostic]


def split_items(text: str, file: str = "<input>") -> Layout:
    """Cut ``text`` into program items, collecting comments and lexical errors.

    Positions are kept as offsets and turned into lines and columns only where a span or
    an item's start needs them (a table of line starts, searched by bisection), so the
    scan visits brackets, quotes, comments, full stops and line-starting words, not every
    word and newline."""
    starts = [0]
    starts += [m.end() for m in _NEWLINE.finditer(text)]

    def where(off: int) -> tuple[int, int]:
        ln = bisect_right(starts, off) - 1
        return ln, off - starts[ln]

    def point(off: int) -> Span:
        ln, c = where(off)
        return Span(ln, c, ln, c + 1)

    items: list[ItemText] = []
    comments: list[Comment] = []
    diags: list[Diagnostic] = []
    cur: ItemText | None = None
    stack: list[tuple[str, int]] = []  # open brackets: (bracket, offset)
    braces = 0  # how many of them are `{`
    last = -1  # offset of the last character of the last token (not a comment) seen
    seen = 0  # where the last scanned thing ends: a word may follow it

    def word_before(pos: int) -> int:
        """Offset of the last character of a word between ``seen`` and ``pos`` (-1: none)."""
        gap = text[seen:pos].rstrip(_SPACE)
        return seen + len(gap) - 1 if gap else -1

    def start_item(pos: int) -> None:
        """A token at ``pos`` starts an item: close the open one there."""
        nonlocal cur
        if cur is not None:
            close_item(pos)
        ln, c = where(pos)
        cur = ItemText(pos, len(text), ln, c)

    def close_item(end: int) -> None:
        nonlocal cur, stack, braces, last
        if cur is not None:
            w = word_before(end)
            if w > last:
                last = w
            cur.end = end
            cur.unclosed = [(br, point(off)) for br, off in stack]
            cur.last = point(last)
            items.append(cur)
        cur = None
        stack = []
        braces = 0

    def word_starts_item(pos: int) -> None:
        """With no item open, a word before ``pos`` (after a full stop) starts one."""
        gap = text[seen:pos]
        lead = len(gap) - len(gap.lstrip(_SPACE))
        if lead < len(gap):
            start_item(seen + lead)

    bad_comment = False
    for m in _SCAN.finditer(text):
        group: str = m.lastgroup  # type: ignore[assignment]
        pos = m.start(group)
        kind = _KIND.get(group, group)
        if kind == "eof":
            break
        if cur is None and pos > seen:
            word_starts_item(pos)
        if kind == "open":  # the common kinds first
            if cur is None or (not braces and (pos == 0 or text[pos - 1] == "\n")):
                start_item(pos)
            assert cur is not None
            br = text[pos]
            stack.append((br, pos))
            if br == "{":
                braces += 1
            last = pos
            seen = pos + 1
            if len(stack) > MAX_DEPTH and not cur.failed:
                diags.append(Diagnostic.error(
                    d.TOO_DEEP, point(pos),
                    f"brackets nested more than {MAX_DEPTH} deep; teleor reads at most "
                    f"{MAX_DEPTH} levels", file))
                cur.failed = True
            continue
        if kind == "close":
            if cur is None or (not braces and (pos == 0 or text[pos - 1] == "\n")):
                start_item(pos)
            assert cur is not None
            br = text[pos]
            last = pos
            seen = pos + 1
            if stack and _CLOSER[stack[-1][0]] == br:
                if stack.pop()[0] == "{":
                    braces -= 1
            elif not cur.failed:
                span = point(pos)
                if stack:
                    opener, ooff = stack[-1]
                    ospan = point(ooff)
                    msg = (f"`{br}` does not close `{opener}` opened at {ospan}; "
                           f"expected `{_CLOSER[opener]}`")
                else:
                    msg = f"`{br}` has no matching opening bracket"
                diags.append(Diagnostic.error(d.UNMATCHED_BRACKET, span, msg, file))
                cur.failed = True
            continue
        if kind == "w0":  # a word at the start of a line
            if cur is None or not braces:
                start_item(pos)
            seen = pos
            continue
        end = m.end(group)
        if kind == "marker" or kind == "lc" or kind == "bc":
            w = word_before(pos)
            if w > last:
                last = w
            ln = where(pos)[0]
            own = last < 0 or where(last)[0] != ln
            body = m[group]
            comments.append(Comment(body if kind == "bc" else body.strip(), ln, own))
            seen = end
            continue
        if kind == "bcu":
            ln, c = where(pos)
            diags.append(Diagnostic.error(d.UNTERMINATED_COMMENT, Span(ln, c, ln, c + 2),
                                          "unterminated comment: `/*` is never closed by `*/`",
                                          file))
            if cur is not None:
                cur.failed = True
            close_item(pos)
            bad_comment = True
            break
        # a string, a quoted atom, `..` or a full stop: a token
        if cur is None or (not braces and (pos == 0 or text[pos - 1] == "\n")):
            start_item(pos)
        assert cur is not None
        last = end - 1
        seen = end
        if kind == "stru" or kind == "qau":
            what = "string" if kind == "stru" else "quoted atom"
            quote = '"' if kind == "stru" else "'"
            ln, c = where(pos)
            diags.append(Diagnostic.error(
                d.UNTERMINATED_STRING, Span(ln, c, ln, c + end - pos),
                f"unterminated {what}: `{quote}` opened here is not closed on this line", file))
            cur.failed = True
            continue
        if kind == "stop" and not stack:
            close_item(pos)
    if not bad_comment:
        if cur is None and len(text) > seen:
            word_starts_item(len(text))
        close_item(len(text))
    return Layout(items, comments, diags)
