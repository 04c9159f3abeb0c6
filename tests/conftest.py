from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

from teleor.lang import ast as A
from teleor.lang import parser
from teleor.logic.compile import RECURSION_LIMIT
from tests.needs import in_ci, needs

# the engine raises the limit when it loads a program; do it once, up front, so that
# hypothesis does not warn that the limit changed during a test
sys.setrecursionlimit(max(sys.getrecursionlimit(), RECURSION_LIMIT))

# the run-time monitor (the arbiter's invariants and "no robot action with a resource
# argument runs for a task that does not hold that resource") is on in every test
os.environ["TELEOR_MONITOR"] = "1"

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = sorted([*ROOT.glob("examples/*.tr"), *ROOT.glob("examples/*.qlg")])


@pytest.fixture(scope="session")
def example_programs() -> dict[str, A.Program]:
    out = {}
    for path in EXAMPLES:
        result = parser.parse_file(str(path))
        assert result.ok, [d.message for d in result.diagnostics]
        out[path.name] = result.program
    return out


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line(
        "markers", "needs(ok, what): the test needs a tool outside Python; skipped outside CI "
        "(saying `what`) when `ok` is false, a failure in CI (tests/needs.py)")


def pytest_runtest_setup(item: pytest.Item) -> None:
    for mark in item.iter_markers("needs"):
        needs(*mark.args, **mark.kwargs)


_skipped: list[str] = []


def pytest_runtest_logreport(report: pytest.TestReport) -> None:
    if report.skipped and not hasattr(report, "wasxfail"):
        _skipped.append(report.nodeid)


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    """In CI a skipped test counts as not passing: the session fails, naming each."""
    if in_ci() and _skipped and exitstatus == 0:
        session.exitstatus = 1


def pytest_terminal_summary(terminalreporter: pytest.TerminalReporter) -> None:
    if in_ci() and _skipped:
        terminalreporter.write_line(
            f"TELEOR_CI: {len(_skipped)} test(s) skipped, which fails a CI run: "
            + ", ".join(_skipped[:20]) + (" ..." if len(_skipped) > 20 else ""), red=True)
