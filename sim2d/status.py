"""The live status of ``teleor run`` (rich): one row per task, columns of fixed width.

Each row: the task (in its colour, teleor.palette), its status (``running``, ``waiting #2`` with its place in the wait
order, ``idle``, ``done`` once its goal holds, ``failed``), its start call, its goal (the
first rule of the call's procedure, with the call's arguments in place), the procedures
it has fired (``makeTower#4 > moveToLoc#2``), and the resources it holds and waits for.
The column widths are fixed when the run starts (from the tasks' calls and goals and the
program's resources), so the table does not jump as its contents change; a cell longer
than its column ends in an ellipsis (a fired stack starts with one, keeping its deepest
calls).  The caption gives the stacks on each table and the
latest disturbance, world fault, safety event or task failure.
"""

from __future__ import annotations

from typing import Any

from teleor import palette
from teleor.logic.terms import term_text

from sim2d.goals import goal_text
from sim2d.interface import SimRun, stacks_text, towers

__all__ = ["FIRED_WIDTH", "StatusView", "goal_text", "latest_event", "table"]

FIRED_WIDTH = 48
"""The widest the ``fired`` column gets: a longer stack keeps its deepest calls and starts
with an ellipsis."""


class StatusView:
    """Builds the status table of a run; the widths are fixed on the first call."""

    COLUMNS = ("task", "status", "call", "goal", "fired", "holds", "waits for")

    def __init__(self, run: SimRun) -> None:
        self.goals = {name: goal_text(run.program.ast, call) for name, call in run.tasks}
        self.colours = {name: palette.hex_colour(c) for name, c in
                        palette.task_colours(name for name, _ in run.tasks).items()}
        self.calls = {name: term_text(call) for name, call in run.tasks}
        names = sorted(_resources(run), key=len)
        most = max([0, *map(len, run.program.atomic.values())])  # resources of one atomic call
        every = len(", ".join(names[-most:])) if most and names else 10
        self.widths = {
            "task": max([4, *map(len, self.calls)]),
            "status": len("waiting #") + len(str(max(1, len(run.tasks)))),
            "call": min(60, max([4, *map(len, self.calls.values())])),
            "goal": min(48, max([4, *map(len, self.goals.values())])),
            "fired": FIRED_WIDTH,
            "holds": min(40, max(len("holds"), every)),
            "waits for": min(40, max(len("waits for"), every)),
        }

    def table(self, run: SimRun) -> Any:
        from rich.markup import escape
        from rich.table import Table as RichTable

        from teleor.runtime.evaluator import describe_stack
        st = run.replay.agent.state()
        goals = run.goals()
        t = RichTable(title=f"t = {run.world.time:7.1f} s simulated", expand=False)
        for col in self.COLUMNS:
            t.add_column(col, width=self.widths[col], no_wrap=True, overflow="ellipsis")
        for name, _call in run.tasks:
            s = st.get(name)
            r = run.replay.last.get(name)
            fired = " > ".join(c.split("(")[0] + f"#{rule}" for c, rule, _ in
                               describe_stack(r.stack)) if r is not None else ""
            if len(fired) > FIRED_WIDTH:
                fired = "…" + fired[len(fired) - FIRED_WIDTH + 1:]
            if name in run.replay.failed:
                status = "failed"
            elif goals.get(name):
                status = "done"
            elif s is None:
                status = ""
            elif s["status"] == "waiting":
                status = f"waiting #{s['order']}"
            else:
                status = str(s["status"])
            holds = ", ".join(s["holds"]) if s else ""  # type: ignore[arg-type]
            need = ", ".join(s["need"]) if s and s["status"] == "waiting" else ""  # type: ignore[arg-type]
            cells = [escape(c) for c in (name, status, self.calls[name], self.goals[name],
                                         fired, holds, need)]
            cells[0] = f"[bold {self.colours[name]}]{cells[0]}[/]"   # the task's colour
            t.add_row(*cells)
        caption = "stacks (top first): " + stacks_text(towers(run.world))
        latest = latest_event(run)
        caption += "\n" + (f"latest: {latest}" if latest else "latest: no disturbance or failure")
        t.caption = escape(caption)
        return t


def _resources(run: SimRun) -> set[str]:
    """Every resource a task of the run may hold: the world's arms and tables."""
    from sim2d.world import ARM_NAMES, TABLE_NAMES
    return set(ARM_NAMES) | set(TABLE_NAMES)


def latest_event(run: SimRun) -> str:
    """The latest disturbance, world fault or safety event, and every task failure."""
    w = run.world
    happened: list[tuple[float, str]] = []
    for d in run.disturbances:
        if d.time <= w.time + 1e-9:
            happened.append((d.time, f"disturbance {d.text()}"))
    for t, note in w.notes:
        happened.append((t, f"fault: {note}"))
    for ev in w.safety_events:
        happened.append((ev.time, f"SAFETY {ev.kind}: {ev.detail}"))
    parts = []
    if happened:
        t, text = max(happened, key=lambda x: x[0])
        parts.append(f"t={t:.1f}s {text}")
    for name, why in sorted(run.replay.failed.items()):
        parts.append(f"{name} FAILED {why}")
    return "; ".join(parts)


def table(run: SimRun) -> Any:
    """The status table of ``run``.  Its column widths depend only on what the run
    starts with (tasks, calls, goals, the world's resources), so every call for one run
    gives the same widths."""
    return StatusView(run).table(run)
