"""The ``teleor`` command line: a thin layer over the library.

Exit codes: 0 success, 1 the input has errors, 2 a usage error, 3 an internal error (a bug
in teleor, reported as such rather than as a traceback).
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Sequence, TextIO

from teleor import __version__
from teleor.diagnostics import Diagnostic, render_text
from teleor.lang import parser, printer

if TYPE_CHECKING:
    from teleor.logic.terms import Term
    from teleor.runtime.evaluator import Program


def _emit(diags: Sequence[Diagnostic], source: str | None, out: TextIO) -> None:
    for diag in diags:
        print(render_text(diag, source), file=out)


_TELEOR1 = re.compile(r"^(def|tel_percept|tel_action|tel_start|tel_atomic|tel)\b", re.MULTILINE)


def guess_dialect(path: str, text: str) -> str:
    """The dialect a file is written in: ``.qlg`` files and files that use TeleoR 1.0's
    declaration keywords are ``teleor1``; everything else is ``paper``."""
    if path.endswith(".qlg") or _TELEOR1.search(text):
        return "teleor1"
    return "paper"


def cmd_parse(args: argparse.Namespace) -> int:
    status = 0
    report = []
    for path in args.files:
        result = parser.parse_file(path)
        errors = [x for x in result.diagnostics if x.is_error]
        if errors:
            status = 1
        if args.format == "json":
            report.append({"file": path, "ok": not errors, "items": len(result.program.items),
                           "diagnostics": [x.to_json() for x in result.diagnostics]})
            continue
        if errors:
            _emit(result.diagnostics, result.source, sys.stdout)
            print(f"{path}  failed  {len(errors)} error{'s' if len(errors) != 1 else ''}")
        else:
            _emit(result.diagnostics, result.source, sys.stdout)
            n = len(result.program.items)
            print(f"{path}  ok  {n} item{'s' if n != 1 else ''}")
    if args.format == "json":
        print(json.dumps(report, indent=2))
    return status


def cmd_fmt(args: argparse.Namespace) -> int:
    status = 0
    for path in args.files:
        result = parser.parse_file(path)
        errors = [x for x in result.diagnostics if x.is_error]
        if errors:
            _emit(result.diagnostics, result.source, sys.stderr)
            print(f"{path}: not formatted: fix the errors above first", file=sys.stderr)
            status = 1
            continue
        dialect = args.dialect or guess_dialect(path, result.source)
        text = printer.print_program(result.program, dialect)
        if args.check:
            if text != result.source:
                print(f"{path}: would be reformatted")
                status = 1
        elif args.in_place:
            if text != result.source:
                try:
                    Path(path).write_text(text, encoding="utf-8")
                except OSError as err:
                    print(f"{path}: error: cannot write the formatted text: {err}",
                          file=sys.stderr)
                    status = 2
                    continue
                print(f"{path}: reformatted ({dialect})", file=sys.stderr)
        else:
            sys.stdout.write(text)
    return status


def _load_program(path: str) -> tuple[parser.ParseResult, bool]:
    from teleor.lang.consult import load_file
    result = load_file(path)            # with the files it consults (`?- [file]`)
    errors = [x for x in result.diagnostics if x.is_error]
    if errors:
        _emit(result.diagnostics, result.source, sys.stderr)
    return result, not errors


def _load_named(path: str) -> parser.ParseResult | None:
    """The program at ``path`` with its names checked, or ``None`` (errors printed)."""
    from teleor.check.symbols import check_names
    result, ok = _load_program(path)
    if not ok:
        return None
    errors = [x for x in check_names(result.program, path) if x.is_error]
    if errors:
        _emit(errors, result.source, sys.stderr)
        return None
    return result


def cmd_query(args: argparse.Namespace) -> int:
    from teleor import facts as factfiles
    from teleor.diagnostics import DiagnosticError
    from teleor.logic.solve import Engine, EvalError
    from teleor.runtime.beliefs import BeliefStore

    result, ok = _load_program(args.file)
    if not ok:
        return 2
    engine = Engine(result.program)
    store = BeliefStore(result.program, *engine.db.initial_facts())
    if args.facts:
        loaded = factfiles.load_facts_file(args.facts, engine.db, store)
        _emit(loaded.diagnostics, loaded.source, sys.stderr)
        if any(x.is_error for x in loaded.diagnostics):
            return 2
    try:
        query = engine.query(args.query)
    except DiagnosticError as err:
        _emit(err.diagnostics, args.query, sys.stderr)
        return 2
    for diag in factfiles.unknown_relations(query, engine.db, store.snapshot()):
        _emit([diag], args.query, sys.stderr)
    limit = None if args.all else (args.limit if args.limit is not None else 1)
    if args.limit is not None:
        limit = args.limit
    snap = store.snapshot()
    count = 0
    try:
        for answer in query.answers(snap, snap.globals, limit=limit):
            print(answer.text())
            count += 1
    except EvalError as err:
        _emit([factfiles.eval_diagnostic(err, "<query>")], args.query, sys.stderr)
        return 2
    if count == 0:   # no answer: say if the query broke a relation's mode
        for diag in factfiles.mode_warnings(query, result.program):
            _emit([diag], args.query, sys.stderr)
        print("false")
        return 1
    return 0


def _parse_tasks(program: Program, specs: Sequence[str],
                 path: str) -> list[tuple[str, Term]] | None:
    """``[NAME=]CALL`` task options: (name, ground procedure call) each, or None after
    printing what is wrong (teleor.tasks.parse_task, which the browser view uses too)."""
    from teleor.tasks import TaskSpecError, parse_task

    tasks: list[tuple[str, Term]] = []
    for i, spec in enumerate(specs, start=1):
        try:
            tasks.append(parse_task(program, spec, f"task{i}", path, [n for n, _ in tasks]))
        except TaskSpecError as err:
            print(err.text(), file=sys.stderr)
            return None
    return tasks


def cmd_trace(args: argparse.Namespace) -> int:
    from teleor.diagnostics import DiagnosticError
    from teleor.runtime.evaluator import Program
    from teleor.runtime.replay import AgentReplay, read_script
    from teleor.runtime.trace import TEXT_LEAVES_OUT, JsonlSink, ListSink, text_line

    result, ok = _load_program(args.file)
    if not ok:
        return 2
    program = Program(result.program)
    tasks = _parse_tasks(program, args.task, args.file)
    if tasks is None:
        return 2
    try:
        script = read_script(args.percepts, program)
    except DiagnosticError as err:
        source = None
        try:
            source = open(args.percepts, encoding="utf-8").read()
        except (OSError, UnicodeDecodeError):
            pass
        _emit(err.diagnostics, source, sys.stderr)
        return 2
    events = ListSink()
    sink = JsonlSink(sys.stdout) if args.format == "jsonl" else events
    replay = AgentReplay(program, tasks, sink, step7=not args.no_step7, monitor=args.debug)
    for line in script:
        replay.feed(line)
    replay.finish(args.until)
    failed = replay.failed
    if args.format == "text":
        for event in events.events:
            if event["event"] not in TEXT_LEAVES_OUT:
                print(text_line(event))
    for name, why in failed.items():
        print(f"{args.file}: task {name} failed: {why}", file=sys.stderr)
    return 1 if failed else 0


def cmd_run(args: argparse.Namespace) -> int:
    from teleor.runtime.evaluator import Program

    result = _load_named(args.file)
    if result is None:
        return 2
    from teleor.plugins import PluginError, command
    try:
        run_command = command("run").runner()
    except (ImportError, PluginError) as err:
        print(f"teleor run: error: the simulator cannot load: {err}", file=sys.stderr)
        return 2
    from teleor.validate import unwritable
    for option, path in (("--trace", args.trace), ("--record", args.record)):
        why = unwritable(path) if path else None
        if why is not None:
            print(f"teleor run: error: argument {option}: cannot write `{path}`: {why}",
                  file=sys.stderr)
            return 2
    program = Program(result.program)
    tasks = _parse_tasks(program, args.task, args.file) if args.task else None
    if args.task and tasks is None:
        return 2
    return run_command(args, program, tasks)


def _cmd_agent(args: argparse.Namespace) -> int:
    """``teleor agent``: the program loaded and its tasks read here, then the network
    agent (teleor.net.process), which never imports the CLI."""
    from teleor.net.process import agent_command
    from teleor.runtime.evaluator import Program

    result = _load_named(args.file)
    if result is None:
        return 2
    program = Program(result.program)
    tasks = _parse_tasks(program, args.task, args.file)
    if tasks is None:
        return 2
    watcher = None
    if args.web is not None:            # the browser view (teleor.view.agent)
        from teleor.view.agent import AgentWeb
        watcher = AgentWeb(args.web, args.web_control, {
            "title": f"{args.name}@{args.host or 'this host'}: {args.file}",
            "program": args.file, "tasks": [n for n, _ in tasks]})
    return agent_command(args, program, tasks, watcher)


def cmd_conform(args: argparse.Namespace) -> int:
    import subprocess

    from teleor.runtime.tracecheck import (TraceRejected, program_needs, replay_arbiter,
                                           run_tlatools, tlatools_job)
    from teleor.validate import JsonError, loads

    from teleor import diagnostics as d
    from teleor.diagnostics import Span

    def bad(span: Span, msg: str, source: str | None) -> int:
        _emit([Diagnostic.error(d.BAD_TRACE, span, msg, args.trace)], source, sys.stderr)
        return 2
    try:
        text = open(args.trace, encoding="utf-8").read()
    except (OSError, UnicodeDecodeError) as err:
        return bad(Span(0, 0, 0, 1), f"cannot read `{args.trace}`: {err}", None)
    events = []
    for n, raw in enumerate(text.splitlines()):
        if not raw.strip():
            continue
        try:
            ev = loads(raw)
        except JsonError as err:
            return bad(Span.point(n, err.column - 1), f"not JSON: {err.message}", text)
        if not isinstance(ev, dict):
            return bad(Span(n, 0, n, max(1, len(raw))), "each line of a trace is a JSON "
                       'object (an event: {"event": "arbiter", ...})', text)
        if ev.get("event") == "arbiter":
            events.append(ev)
    if not events:
        print(f"teleor conform: error: {args.trace} has no arbiter events: give a trace of "
              "`teleor trace --format jsonl` or `teleor run --trace`", file=sys.stderr)
        return 2
    needs = overlap = None
    if args.program:
        try:
            needs, overlap = program_needs(args.program)
        except (OSError, ValueError) as err:
            return bad(Span(0, 0, 0, 1), f"--program: {err}", None)
    try:
        r = replay_arbiter(events, needs, overlap)
    except TraceRejected as err:
        print(f"{args.trace}: rejected: {err}")
        return 1
    except (KeyError, TypeError, ValueError, AttributeError, IndexError) as err:
        return bad(Span(0, 0, 0, 1), f"not a trace of arbiter events ({type(err).__name__}: "
                                     f"{err})", text)
    source = (f"the {sum(map(len, r.needs.values())) // max(1, len(r.tasks))} resource sets "
              f"{args.program}'s task-atomic calls may need" if args.program else
              "resource sets taken from the trace itself (give --program FILE to check them "
              "against the program)")
    print(f"{args.trace}: {r.updates} updates, {r.steps} arbiter steps ({r.lifecycle} task "
          f"starts and stops), {len(r.states)} distinct states: every step is an action of "
          f"spec/TaskArbiter.tla, by the Python replay of the spec's actions; Needs: {source}")
    tool = Path(args.tlatools).absolute() if args.tlatools else (
        Path(__file__).resolve().parent.parent / ".tools" / "bin" / "tlatools")
    spec = Path(__file__).resolve().parent.parent / "spec" / "TaskArbiter.tla"
    if not tool.exists() or not spec.exists():
        print(f"  tlatools not used: it is not built yet at {tool} (`make check` builds it, "
              f"once); only the Python replay checked this trace (the project's own "
              f"interpreter of the spec's actions)")
        return 0
    try:
        verdict = run_tlatools(tlatools_job(r, spec.read_text()), tool)
    except (OSError, RuntimeError, subprocess.SubprocessError, ValueError) as err:
        print(f"teleor conform: error: {err}", file=sys.stderr)
        return 2
    except AttributeError:       # its output was JSON, but not a report
        print(f"teleor conform: error: {tool} did not answer with a report: is it a "
              "working tlatools?", file=sys.stderr)
        return 2
    if not isinstance(verdict.report, dict) or "raw" in verdict.report:
        # no report: the tool itself is broken, which says nothing about the trace
        print(f"teleor conform: error: {tool} did not answer with a report "
              f"({verdict.detail[:200] or 'no output'}): is it a working tlatools?",
              file=sys.stderr)
        return 2
    if not verdict.ok:
        print(f"{args.trace}: rejected by tlatools: {verdict.detail}")
        return 1
    print(f"  tlatools check: {verdict.detail} (Init at the first state, Next at each of "
          f"{verdict.report.get('stats', {}).get('edges_checked', '?')} steps)")
    return 0


def cmd_check(args: argparse.Namespace) -> int:
    import time

    from teleor.check import check_program

    status = 0
    report = []
    for path in args.files:
        t0 = time.perf_counter()
        from teleor.lang.consult import load_file
        result = load_file(path)        # with the files it consults (`?- [file]`)
        diags = list(result.diagnostics)
        checked = None
        if result.ok:
            checked = check_program(result.program, path, z3=not args.no_z3,
                                    timeout_ms=args.z3_timeout,
                                    constraints=getattr(args, "constraints", None),
                                    scope=getattr(args, "z3_scope", None))
            diags += checked.diagnostics
        errors = [x for x in diags if x.is_error]
        warnings = [x for x in diags if not x.is_error]
        if errors or (args.strict and warnings):
            status = 1
        guards = checked.guards if checked is not None else None
        if args.format == "json":
            entry: dict[str, object] = {
                "file": path, "errors": len(errors), "warnings": len(warnings),
                "diagnostics": [x.to_json() for x in diags]}
            if guards is not None:
                entry["guards"] = guards.to_json()
            if checked is not None and checked.world is not None:
                entry["constraints"] = checked.world.path
            report.append(entry)
            continue
        world = checked.world if checked is not None else None
        for diag in diags:
            src = world.source if world is not None and diag.file == world.path \
                else result.source
            print(render_text(diag, src))
        if guards is not None:
            print(f"{path}: {guards.summary()}")
        elif checked is not None and checked.z3_skipped:
            print(f"{path}: guards not analysed ({checked.z3_skipped})")
        print(f"{path}  {'ok' if not errors else 'failed'}  {len(errors)} error"
              f"{'s' if len(errors) != 1 else ''}, {len(warnings)} warning"
              f"{'s' if len(warnings) != 1 else ''}  ({time.perf_counter() - t0:.1f} s)")
    if args.format == "json":
        print(json.dumps(report, indent=2))
    return status


def build_parser() -> argparse.ArgumentParser:
    from teleor.validate import number, seconds
    ap = argparse.ArgumentParser(
        prog="teleor",
        description="TeleoR teleo-reactive programs: parse, format and check them.")
    ap.add_argument("--version", action="version", version=f"teleor {__version__}")
    sub = ap.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True

    p = sub.add_parser("parse", help="parse programs and report syntax errors",
                       description="Parse each FILE (either dialect); print `FILE  ok  N items` "
                                   "or its diagnostics.  Exit 1 if any file has errors.")
    p.add_argument("files", nargs="+", metavar="FILE")
    p.add_argument("--format", choices=("text", "json"), default="text")
    p.set_defaults(func=cmd_parse)

    f = sub.add_parser("fmt", help="print programs in canonical form",
                       description="Print each FILE in canonical form, comments kept.  The "
                                   "dialect defaults to the file's own.")
    f.add_argument("files", nargs="+", metavar="FILE")
    f.add_argument("--dialect", choices=printer.DIALECTS,
                   help="spell the output as the paper (`paper`) or TeleoR 1.0 (`teleor1`)")
    g = f.add_mutually_exclusive_group()
    g.add_argument("--in-place", "-i", action="store_true", help="rewrite the files")
    g.add_argument("--check", action="store_true",
                   help="exit 1 if any file is not in canonical form; change nothing")
    f.set_defaults(func=cmd_fmt)

    c = sub.add_parser("check", help="check programs: names, types, modes, resources, and "
                                     "the guards with Z3",
                       description="Check each FILE: names and arities, types, modes (every "
                                   "fired action ground), the task-atomic resource "
                                   "constraints, unused definitions, and with Z3 whether "
                                   "some rule of each procedure always fires, whether a rule "
                                   "can never fire, and whether each called procedure's goal "
                                   "brings about an earlier rule of its caller.  Exit 1 on "
                                   "errors (or warnings with --strict), 0 otherwise.")
    c.add_argument("files", nargs="+", metavar="FILE")
    c.add_argument("--format", choices=("text", "json"), default="text")
    c.add_argument("--strict", action="store_true", help="warnings count as errors")
    c.add_argument("--no-z3", action="store_true", help="skip the Z3 analysis of guards")
    c.add_argument("--z3-scope", type=int, metavar="N",
                   help="values of an integer range the guard analysis ranges over: the "
                        "first N and those the program names (default 5)")
    c.add_argument("--constraints", metavar="FILE",
                   help="the world constraints the guard analysis assumes (default: the "
                        "program's side file PROG.constraints, if there is one)")
    c.add_argument("--z3-timeout", type=number(1, integer=True), default=2000, metavar="MS",
                   help="time limit of each Z3 query (default 2000 ms); a query that runs "
                        "out of it is reported as inconclusive")
    c.set_defaults(func=cmd_check)

    q = sub.add_parser("query", help="ask a question of a program's relations",
                       description="Load FILE's definitions (and the facts of --facts), ask "
                                   "QUERY and print each answer as `X = ..., Y = ...` (or "
                                   "`true` / `false`).  Exit 0 with an answer, 1 with none, "
                                   "2 on an error.")
    q.add_argument("file", metavar="FILE")
    q.add_argument("query", metavar="QUERY", help='a condition, e.g. "tower(L, table1)"')
    q.add_argument("--facts", metavar="FACTS",
                   help="facts, one per line in program syntax (percepts and beliefs)")
    q.add_argument("--all", action="store_true", help="print every answer, not just the first")
    q.add_argument("--limit", type=number(1, integer=True), metavar="N",
                   help="print at most N answers (1 or more)")
    q.set_defaults(func=cmd_query)

    t = sub.add_parser("trace", help="replay a percept script against a task and print the trace",
                       description="Run the task CALL of FILE on the simulated clock against "
                                   "the percept script SCRIPT (docs/percepts.md) and print "
                                   "what it does each round: the fired rules, the controls "
                                   "sent, beliefs and messages.  The same input gives the "
                                   "same output, byte for byte.  Exit 1 if the task fails.")
    t.add_argument("file", metavar="FILE")
    t.add_argument("--task", action="append", required=True, metavar="[NAME=]CALL",
                   help='a task\'s start call, e.g. "collect()"; repeat for several tasks '
                        '(they share resources through the arbiter)')
    t.add_argument("--percepts", required=True, metavar="SCRIPT", help="a .jsonl percept script")
    t.add_argument("--format", choices=("text", "jsonl"), default="text",
                   help="text: one line a round; jsonl: the trace events (docs/trace.md)")
    t.add_argument("--until", type=seconds, metavar="T",
                   help="after the script, go on running timers up to time T")
    t.add_argument("--no-step7", action="store_true",
                   help="re-evaluate every call each round (switch off the step-7 skip)")
    t.add_argument("--debug", action="store_true",
                   help="assert the arbiter's MutualExclusion, NoHoldAndWait and WaitOrderOK, and that no "
                        "robot action with a resource argument runs for a task that does not "
                        "hold that resource, after every round (a violation stops the run "
                        "with exit status 3)")
    t.set_defaults(func=cmd_trace)

    k = sub.add_parser("conform", help="check a trace's arbiter steps against the TLA+ spec",
                       description="Replay the arbiter events of TRACE (a JSONL trace of "
                                   "`teleor trace --format jsonl` or `teleor run --trace`) "
                                   "against spec/TaskArbiter.tla's actions, then ask "
                                   "tlatools whether every step is one the spec permits.  "
                                   "Exit 0 if it conforms, 1 if not, 2 on bad input.")
    k.add_argument("trace", metavar="TRACE")
    k.add_argument("--program", metavar="FILE",
                   help="the program that made the trace: the resource sets each task may "
                        "ask for are its task-atomic calls' (without it, the trace's own)")
    k.add_argument("--tlatools", metavar="PATH", help="the tlatools binary (default: "
                                                      ".tools/bin/tlatools)")
    k.set_defaults(func=cmd_conform)

    r = sub.add_parser("run", help="run a program's tasks in a simulated world",
                       description="Check PROGRAM and run its tasks in a sim2d world "
                                   "(two-arm, one-arm or bottles; docs/sim.md), headless "
                                   "and faster than real time, until every goal holds, "
                                   "the run is stuck, or time is up.  Exit 0 when every "
                                   "task's goal holds, 1 otherwise, 2 on bad input.")
    from teleor.plugins import defer_arguments
    defer_arguments(r, "run")             # sim2d's arguments (entry point teleor.commands)
    r.set_defaults(func=cmd_run)

    from teleor.plot import add_arguments as add_plot
    add_plot(sub)
    from teleor.view.command import add_arguments as add_view
    add_view(sub)

    a = sub.add_parser("agent", help="run an agent as a process on an MQTT broker",
                       description="Run PROGRAM's tasks as agent NAME@HOST on the broker: "
                                   "messages to and from other agents, a robot link, a "
                                   "trace; stops cleanly on SIGINT/SIGTERM "
                                   "(docs/messaging.md).  Exit 2 on bad input.")
    from teleor.net.options import add_arguments as agent_arguments
    agent_arguments(a)
    a.set_defaults(func=_cmd_agent)
    from teleor.shell import add_arguments as add_shell
    add_shell(sub)
    return ap


def main(argv: Sequence[str] | None = None) -> int:
    sys.setrecursionlimit(max(sys.getrecursionlimit(), 10000))
    ap = build_parser()
    args = ap.parse_args(argv)
    try:
        return int(args.func(args))
    except KeyboardInterrupt:
        print("teleor: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0
    except AssertionError as err:
        from teleor.runtime.agent import MonitorError
        if not isinstance(err, MonitorError):
            raise
        print(f"teleor: the runtime monitor found a violation: {err}\n"
              "This is a bug in teleor; please report it with the input that caused it.",
              file=sys.stderr)
        return 3
    except Exception as err:  # a bug in teleor: say so plainly, not with a traceback
        print(f"teleor: internal error: {type(err).__name__}: {err}\n"
              "This is a bug in teleor; please report it with the input that caused it.",
              file=sys.stderr)
        return 3


if __name__ == "__main__":
    sys.exit(main())
