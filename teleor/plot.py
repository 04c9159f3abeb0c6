"""``teleor plot TRACE.jsonl -o FILE.png|.svg``: a picture of what the arbiter did.

A JSON-lines trace (docs/trace.md) of ``teleor trace``, ``teleor run`` or ``teleor agent``
becomes a timeline:

* one lane per resource, coloured by the task holding it (empty while free);
* one lane per task: running (the task's colour: inside its task_atomic call, holding its
  resources, or asking for robot actions outside one), waiting (pale, hatched, with its
  place in the wait order), idle (grey: no robot action asked for), failed (red), killed
  (dark grey, crossed); ticks on
  top where the task's fired rules change (another rule, or new bindings, somewhere in
  its call stack);
* an events lane: a tick per percept batch (red if a fact was rejected), and marks for
  disturbances (a dashed line across every lane), safety events, world faults and task
  failures.

A single-task trace has no arbiter events; its task is running while it asks for robot
actions and idle otherwise.  :func:`timeline` reads the events into a :class:`Timeline`
(plain data, what the tests look at) through the browser view's fold
(teleor/view/fold.py), so the page's live timeline and this picture are one reading of the
trace; :func:`draw` renders it with matplotlib.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Sequence

from teleor import palette
from teleor.view.fold import Seg

FORMATS = (".png", ".svg")


@dataclass
class Segment:
    start: float
    end: float
    value: str                  # a resource lane: the holder; a task lane: its status
    label: str = ""             # a waiting task: its place, e.g. "#2"


@dataclass
class Mark:
    time: float
    kind: str                   # percepts, rejected, disturbance, failure, safety, fault
    text: str
    task: str | None = None


@dataclass
class Timeline:
    start: float = 0.0
    end: float = 0.0
    tasks: list[str] = field(default_factory=list)
    calls: dict[str, str] = field(default_factory=dict)
    resources: dict[str, list[Segment]] = field(default_factory=dict)
    lanes: dict[str, list[Segment]] = field(default_factory=dict)
    rule_changes: dict[str, list[float]] = field(default_factory=dict)
    marks: list[Mark] = field(default_factory=list)
    updates: int = 0
    multi_task: bool = False

    def marks_of(self, kind: str) -> list[Mark]:
        return [m for m in self.marks if m.kind == kind]

    def value_at(self, lane: Sequence[Segment], t: float) -> Segment | None:
        for s in lane:
            if s.start <= t < s.end:
                return s
        return None


class TraceError(ValueError):
    """A trace that cannot be drawn; ``line`` is the 0-based line at fault (or None)."""

    def __init__(self, message: str, line: int | None = None, col: int = 0) -> None:
        super().__init__(message)
        self.line = line
        self.col = col


def read_events(text: str) -> list[dict[str, Any]]:
    events = []
    for n, raw in enumerate(text.splitlines()):
        if not raw.strip():
            continue
        try:
            ev = json.loads(raw)
        except json.JSONDecodeError as err:
            raise TraceError(f"not JSON: {err.msg}", n, err.colno - 1) from None
        if not isinstance(ev, dict) or not isinstance(ev.get("event"), str):
            raise TraceError('each line is a trace event: {"event": ..., "time": ...}', n)
        t = ev.get("time")
        if not isinstance(t, (int, float)) or isinstance(t, bool):
            raise TraceError(f"a `{ev['event']}` event without a numeric time", n)
        ev["_line"] = n
        events.append(ev)
    if not events:
        raise TraceError("the trace has no events")
    return events


def timeline(events: Iterable[dict[str, Any]]) -> Timeline:
    """The timeline of a trace's events (in trace order), as the browser view's fold
    builds it (teleor/view/fold.py); TraceError naming the line of an event whose fields
    are not as docs/trace.md gives them."""
    from teleor.view.fold import Fold, problem
    fold = Fold()
    for ev in events:
        why = problem(ev)
        if why is not None:
            line = ev.get("_line") if isinstance(ev, dict) else None
            raise TraceError(why, line if isinstance(line, int) else None)
        fold.apply(ev)
    d = fold.timeline_data()

    def lane(segs: Iterable[Seg]) -> list[Segment]:
        return [Segment(s.t0, s.t1 if s.t1 is not None else d.end, s.value, s.label)
                for s in segs]
    return Timeline(start=d.start, end=d.end, tasks=d.tasks, calls=d.calls,
                    resources={r: lane(v) for r, v in d.resources.items()},
                    lanes={n: lane(v) for n, v in d.lanes.items()}, rule_changes=d.rules,
                    marks=[Mark(t, k, x, n) for t, k, x, n in d.marks], updates=d.updates,
                    multi_task=d.multi)


# ---------------------------------------------------------------------------- drawing

_STATUS = {"idle": palette.hex_colour(palette.IDLE), "failed": palette.hex_colour(palette.FAILED),
           "killed": palette.hex_colour(palette.KILLED)}


def draw(tl: Timeline, out: str, title: str | None = None) -> None:
    """Render ``tl`` to ``out`` (``.png`` or ``.svg``)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch

    colour = {name: palette.unit(c) for name, c in palette.task_colours(tl.tasks).items()}
    rows: list[tuple[str, str]] = [("events", "events")]
    rows += [("resource", r) for r in tl.resources]
    rows += [("task", t) for t in tl.tasks]
    height = 1.4 + 0.42 * len(rows)
    fig, ax = plt.subplots(figsize=(12, height), dpi=100)
    span = max(tl.end - tl.start, 1e-6)
    y_of = {row: len(rows) - 1 - i for i, row in enumerate(rows)}
    min_label = span / 40

    for name, lane in tl.resources.items():
        y = y_of[("resource", name)]
        for s in lane:
            ax.broken_barh([(s.start, s.end - s.start)], (y - 0.35, 0.7),
                           facecolors=colour.get(s.value, palette.unit(palette.FREE)),
                           edgecolor="none")
            if s.end - s.start > min_label:
                ax.text((s.start + s.end) / 2, y, s.value, ha="center", va="center",
                        fontsize=7, color="white", clip_on=True)
    for name in tl.tasks:
        y = y_of[("task", name)]
        c = colour[name]
        for s in tl.lanes.get(name, []):
            w = (s.start, s.end - s.start)
            if s.value == "running":
                ax.broken_barh([w], (y - 0.35, 0.7), facecolors=c, edgecolor="none")
            elif s.value == "waiting":
                ax.broken_barh([w], (y - 0.35, 0.7), facecolors=(*c[:3], 0.25),
                               edgecolor=c, hatch="///", linewidth=0)
                if s.label and s.end - s.start > min_label / 2:
                    ax.text((s.start + s.end) / 2, y, s.label, ha="center", va="center",
                            fontsize=7, clip_on=True)
            elif s.value == "killed":
                ax.broken_barh([w], (y - 0.25, 0.5), facecolors=_STATUS["killed"],
                               edgecolor="none", hatch="xx")
            else:
                ax.broken_barh([w], (y - 0.25, 0.5),
                               facecolors=_STATUS.get(s.value, _STATUS["idle"]), edgecolor="none")
        ticks = tl.rule_changes.get(name, [])
        if ticks:
            ax.vlines(ticks, y + 0.22, y + 0.45, colors="black", linewidth=0.7)
    ye = y_of[("events", "events")]
    alert = palette.hex_colour(palette.ALERT)
    batches = [m.time for m in tl.marks if m.kind == "percepts"]
    if batches:
        ax.vlines(batches, ye - 0.2, ye + 0.2, colors=palette.hex_colour(palette.PERCEPTS),
                  linewidth=0.5)
    bad = [m.time for m in tl.marks if m.kind == "rejected"]
    if bad:
        ax.vlines(bad, ye - 0.3, ye + 0.3, colors=alert, linewidth=1.2)
    for m in tl.marks_of("disturbance"):
        ax.axvline(m.time, color=alert, linestyle="--", linewidth=1)
        ax.text(m.time, len(rows) - 0.45, " " + m.text, fontsize=7, color=alert,
                va="bottom", ha="left", clip_on=False)
    for m in tl.marks:
        if m.kind in ("failure", "safety", "fault"):
            y = y_of.get(("task", m.task), ye) if m.task else ye
            ax.plot([m.time], [y], marker="x" if m.kind != "fault" else "v",
                    color=palette.hex_colour(palette.SAFETY if m.kind != "fault"
                                             else palette.FAULT),
                    markersize=8 if m.kind != "fault" else 5, mew=2, linestyle="none")

    labels = []
    for kind, name in rows:
        if kind == "events":
            labels.append("percepts / events")
        elif kind == "resource":
            labels.append(f"resource {name}")
        else:
            labels.append(f"task {name}")
    ax.set_yticks([y_of[r] for r in rows])
    ax.set_yticklabels(labels, fontsize=8)
    ax.set_ylim(-0.6, len(rows) - 0.3)
    ax.set_xlim(tl.start - span * 0.01, tl.start + span * 1.01)
    ax.set_xlabel("time (s)")
    ax.grid(axis="x", color="#eeeeee")
    ax.set_axisbelow(True)
    if len(tl.resources):
        ax.axhline(y_of[("resource", next(iter(tl.resources)))] + 0.5, color="#bbbbbb",
                   linewidth=0.6)
    if tl.tasks:
        ax.axhline(y_of[("task", tl.tasks[0])] + 0.5, color="#bbbbbb", linewidth=0.6)
    handles = [Patch(facecolor=colour[t], label=t if tl.calls.get(t, t) == t
                     else f"{t}: {tl.calls[t]}") for t in tl.tasks]
    if any(s.value == "waiting" for lane in tl.lanes.values() for s in lane):
        handles.append(Patch(facecolor="#ffffff", edgecolor="#555555", hatch="///",
                             label="waiting (#place in the wait order)"))
    handles.append(Patch(facecolor=_STATUS["idle"], label="idle"))
    if tl.marks_of("failure"):
        handles.append(Patch(facecolor=_STATUS["failed"], label="failed (x)"))
    if tl.marks_of("killed"):
        handles.append(Patch(facecolor=_STATUS["killed"], hatch="xx", label="killed"))
    ax.set_title(title or "what the arbiter did", fontsize=10)
    fig.tight_layout()
    fig.legend(handles=handles, fontsize=7, loc="upper center", bbox_to_anchor=(0.5, 0.0),
               ncol=min(3, len(handles)), frameon=False)
    fig.savefig(out, format=Path(out).suffix[1:].lower(), bbox_inches="tight")
    plt.close(fig)


