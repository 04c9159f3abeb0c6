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
from teleor.logic.terms import Term, term_text
from teleor.runtime.evaluator import Program
from teleor.runtime.trace import JsonlSink, NullSink, TraceSink

from sim2d.interface import (Disturbance, SimRun, Summary, parse_disturbance, stacks_text,
                             state_json)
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


def print_summary(s: Summary, out: IO[str]) -> None:
    factor = s.sim_time / s.wall_time if s.wall_time > 0 else float("inf")
    print(f"simulated {s.sim_time:.1f} s in {s.wall_time:.1f} s ({factor:.0f}x real time)",
          file=out)
    for name, ok in s.goals.items():
        state = s.task_outcome(name)
        print(f"  {name}: {'goal holds' if ok else 'goal does not hold'}"
              + ("" if state in ("done", "not done") else f" ({state})"), file=out)
    for name, when in s.killed.items():
        print(f"  {name}: killed at {when:.1f} s", file=out)
    if s.towers:
        print("  stacks (top first): " + stacks_text(s.towers), file=out)
    print("  waits per resource: " + (", ".join(f"{r} {n}" for r, n in s.waits.items())
                                      or "none"), file=out)
    if s.safety:
        print(f"  SAFETY: {len(s.safety)} violation(s):", file=out)
        for line in s.safety:
            print(f"    {line}", file=out)
    elif s.world == "two-arm":
        print("  safety: no arm contact; never both arms over shared", file=out)
    elif s.world == "bottles":
        print("  safety: no robot collision", file=out)
    for note in s.notes:
        print(f"  note: {note}", file=out)
    label = {"done": "done", "stuck": "stuck", "failed": "failed",
             "out of time": "out of time", "stopped": "stopped"}.get(s.outcome, "not done")
    print(f"result: {label}: {s.reason()}", file=out)


def _show_diagnostics(err: DiagnosticError, path: str | None) -> int:
    source = None
    if path:
        try:
            source = open(path, encoding="utf-8").read()
        except (OSError, UnicodeDecodeError):
            pass
    for diag in err.diagnostics:
        print(render_text(diag, source), file=sys.stderr)
    return 2


def _default_tasks(program: Program, calls: tuple[str, ...]) -> list[tuple[str, Term]]:
    from teleor.facts import term_of
    from teleor.lang.parser import parse_query
    return [(f"task{i}", term_of(parse_query(c, "<task>"), program.db))  # type: ignore[arg-type]
            for i, c in enumerate(calls, start=1)]


def _start_procedures(program: Program) -> tuple[str, ...]:
    """The calls of the program's zero-argument task-start procedures (bottles world)."""
    from teleor.lang import ast as A
    return tuple(f"{it.name}()" for it in program.ast.items
                 if isinstance(it, A.Decl) and it.kind == "tel_start"
                 and it.params is not None and not it.params)


def make_world(args: argparse.Namespace, program: Program) -> tuple[Any, tuple[str, ...]]:
    """The world the options ask for and its default task calls (LayoutError, ValueError
    or DiagnosticError when the layout is bad)."""
    if args.world == "bottles":
        from sim2d import bottles
        arena = bottles.load_layout(args.layout) if args.layout else \
            bottles.default_arena(args.seed, robots=args.robots)
        if args.robots == 2 and len(arena.robots) < 2:
            raise ValueError("--robots 2 needs a layout with two robots")
        world = bottles.BottleWorld(arena, seed=args.seed, miss_rate=args.miss_rate,
                                    robots=args.robots)
        return world, _start_procedures(program)
    if args.world == "one-arm":
        from sim2d import one_arm
        layout = load_layout(args.layout, one_arm.GEOMETRY.tables) if args.layout else \
            one_arm.DEMO_LAYOUT
        return one_arm.make_world(layout, args.seed, args.miss_rate), one_arm.DEMO_TASKS
    scenario = SCENARIOS[args.scenario]
    layout = load_layout(args.layout) if args.layout else scenario.layout
    return World(layout, seed=args.seed, miss_rate=args.miss_rate), scenario.tasks


def _world_hint(used: set[tuple[str, int]], kind: str) -> str:
    """Which other world (and profile) has every action a program uses, as a hint."""
    from sim2d.worlds import default_profile, profiles
    for world in ("two-arm", "one-arm", "bottles", "bottles2"):
        if world == kind:
            continue
        for name, v in profiles(world).items():
            if not (used - set(v.actions)):
                opts = "--world bottles --robots 2" if world == "bottles2" else \
                    f"--world {world}"
                if name != default_profile(world):
                    opts += f" --profile {name}"
                if world == "bottles" and kind == "bottles2":
                    opts = "--robots 1"
                label = {"bottles2": "two-robot bottles", "bottles": "one-robot bottles"}
                return f"; the {label.get(world, world)} world has them ({opts})"
    return ""


