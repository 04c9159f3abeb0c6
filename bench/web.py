"""The browser view's update latency: from the moment the run publishes a trace event to
the moment the page has drawn it, for the live demo (`teleor run --web`, real time) seen
in the headless Chromium the tests use.  Target (issue 34): at most 100 ms (median; the
95th percentile is shown too).  Needs chromium and playwright (the dev extra)."""

from __future__ import annotations

import os
import signal
import statistics
import subprocess
import sys
from pathlib import Path

from teleor.view import chromium

ROOT = Path(__file__).resolve().parent.parent
SIM_SECONDS = 12.0


def main() -> int:
    why = chromium.missing()
    if why is not None:
        print(f"skipped: needs {why}")
        return 0
    proc = subprocess.Popen(
        [sys.executable, "-m", "teleor", "run", "examples/towers_two_arm.tr", "--world",
         "two-arm", "--scenario", "demo", "--web", "127.0.0.1:0", "--web-wait", "--speed", "1",
         "--web-linger", "0", "--quiet", "--max-sim-time", str(SIM_SECONDS),
         "--keep-running"],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=ROOT,
        env=dict(os.environ, PYTHONUNBUFFERED="1"))
    try:
        assert proc.stdout is not None
        url = proc.stdout.readline().split(" at ", 1)[1].split()[0]
        with chromium.browser() as ctx:
            page = ctx.new_page()
            page.goto(url)
            page.wait_for_function("window.teleorView.batches > 0")
            page.wait_for_function(f"(window.teleorView.fold.time || 0) >= {SIM_SECONDS - 0.5}",
                                   timeout=int(SIM_SECONDS * 4000))
            lat = page.evaluate("window.teleorView.latencies")
            got = sorted(page.evaluate("window.teleorView.received")[5:])
            arrived = sorted(page.evaluate("window.teleorView.arrived")[5:])
            draw = sorted(page.evaluate("window.teleorView.drawMs || []"))
            snaps = page.evaluate("window.teleorView.snapshots")
        proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            proc.wait(10)
    lat = sorted(lat[5:])          # the page's first draws load it
    med = statistics.median(lat)
    p95 = lat[int(0.95 * (len(lat) - 1))]
    print(f"live demo at real time, {SIM_SECONDS:.0f} s: {len(lat)} updates drawn, latency "
          f"median {med:.0f} ms, 95th percentile {p95:.0f} ms, max {lat[-1]:.0f} ms "
          f"({snaps - 1} catch-up snapshot{'s' if snaps != 2 else ''})")
    print(f"  of which to the page's receiving: median {statistics.median(arrived):.0f} ms, "
          f"its folding: median {statistics.median(got):.0f} ms; "
          f"drawing the page: median {statistics.median(draw):.0f} ms")
    print(f"target update latency <= 100 ms (median): {'met' if med <= 100 else 'NOT met'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
