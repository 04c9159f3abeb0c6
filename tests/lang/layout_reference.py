"""The layout pass as it was before it skipped words (teleor/lang/layout.py until
2026-12-23): one match per word, bracket and newline, lines counted as it goes.  Kept as
the reference that ``test_layout_scan.py`` checks the faster scan against.

Its one known fault: a string or quoted atom with a backslash before a newline spans two
lines, and this scan does not count that newline, so every later line number is one short.
The faster scan counts lines from the text itself; the comparison leaves such texts out.
"""

from __future__ import annotations

import re

from teleor import diagnostics as d
from teleor.diagnostics import Diagnostic, Span
from teleor.lang.ast import Comment
from teleor.lang.layout import MAX_DEPTH, ItemText, Layout

_SCAN = re.compile(
    r"""
     (?P<marker>^[ \t]*(?:>>>|<<<)[^\n]*)
    |(?P<lc>%[^\n]*)
    |(?P<bc>/\*.*?\*/)
    |(?P<bcu>/\*)
    |(?P<str>"(?:\\.|[^"\\\n])*")
    |(?P<stru>"(?:\\.|[^"\\\n])*)
    |(?P<qa>'(?:\\.|[^'\\\n])*')
    |(?P<qau>'(?:\\.|[^'\\\n])*)
    |(?P<open>[(\[{])
    |(?P<close>[)\]}])
    |(?P<dots>\.\.)
    |(?P<stop>\.(?=[ \t\r\f\n%]|\Z))
    |(?P<nl>\n)
    |(?P<word>[^\n%/"'()\[\]{}.]+|[/.])
    """,
    re.VERBOSE | re.DOTALL | re.MULTILINE,
)

_CLOSER = {"(": ")", "[": "]", "{": "}"}
_BLANKS = " \t\r\f"  # the blanks a word may start or end with (not newlines)


def split_items(text: str, file: str = "<input>") -> Layout:
    """The layout as round 2 had it until 2026-12-23: a match per word, bracket and newline."""
    items: list[ItemText] = []
    comments: list[Comment] = []
    diags: list[Diagnostic] = []
    line = 0
    line_start = 0  # offset of the current line's first character
    cur: ItemText | None = None
    stack: list[tuple[str, int, int]] = []  # open brackets: (bracket, line, column)
    braces = 0  # how many of them are `{`
    last_code_line = -1  # the last line on which a token (not a comment) was seen

    last_line = last_end = 0  # where the current item's last token ends (made a Span at the end)

    def close_item(end: int) -> None:
        nonlocal cur, stack, braces
        if cur is not None:
            cur.end = end
            cur.unclosed = [(br, Span(ln, c, ln, c + 1)) for br, ln, c in stack]
            cur.last = Span(last_line, last_end - 1, last_line, last_end)
            items.append(cur)
        cur = None
        stack = []
        braces = 0

    for m in _SCAN.finditer(text):
        kind = m.lastgroup
        pos = m.start()
        col = pos - line_start
        if kind == "word":  # the common kinds first
            # a run of ordinary characters and blanks: find the token in it, if any
            word = m[0]
            if word[0] in _BLANKS:
                stripped = word.lstrip(_BLANKS)
                if not stripped:
                    continue
                lead = len(word) - len(stripped)
                pos += lead
                col += lead
                word = stripped
            if word[-1] in _BLANKS:
                word = word.rstrip(_BLANKS)
            width = len(word)
        elif kind == "open" or kind == "close":
            width = 1
        elif kind == "nl":
            line += 1
            line_start = pos + 1
            continue
        elif kind == "marker" or kind == "lc":
            comments.append(Comment(m[0].strip(), line, last_code_line != line))
            continue
        elif kind == "bc":
            body = m[0]
            comments.append(Comment(body, line, last_code_line != line))
            nls = body.count("\n")
            if nls:
                line += nls
                line_start = pos + body.rfind("\n") + 1
            continue
        elif kind == "bcu":
            diags.append(Diagnostic.error(d.UNTERMINATED_COMMENT, Span(line, col, line, col + 2),
                                          "unterminated comment: `/*` is never closed by `*/`", file))
            if cur is not None:
                cur.failed = True
            close_item(pos)
            break
        else:
            width = len(m[0])
        # A token: does it start a new item?
        at_col0 = col == 0
        if cur is None or (at_col0 and not braces):
            if cur is not None:
                close_item(pos)
            cur = ItemText(pos, len(text), line, col)
        last_code_line = line
        last_line = line
        last_end = col + width
        if kind == "stru" or kind == "qau":
            what = "string" if kind == "stru" else "quoted atom"
            quote = '"' if kind == "stru" else "'"
            diags.append(Diagnostic.error(
                d.UNTERMINATED_STRING, Span(line, col, line, col + len(m.group())),
                f"unterminated {what}: `{quote}` opened here is not closed on this line", file))
            cur.failed = True
            continue
        if kind == "open":
            br = m.group()
            stack.append((br, line, col))
            if br == "{":
                braces += 1
            if len(stack) > MAX_DEPTH and not cur.failed:
                diags.append(Diagnostic.error(
                    d.TOO_DEEP, Span(line, col, line, col + 1),
                    f"brackets nested more than {MAX_DEPTH} deep; teleor reads at most "
                    f"{MAX_DEPTH} levels", file))
                cur.failed = True
            continue
        if kind == "close":
            br = m.group()
            if stack and _CLOSER[stack[-1][0]] == br:
                if stack.pop()[0] == "{":
                    braces -= 1
            elif not cur.failed:
                span = Span(line, col, line, col + 1)
                if stack:
                    opener, oline, ocol = stack[-1]
                    ospan = Span(oline, ocol, oline, ocol + 1)
                    msg = (f"`{br}` does not close `{opener}` opened at {ospan}; "
                           f"expected `{_CLOSER[opener]}`")
                else:
                    msg = f"`{br}` has no matching opening bracket"
                diags.append(Diagnostic.error(d.UNMATCHED_BRACKET, span, msg, file))
                cur.failed = True
            continue
        if kind == "stop" and not stack:
            close_item(pos)
            continue
    close_item(len(text))
    return Layout(items, comments, diags)