# ---------------------------------------------------------------------------- the command

def add_arguments(sub: Any) -> None:
    p = sub.add_parser("plot", help="draw a trace as a timeline (resources, tasks, rules)",
                       description="Draw TRACE (JSON lines of `teleor trace --format jsonl`, "
                                   "`teleor run --trace` or `teleor agent`) as a timeline: a "
                                   "lane per resource coloured by the task holding it, a lane "
                                   "per task (running, waiting with its place, idle), ticks "
                                   "where a task's fired rules change, and marks for percept "
                                   "batches, disturbances and failures.  Exit 0 when drawn, "
                                   "2 on bad input.")
    p.add_argument("trace", metavar="TRACE")
    p.add_argument("-o", "--output", required=True, metavar="FILE.png|FILE.svg")
    p.add_argument("--title", help="the picture's title (default: the trace's file name)")
    p.set_defaults(func=cmd_plot)


def cmd_plot(args: argparse.Namespace) -> int:
    from teleor import diagnostics as d
    from teleor.diagnostics import Diagnostic, Span, render_text

    suffix = Path(args.output).suffix.lower()
    if suffix not in FORMATS:
        print(f"teleor plot: error: -o {args.output}: the picture is a .png or an .svg file",
              file=sys.stderr)
        return 2
    try:
        text = open(args.trace, encoding="utf-8").read()
    except (OSError, UnicodeDecodeError) as err:
        diag = Diagnostic.error(d.BAD_TRACE, Span(0, 0, 0, 1), f"cannot read `{args.trace}`: "
                                f"{err}", args.trace)
        print(render_text(diag, None), file=sys.stderr)
        return 2
    try:
        tl = timeline(read_events(text))
    except TraceError as err:
        line = err.line if err.line is not None else 0
        diag = Diagnostic.error(d.BAD_TRACE, Span.point(line, err.col), str(err), args.trace)
        print(render_text(diag, text if err.line is not None else None), file=sys.stderr)
        return 2
    try:
        draw(tl, args.output, args.title or Path(args.trace).name)
    except OSError as err:
        print(f"teleor plot: error: cannot write {args.output}: {err}", file=sys.stderr)
        return 2
    print(f"wrote {args.output}: {len(tl.tasks)} task{'s' if len(tl.tasks) != 1 else ''}, "
          f"{len(tl.resources)} resource{'s' if len(tl.resources) != 1 else ''}, "
          f"{tl.end - tl.start:.1f} s, {tl.updates} percept batches, "
          f"{sum(len(v) for v in tl.rule_changes.values())} rule changes, "
          f"{len(tl.marks_of('disturbance'))} disturbances, "
          f"{len(tl.marks_of('failure'))} failures")
    return 0
