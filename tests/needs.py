"""Tests that need a tool outside Python (the TeleoR 1.0 oracle, mosquitto, chromium, xvfb, ...).

Outside CI such a test skips and says what to install.  In CI (``TELEOR_CI=1``, which
``.ci/run`` sets) a missing tool is a failure: a test skipped in CI does not count as passing.
``tests/conftest.py`` also fails a CI session in which any test skipped, whatever the reason.

Use ``needs(ok, what)`` inside a test or fixture, or mark a test ``@pytest.mark.needs(ok,
what)``; ``what`` says what is missing and how to get it.
"""

from __future__ import annotations

import os

import pytest


def in_ci() -> bool:
    """True under ``.ci/run`` (``TELEOR_CI`` set to anything but ``""`` or ``"0"``)."""
    return os.environ.get("TELEOR_CI", "") not in ("", "0")


def needs(ok: object, what: str) -> None:
    """Go on when ``ok`` is true; otherwise skip (outside CI) or fail (in CI), saying ``what``."""
    if ok:
        return
    if in_ci():
        pytest.fail(f"missing in CI: {what}", pytrace=False)
    pytest.skip(f"needs {what}")
