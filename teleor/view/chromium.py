"""A headless Chromium for looking at the browser view: its tests, its latency benchmark
(bench/web.py) and ``make screenshot`` use this one setup.

Playwright for Python (the ``dev`` extra) drives the system's Chromium (Debian's
``chromium`` package; Playwright's own browser download is not used), in a fresh profile
in a temporary folder, with nothing that reaches the network on its own.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from typing import TYPE_CHECKING, Iterator

if TYPE_CHECKING:
    from playwright.sync_api import BrowserContext

CHROMIUM = "/usr/bin/chromium"
FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync")


def chromium_path() -> str | None:
    """The Chromium to use (``TELEOR_CHROMIUM``, else /usr/bin/chromium, else one on the
    PATH), or None."""
    for c in (os.environ.get("TELEOR_CHROMIUM"), CHROMIUM, shutil.which("chromium"),
              shutil.which("chromium-browser")):
        if c and os.path.exists(c):
            return c
    return None


def missing() -> str | None:
    """What is missing for :func:`browser` (None: nothing)."""
    import importlib.util
    if importlib.util.find_spec("playwright") is None:
        return "playwright (pip install -e '.[dev]')"
    if chromium_path() is None:
        return "chromium (apt-get install chromium)"
    return None


@contextlib.contextmanager
def browser(width: int = 1500, height: int = 1000) -> Iterator["BrowserContext"]:
    """A headless Chromium with a fresh profile in a temporary folder (removed after)."""
    from playwright.sync_api import sync_playwright
    path = chromium_path()
    if path is None:
        raise RuntimeError("no chromium: apt-get install chromium")
    with tempfile.TemporaryDirectory(prefix="teleor-chromium-") as profile, \
            sync_playwright() as p:
        ctx = p.chromium.launch_persistent_context(
            profile, executable_path=path, headless=True, args=list(FLAGS),
            viewport={"width": width, "height": height})
        try:
            yield ctx
        finally:
            ctx.close()
