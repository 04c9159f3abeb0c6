"""The browser view's options of ``teleor run`` (free of heavy imports: every ``teleor``
command builds its parser; ``teleor agent``'s are in teleor.net.options, which may not
import this layer)."""

from __future__ import annotations

import argparse

from teleor.validate import DEFAULT_WEB_HOST, web_address


def add_web_arguments(p: argparse.ArgumentParser) -> None:
    """``--web [HOST:]PORT`` and ``--web-control`` (docs/view.md)."""
    p.add_argument("--web", type=web_address, metavar="[HOST:]PORT",
                   help="serve a live view of the run in the browser at http://HOST:PORT/ "
                        f"(HOST defaults to {DEFAULT_WEB_HOST}, this machine only; port 0: any "
                        "free port); docs/view.md")
    p.add_argument("--web-control", action="store_true",
                   help="let the page start and kill tasks, send messages and pause the "
                        "world (off by default; anyone who can reach the page can then do so)")