def run_command(args: argparse.Namespace, program: Program,
                tasks: list[tuple[str, Term]] | None) -> int:
    """``teleor run``; ``tasks`` are the parsed --task calls (None: the scenario's)."""
    from sim2d.checks import check_things
    from teleor.runtime.task_types import task_call_problem
    from sim2d.render import Recorder
    from sim2d.worlds import default_profile, profiles

    kind = "bottles2" if args.world == "bottles" and args.robots == 2 else args.world
    if args.robots != 1 and args.world != "bottles":
        return _fail("--robots is for the bottles world")
    world_profiles = profiles(kind)
    profile_name = args.profile or default_profile(kind)
    if profile_name not in world_profiles:
        return _fail(f"the {args.world} world has no {profile_name} profile (profiles: "
                     f"{', '.join(world_profiles)})")
    vocabulary = world_profiles[profile_name]
    used = {(k[0], k[1]) for k in program.durative} | {(k[0], k[1]) for k in program.discrete}
    unknown = sorted(f"{n}/{a}" for n, a in used - set(vocabulary.actions))
    if unknown:
        other = [p for p, v in world_profiles.items() if p != profile_name and
                 not (used - set(v.actions))]
        hint = f"; the {other[0]} profile has them (--profile {other[0]})" if other else ""
        if not other:
            hint = _world_hint(used, kind)
        return _fail(f"{args.file} declares actions the {args.world} world's {profile_name} "
                     f"profile does not have: {', '.join(unknown)}{hint}")
    for name, value in (("--rate", args.rate), ("--max-sim-time", args.max_sim_time)):
        if value <= 0:
            return _fail(f"{name} must be positive")
    if args.stuck_after < 0:
        return _fail("--stuck-after is a time in seconds (0: never stop as stuck)")
    for name, value in (("--dropout", args.dropout), ("--miss-rate", args.miss_rate)):
        if not 0 <= value <= 1:
            return _fail(f"{name} is a probability, between 0 and 1")
    if args.world != "two-arm" and args.scenario != "demo":
        return _fail(f"--scenario names a two-arm layout; the {args.world} world takes "
                     f"--layout")
    try:
        world, default_calls = make_world(args, program)
        tables = tuple(getattr(world, "tables", {}))
        disturbances: list[Disturbance] = [parse_disturbance(x, tables) for x in args.disturb]
        if disturbances and not tables:
            raise ValueError(f"the {args.world} world takes no --disturb")
    except DiagnosticError as err:
        return _show_diagnostics(err, args.layout)
    except (LayoutError, ValueError) as err:
        return _fail(str(err))
    if tasks is None:
        if not default_calls:
            return _fail(f"give the tasks to run with --task (no default task for "
                         f"{args.file} in the {args.world} world)")
        try:
            tasks = _default_tasks(program, default_calls)
        except DiagnosticError as err:
            return _show_diagnostics(err, None)
        source = "the default tasks"
    else:
        source = "--task"
    for name, call in tasks:
        if not program.is_procedure_call(call):
            return _fail(f"{source}: `{term_text(call)}` is not a call of a procedure of "
                         f"{args.file}")
        why = task_call_problem(program, call)
        if why is not None:
            return _fail(f"{source} {name}: {why}")
    blocks = getattr(world, "blocks", None)
    if blocks is not None:
        why = check_things(program, vocabulary, "block", blocks)
        if why is not None:
            return _fail(f"{args.layout or 'the ' + args.world + ' layout'}: {why}")
    trace_file = open(args.trace, "w", encoding="utf-8") if args.trace else None
    sink: TraceSink = JsonlSink(trace_file) if trace_file else NullSink()
    speed = args.speed if args.speed is not None else (1.0 if args.view or args.web else None)
    session = None
    if args.web is not None:           # the browser view: its hub is a sink of the events
        from sim2d.web import WebSession
        from teleor.view.hub import Tee
        session = WebSession(args.web, args.web_control, {
            "title": args.file, "program": args.file, "world": kind, "speed": speed,
            "tasks": [n for n, _ in tasks]})
        sink = Tee(sink, session.hub) if trace_file else session.hub
    sensor = Sensor(world, profile_name, rate=args.rate, noise=args.noise,
                    latency=args.latency, dropout=args.dropout, seed=args.seed)
    run = SimRun(program, tasks, world, sensor, sink, disturbances, monitor=args.debug,
                 stuck_after=args.stuck_after, source=args.file)
    if session is not None:
        session.hub.info["goals"] = run.goal_texts()
        try:
            url = session.start(run, speed or 1.0)
        except OSError as err:
            return _fail(f"--web {args.web[0]}:{args.web[1]}: cannot serve the page there: "
                         f"{err}")
        print(f"the live view of the run is at {url}"
              + (" (controls on: --web-control)" if args.web_control else ""), flush=True)
        if args.web_wait:
            print("waiting for a page to open it (--web-wait)", flush=True)
            session.wait_for_page()
    pacer = None
    if speed is not None and session is None:
        from sim2d.web import Pacer
        pacer = Pacer(speed)
    for _t, note in world.notes:
        print(f"note: {note}", file=sys.stdout)
    recorder = Recorder(fps=args.fps) if args.record else None
    window = None
    if args.view:
        try:
            from sim2d.window import Window
            window = Window(speed or 1.0)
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
        if session is not None:
            session.on_percepts(r)
        elif pacer is not None:
            pacer.pace(r.world.time)
    run.on_percepts = on_percepts
    until_done = not args.keep_running
    try:
        if status is not None:
            with status:
                summary = run.run(args.max_sim_time, until_done=until_done)
                status.update(run, force=True)
        else:
            summary = run.run(args.max_sim_time, until_done=until_done)
    finally:
        if trace_file is not None:
            trace_file.close()
        if window is not None:
            window.close()
    if recorder is not None:
        recorder.maybe(world, state_json(run))
        recorder.save(args.record, progress=sys.stderr if sys.stderr.isatty() else None)
    print_summary(summary, sys.stdout)
    if args.record:
        print(f"wrote {args.record} ({len(recorder.frames) if recorder else 0} frames)")
    if args.trace:
        print(f"wrote {args.trace}")
    if session is not None:
        session.ended(args.web_linger)
    return 0 if summary.done else 1
