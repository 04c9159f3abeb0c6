"""``make screenshot``: a picture of the browser view during ``make demo``'s run.

Runs the demo (``teleor run examples/towers_two_arm.tr --scenario demo --web ...``) in a
process of its own, opens its page in the headless Chromium the tests use
(teleor.view.chromium), pauses the world from the page once it reaches ``--at`` simulated
seconds, and saves the page as a PNG::

    python -m teleor.view.screenshot docs/view.png [--at 12.5]
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
from pathlib import Path

from teleor.view import chromium

ROOT = Path(__file__).resolve().parents[2]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m teleor.view.screenshot",
                                 description="a screenshot of the browser view of the demo")
    ap.add_argument("output", metavar="OUT.png")
    ap.add_argument("--at", type=float, default=12.5, metavar="S",
                    help="the simulated time to show (default 12.5)")
    ap.add_argument("--width", type=int, default=1500)
    ap.add_argument("--height", type=int, default=1000)
    args = ap.parse_args(argv)
    why = chromium.missing()
    if why is not None:
        print(f"make screenshot: needs {why}", file=sys.stderr)
        return 2
    proc = subprocess.Popen(
        [sys.executable, "-m", "teleor", "run", "examples/towers_two_arm.tr",
         "--world", "two-arm", "--scenario", "demo", "--web", "127.0.0.1:0", "--web-control",
         "--web-wait", "--speed", "2", "--web-linger", "0", "--quiet"],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=ROOT,
        env=dict(os.environ, PYTHONUNBUFFERED="1"))
    try:
        assert proc.stdout is not None
        line = proc.stdout.readline()
        if " at http://" not in line:
            print(f"make screenshot: the demo did not start its view: {line}", file=sys.stderr)
            return 1
        url = line.split(" at ", 1)[1].split()[0]
        with chromium.browser(args.width, args.height) as ctx:
            page = ctx.new_page()
            page.goto(url)
            page.wait_for_function(f"(window.teleorView.fold.time || 0) >= {args.at}",
                                   timeout=120_000)
            page.click("#pause")
            page.wait_for_selector("#resume:not(.hidden)")
            page.wait_for_function("window.teleorView.frames > 0")
            # the picture shows the run, not the control's reply
            page.evaluate("document.getElementById('replies').replaceChildren()")
            page.wait_for_timeout(600)
            page.screenshot(path=args.output)
            page.click("#resume")
            print(f"wrote {args.output} (the demo at t = "
                  f"{page.evaluate('window.teleorView.fold.time'):.1f} s)")
        proc.communicate(timeout=120)
        return 0
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            proc.wait(10)


if __name__ == "__main__":
    sys.exit(main())
