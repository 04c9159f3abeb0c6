"""The stages import downwards only: lang -> logic -> runtime.  The runtime builds terms
through the logic stage (teleor.logic.ground), never through teleor.facts, which reads facts
files into a BeliefStore and so sits above the runtime."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent.parent / "teleor"


def imports(path: Path) -> set[str]:
    """Every module a file imports, at top level or inside a function."""
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and node.module:
            out.add(node.module)
            out.update(f"{node.module}.{a.name}" for a in node.names)
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
    return out


def offenders(stage: str, forbidden: tuple[str, ...]) -> list[str]:
    bad = []
    for path in sorted((ROOT / stage).glob("*.py")):
        for mod in imports(path):
            if any(mod == f or mod.startswith(f + ".") for f in forbidden):
                bad.append(f"{path.name} imports {mod}")
    return bad


def test_the_logic_stage_imports_nothing_of_the_runtime_or_the_tools() -> None:
    assert offenders("logic", ("teleor.runtime", "teleor.facts", "teleor.cli", "sim2d")) == []


def test_the_runtime_builds_terms_through_the_logic_stage() -> None:
    assert offenders("runtime", ("teleor.facts", "teleor.cli", "teleor.api", "sim2d",
                                 "teleor.net")) == []


def test_ground_terms_come_from_the_logic_stage() -> None:
    from teleor import facts
    from teleor.logic import ground
    assert facts.term_of is ground.term_of and facts.parse_term is ground.parse_term
