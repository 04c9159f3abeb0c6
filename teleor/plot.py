"""``teleor plot TRACE.jsonl -o FILE.png|.svg``: a picture of what the arbiter did.

A JSON-lines trace (docs/trace.md) of ``teleor trace``, ``teleor run`` or ``teleor agent``
becomes a timeline:

* one lane per resource, coloured by the task holding it (empty while free);
* one lane per task: running (the task's colour: inside its task_atomic call, holding its
  resources, or asking for robot actions outside one), waiting (pale, hatched, with its
  place in the wait order), idle (grey: no robot action asked for), failed (red); ticks on
  top where the task's fired rules change (another rule, or new bindings, somewhere in
  its call stack);
* an events lane: a tick per percept batch (red if a fact was rejected), and marks for
  disturbances (a dashed line across every lane), safety events, world faults and task
  failures.

A single-task trace has no arbiter events; its task is running while it asks for robot
actions and idle otherwise.  :func:`timeline` reads the events into a :class:`Timeline`
(plain data, what the tests look at); :func:`draw` renders it with matplotlib.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Sequence

from teleor import palette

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


def _add(lane: list[Segment], t0: float, t1: float, value: str | None, label: str = "") -> None:
    """Append [t0, t1) with ``value`` (None: nothing there), merging with the last segment
    when it has the same value and label and touches."""
    if value is None or t1 <= t0:
        return
    if lane and lane[-1].value == value and lane[-1].label == label and lane[-1].end >= t0:
        lane[-1].end = max(lane[-1].end, t1)
        return
    lane.append(Segment(t0, t1, value, label))


def _proc(call: str) -> str:
    return call.split("(", 1)[0]


def timeline(events: Iterable[dict[str, Any]]) -> Timeline:
    """The timeline of a trace's events (in trace order); TraceError naming the line of an
    event whose fields are not as docs/trace.md gives them."""
    evs = list(events)
    at: dict[str, Any] = {}          # the event being read, for the message
    try:
        return _timeline(evs, at)
    except TraceError:
        raise
    except (TypeError, AttributeError, KeyError, ValueError) as err:
        raise TraceError(f"this `{at.get('kind', '?')}` event's fields are not as "
                         f"docs/trace.md gives them ({type(err).__name__}: {err})",
                         at.get("line")) from None


def _timeline(evs: list[dict[str, Any]], at: dict[str, Any]) -> Timeline:
    tl = Timeline()
    times = [float(e["time"]) for e in evs]
    tl.start, tl.end = min(times), max(times)
    arbiter = [e for e in evs if e["event"] == "arbiter"]
    tl.multi_task = bool(arbiter)
    last_sig: dict[str, tuple[Any, ...]] = {}
    failed_seen: set[str] = set()

    def task(name: str, call: str | None = None) -> None:
        if name not in tl.tasks:
            tl.tasks.append(name)
            tl.lanes[name] = []
            tl.rule_changes[name] = []
        if call and name not in tl.calls:
            tl.calls[name] = call

    single: list[tuple[float, str, str]] = []   # single-task status changes: (t, task, status)
    acting: dict[str, bool] = {}                # whether a task's last round asked for actions
    for e in evs:
        kind, t = e["event"], float(e["time"])
        at.update(line=e.get("_line"), kind=kind)
        if kind == "round":
            name = str(e.get("task_name") or e.get("task"))
            task(name, e.get("task"))
            stack = e.get("stack") or []
            sig = tuple((s.get("call"), s.get("rule"), json.dumps(s.get("bindings"), sort_keys=True))
                        for s in stack if isinstance(s, dict))
            if sig and last_sig.get(name) != sig:      # another rule or other bindings
                tl.rule_changes[name].append(t)
            if sig:
                last_sig[name] = sig
            acting[name] = bool(e.get("actions"))
            err = e.get("error")
            if err:
                code = err.get("code", "error") if isinstance(err, dict) else str(err)
                tl.marks.append(Mark(t, "failure", f"{name}: {code}", name))
                failed_seen.add(name)
                single.append((t, name, "failed"))
            elif not tl.multi_task:
                single.append((t, name, "running" if e.get("actions") else "idle"))
        elif kind == "percepts":
            tl.updates += 1
            rejected = e.get("rejected") or []
            tl.marks.append(Mark(t, "rejected" if rejected else "percepts",
                                 f"{len(rejected)} rejected" if rejected else ""))
        elif kind == "disturbance":
            tl.marks.append(Mark(t, "disturbance", str(e.get("disturbance", ""))))
        elif kind == "safety":
            tl.marks.append(Mark(t, "safety", f"{e.get('kind')}: {e.get('detail', '')}"))
        elif kind == "world" and e.get("note"):
            tl.marks.append(Mark(t, "fault", str(e["note"])))
        elif kind == "arbiter":
            tasks = e.get("tasks")
            if not isinstance(tasks, dict):
                raise TraceError("an arbiter event without `tasks` (docs/trace.md)", e["_line"])
            for name in tasks:
                task(str(name))
            e["_acting"] = dict(acting)
            for name in e.get("failed") or {}:
                if name not in failed_seen:
                    failed_seen.add(name)
                    task(str(name))
                    tl.marks.append(Mark(t, "failure", f"{name}: {e['failed'][name]}", name))
    if tl.multi_task:
        _arbiter_lanes(tl, arbiter, at)
    else:
        for i, (t, name, status) in enumerate(single):
            nxt = next((u for u, n, _ in single[i + 1:] if n == name), tl.end)
            _add(tl.lanes[name], t, nxt if status != "failed" else tl.end, status)
    for name in tl.lanes:                        # what a lane shows at the very end
        lane = tl.lanes[name]
        if lane and lane[-1].end < tl.end and lane[-1].value == "failed":
            lane[-1].end = tl.end
    return tl


def _arbiter_lanes(tl: Timeline, arbiter: list[dict[str, Any]], at: dict[str, Any]) -> None:
    """Resource and task lanes from the arbiter events: each state holds from its event
    to the next one (the last to the end of the trace)."""
    for i, e in enumerate(arbiter):
        at.update(line=e.get("_line"), kind="arbiter")
        t0 = float(e["time"])
        t1 = float(arbiter[i + 1]["time"]) if i + 1 < len(arbiter) else tl.end
        if i + 1 == len(arbiter) and t1 <= t0:
            t1 = t0 + max(1e-3, (tl.end - tl.start) * 1e-3)
        tasks: dict[str, Any] = e["tasks"]
        for name, st in tasks.items():
            if not isinstance(st, dict):
                raise TraceError(f"arbiter state of {name} is not an object", e["_line"])
            status = str(st.get("status", "idle"))
            if status == "idle" and e.get("_acting", {}).get(name):
                status = "running"      # acting outside any task_atomic call
            label = f"#{st.get('order')}" if status == "waiting" and st.get("order") else ""
            _add(tl.lanes[str(name)], t0, t1, status, label)
            for r in st.get("holds") or []:
                lane = tl.resources.setdefault(str(r), [])
                _add(lane, t0, t1, str(name))
            for r in st.get("need") or []:
                tl.resources.setdefault(str(r), [])
        for name in e.get("failed") or {}:
            if name not in tasks:
                _add(tl.lanes.setdefault(str(name), []), t0, t1, "failed")
    tl.resources = dict(sorted(tl.resources.items()))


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
