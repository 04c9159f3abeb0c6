from __future__ import annotations

import sys
from pathlib import Path

import pytest

from teleor.lang import ast as A
from teleor.lang import parser
from teleor.logic.compile import RECURSION_LIMIT

# the engine raises the limit when it loads a program; do it once, up front, so that
# hypothesis does not warn that the limit changed during a test
sys.setrecursionlimit(max(sys.getrecursionlimit(), RECURSION_LIMIT))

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
