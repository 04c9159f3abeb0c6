"""``teleor run``: a program's tasks in the two-arm world, with a live status and a summary.

Headless by default and faster than real time.  ``--record`` writes an animated GIF,
``--trace`` the JSONL trace (docs/trace.md, plus the world's ``disturbance``, ``world``,
``safety`` and ``summary`` events), ``--view`` opens a window (pygame, the ``view`` extra).
Exit 0 when every task's goal holds at the end, 1 otherwise (with the reason), 2 on bad
input.
"""

from __future__ import annotations

import argparse
import sys
import time as wall
from typing import IO, Any

from teleor.diagnostics import DiagnosticError, render_text
from teleor.logic.terms import Term
from teleor.runtime.evaluator import Program
from teleor.runtime.trace import JsonlSink, NullSink, TraceSink

from sim2d.interface import ACTIONS, Disturbance, SimRun, Summary, parse_disturbance, state_json
from sim2d.options import PROFILES
from sim2d.percepts import Sensor
from sim2d.scenarios import SCENARIOS, load_layout
from sim2d.world import LayoutError, World

def _fail(msg: str) -> int:
    print(f"teleor run: error: {msg}", file=sys.stderr)
    return 2


class Status:
    """The live terminal status (rich): tasks, fired procedures, resources, towers."""

    def __init__(self, out: IO[str]) -> None:
        from rich.console import Console
        from rich.live import Live
        self.console = Console(file=out)
        self.live = Live(console=self.console, refresh_per_second=8, transient=False)
        self.last = 0.0

    def __enter__(self) -> "Status":
        self.live.__enter__()
        return self

    def __exit__(self, *exc: object) -> None:
        self.live.__exit__(None, None, None)

    def update(self, run: SimRun, force: bool = False) -> None:
        now = wall.perf_counter()
        if not force and now - self.last < 0.1:
            return
        self.last = now
        self.live.update(table(run))


def table(run: SimRun) -> Any:
    """The live status table (sim2d/status.py): each task's status, call, goal, fired
    procedures, held and awaited resources, in columns of fixed width."""
    from sim2d.status import table as status_table
    return status_table(run)


def stacks_text(towers: dict[str, list[list[int]]]) -> str:
    return "   ".join(f"{table}: " + (" ".join("[" + ", ".join(map(str, s)) + "]" for s in st)
                                      or "-") for table, st in towers.items())


def print_summary(s: Summary, out: IO[str]) -> None:
    factor = s.sim_time / s.wall_time if s.wall_time > 0 else float("inf")
    print(f"simulated {s.sim_time:.1f} s in {s.wall_time:.1f} s ({factor:.0f}x real time)",
          file=out)
    for name, ok in s.goals.items():
        print(f"  {name}: {'goal holds' if ok else 'goal does not hold'}"
              + (f" (failed: {s.failed[name]})" if name in s.failed else ""), file=out)
    print("  stacks (top first): " + stacks_text(s.towers), file=out)
    print("  waits per resource: " + (", ".join(f"{r} {n}" for r, n in s.waits.items())
                                      or "none"), file=out)
    if s.safety:
        print(f"  SAFETY: {len(s.safety)} violation(s):", file=out)
        for line in s.safety:
            print(f"    {line}", file=out)
    else:
        print("  safety: no arm contact; never both arms over shared", file=out)
    for note in s.notes:
        print(f"  note: {note}", file=out)
    print(f"result: {'done' if s.done else 'not done'}: {s.reason()}", file=out)


def run_command(args: argparse.Namespace, program: Program,
                tasks: list[tuple[str, Term]] | None) -> int:
    """``teleor run``; ``tasks`` are the parsed --task calls (None: the scenario's)."""
    from sim2d.render import Recorder

    scenario = SCENARIOS[args.scenario]
    used = {(k[0], k[1]) for k in program.durative} | {(k[0], k[1]) for k in program.discrete}
    unknown = sorted(f"{n}/{a}" for n, a in used - ACTIONS[args.profile])
    if unknown:
        other = [p for p in PROFILES if p != args.profile and
                 not (used - ACTIONS[p])]
        hint = f"; the {other[0]} profile has them (--profile {other[0]})" if other else ""
        return _fail(f"{args.file} declares actions the {args.profile} profile does not "
                     f"have: {', '.join(unknown)}{hint}")
    try:
        layout = load_layout(args.layout) if args.layout else scenario.layout
        disturbances: list[Disturbance] = [parse_disturbance(x) for x in args.disturb]
        world = World(layout, seed=args.seed, miss_rate=args.miss_rate)
    except DiagnosticError as err:
        source = None
        if args.layout:
            try:
                source = open(args.layout, encoding="utf-8").read()
            except (OSError, UnicodeDecodeError):
                pass
        for diag in err.diagnostics:
            print(render_text(diag, source), file=sys.stderr)
        return 2
    except (LayoutError, ValueError) as err:
        return _fail(str(err))
    for name, value in (("--rate", args.rate), ("--max-sim-time", args.max_sim_time)):
        if value <= 0:
            return _fail(f"{name} must be positive")
    for name, value in (("--dropout", args.dropout), ("--miss-rate", args.miss_rate)):
        if not 0 <= value <= 1:
            return _fail(f"{name} is a probability, between 0 and 1")
    if tasks is None:
        from teleor.facts import term_of
        from teleor.lang.parser import parse_query
        tasks = [(f"task{i}", term_of(parse_query(c, "<task>"), program.db))  # type: ignore[arg-type]
                 for i, c in enumerate(scenario.tasks, start=1)]
    trace_file = open(args.trace, "w", encoding="utf-8") if args.trace else None
    sink: TraceSink = JsonlSink(trace_file) if trace_file else NullSink()
    sensor = Sensor(world, args.profile, rate=args.rate, noise=args.noise,
                    latency=args.latency, dropout=args.dropout, seed=args.seed)
    run = SimRun(program, tasks, world, sensor, sink, disturbances, monitor=args.debug)
    recorder = Recorder(fps=args.fps) if args.record else None
    window = None
    if args.view:
        try:
            from sim2d.window import Window
            window = Window()
        except ImportError:
            return _fail("--view needs pygame: pip install 'teleor[view]'")
    status = Status(sys.stdout) if sys.stdout.isatty() and not args.quiet else None

    def on_percepts(r: SimRun) -> None:
        if recorder is not None:
            recorder.maybe(r.world, state_json(r))
        if status is not None:
            status.update(r)
        if window is not None:
            window.show(r)
    run.on_percepts = on_percepts
    try:
        if status is not None:
            with status:
                summary = run.run(args.max_sim_time, until_done=args.until_done)
                status.update(run, force=True)
        else:
            summary = run.run(args.max_sim_time, until_done=args.until_done)
    finally:
        if trace_file is not None:
            trace_file.close()
        if window is not None:
            window.close()
    if recorder is not None:
        recorder.maybe(world, state_json(run))
        recorder.save(args.record)
    print_summary(summary, sys.stdout)
    if args.record:
        print(f"wrote {args.record} ({len(recorder.frames) if recorder else 0} frames)")
    if args.trace:
        print(f"wrote {args.trace}")
    return 0 if summary.done else 1
