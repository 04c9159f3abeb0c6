"""``teleor view TRACE.jsonl``: a recorded trace in the browser, with a time slider that
moves every panel to that point of the run and jumps to the next event of a kind."""

from __future__ import annotations

import argparse
import signal
import sys
import time
from pathlib import Path
from types import FrameType

from teleor.validate import DEFAULT_WEB_HOST, web_address

DEFAULT_PORT = 8765


def add_arguments(sub: "argparse._SubParsersAction[argparse.ArgumentParser]") -> None:
    p = sub.add_parser("view", help="look at a recorded trace in the browser",
                       description="Serve TRACE (JSON lines of `teleor trace --format jsonl`, "
                                   "`teleor run --trace` or `teleor agent --trace`) as a page: "
                                   "every task with its fired rules, every resource with its "
                                   "holder and waiters, the BeliefStore and the timeline, and "
                                   "a time slider that moves them all to any point of the run "
                                   "(docs/view.md).  Lines that are not trace events are "
                                   "reported with their numbers; the rest is shown.  Exit 2 "
                                   "if there is nothing to show.")
    p.add_argument("trace", metavar="TRACE")
    p.add_argument("--web", type=web_address, default=(DEFAULT_WEB_HOST, DEFAULT_PORT),
                   metavar="[HOST:]PORT",
                   help=f"where to serve the page (default {DEFAULT_WEB_HOST}:{DEFAULT_PORT}, "
                        "this machine only; port 0: any free port)")
    p.add_argument("--for", dest="serve_for", type=float, metavar="S",
                   help="stop after S seconds (default: at Ctrl-C)")
    p.set_defaults(func=cmd_view)


def cmd_view(args: argparse.Namespace) -> int:
    from teleor import diagnostics as d
    from teleor.diagnostics import Diagnostic, Span, render_text
    from teleor.view.tracefile import read_trace

    try:
        text = Path(args.trace).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        diag = Diagnostic.error(d.BAD_TRACE, Span(0, 0, 0, 1), f"cannot read `{args.trace}`: "
                                f"{err}", args.trace)
        print(render_text(diag, None), file=sys.stderr)
        return 2
    events, bad = read_trace(text)
    for b in bad[:20]:
        diag = Diagnostic.error(d.BAD_TRACE, Span.point(b.line - 1, b.column - 1),
                                f"{b.message} (the line is left out; the rest is shown)",
                                args.trace)
        print(render_text(diag, text), file=sys.stderr)
    if len(bad) > 20:
        print(f"{args.trace}: ... and {len(bad) - 20} more lines that are not trace events",
              file=sys.stderr)
    if not events:
        print(f"{args.trace}: error: the trace has no events to show  [bad-trace]",
              file=sys.stderr)
        return 2
    try:
        from teleor.view.hub import Hub
        from teleor.view.server import ViewServer
    except ImportError as err:
        print(f"teleor view: error: the web server cannot load: {err}", file=sys.stderr)
        return 2
    hub = Hub("trace", {"title": args.trace, "source": args.trace}, problems=bad)
    hub.publish_all(events)
    hub.end()
    server = ViewServer(hub, *args.web)
    try:
        url = server.start()
    except OSError as err:
        print(f"teleor view: error: --web {args.web[0]}:{args.web[1]}: cannot serve the page "
              f"there: {err}", file=sys.stderr)
        return 2
    tl = hub.fold.timeline()
    span = float(str(tl["end"])) - float(str(tl["start"]))
    print(f"serving {args.trace} ({len(events)} events, {span:.1f} s"
          + (f", {len(bad)} bad line{'s' if len(bad) != 1 else ''} left out" if bad else "")
          + f") at {url}  (Ctrl-C to stop)", flush=True)

    def stop(_sig: int, _frame: FrameType | None) -> None:
        raise KeyboardInterrupt
    signal.signal(signal.SIGTERM, stop)
    try:
        if args.serve_for is not None:
            time.sleep(max(0.0, args.serve_for))
        else:
            while True:
                time.sleep(3600)
    except KeyboardInterrupt:
        pass
    finally:
        server.stop()
    return 0
