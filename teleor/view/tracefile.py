"""A recorded trace read for the browser view: every good event, and each bad line with
its number and what is wrong with it (the rest of the trace is still shown)."""

from __future__ import annotations

import json
from dataclasses import dataclass

from teleor.view.fold import JSON, problem

MAX_SHOWN = 200
"""The characters of a bad line a report quotes."""


@dataclass(frozen=True)
class BadLine:
    line: int          # from 1
    column: int        # from 1
    message: str
    text: str          # the line (at most MAX_SHOWN characters)

    def json(self) -> JSON:
        return {"line": self.line, "column": self.column, "message": self.message,
                "text": self.text}


def read_trace(text: str) -> tuple[list[JSON], list[BadLine]]:
    """The events of a JSON-lines trace, in order, and its bad lines (not JSON, not an
    event, or an event whose fields are not as docs/trace.md gives them).  Blank lines are
    skipped."""
    events: list[JSON] = []
    bad: list[BadLine] = []
    for n, raw in enumerate(text.splitlines(), start=1):
        if not raw.strip():
            continue
        shown = raw if len(raw) <= MAX_SHOWN else raw[:MAX_SHOWN] + "..."
        try:
            ev = json.loads(raw)
        except json.JSONDecodeError as err:
            bad.append(BadLine(n, err.colno, f"not JSON: {err.msg}", shown))
            continue
        why = problem(ev)
        if why is not None:
            bad.append(BadLine(n, 1, why, shown))
            continue
        events.append({str(k): v for k, v in ev.items()})
    return events, bad
