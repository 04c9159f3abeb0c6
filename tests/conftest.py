from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

from teleor.lang import ast as A
from teleor.lang import parser
from teleor.logic.compile import RECURSION_LIMIT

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
