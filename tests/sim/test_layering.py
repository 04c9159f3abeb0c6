"""sim2d's layering: its modules import one another without a cycle (the arm talks to the
world through a protocol, not by importing it), and teleor never imports sim2d except
through its one plugin entry (``teleor run``'s arguments and runner come from the
``teleor.commands`` entry point that sim2d declares)."""

from __future__ import annotations

import ast
import importlib
import subprocess
import sys
from pathlib import Path

import pytest

from tests.conftest import ROOT

SIM2D = ROOT / "sim2d"
TELEOR = ROOT / "teleor"


def _module_name(path: Path) -> str:
    rel = path.relative_to(ROOT).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _imports(path: Path) -> list[tuple[str, int]]:
    """Every module ``path`` imports, anywhere in it (at the top, under TYPE_CHECKING, or
    inside a function), with the line: ``from sim2d import x`` counts as ``sim2d.x``."""
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    out: list[tuple[str, int]] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(a.name, node.lineno) for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.append((node.module, node.lineno))
            out += [(f"{node.module}.{a.name}", node.lineno) for a in node.names]
    return out


def _sim2d_graph() -> dict[str, set[str]]:
    modules = {_module_name(p): p for p in sorted(SIM2D.glob("*.py"))}
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        graph[name] = {m for m, _ in _imports(path) if m in modules and m != name
                       and m != "sim2d"}
    return graph


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """A cycle of ``graph`` (its modules in order, the first repeated last), or None."""
    state: dict[str, int] = {}          # 1: on the current path, 2: done
    path: list[str] = []

    def visit(n: str) -> list[str] | None:
        state[n] = 1
        path.append(n)
        for m in sorted(graph[n]):
            if state.get(m) == 1:
                return path[path.index(m):] + [m]
            if m not in state:
                found = visit(m)
                if found:
                    return found
        path.pop()
        state[n] = 2
        return None
    for n in sorted(graph):
        if n not in state:
            found = visit(n)
            if found:
                return found
    return None


def test_the_cycle_finder_finds_cycles() -> None:
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b"}, "b": set(), "c": {"a", "b"}}) is None


def test_sim2d_modules_import_each_other_without_a_cycle() -> None:
    graph = _sim2d_graph()
    assert "sim2d.arm" in graph and "sim2d.world" in graph["sim2d.two_arm"]
    assert _cycle(graph) is None, " -> ".join(_cycle(graph) or [])
    # the arm knows the world only through its Workspace protocol
    assert "sim2d.world" not in graph["sim2d.arm"]
    assert "sim2d.arm" in graph["sim2d.world"]


@pytest.mark.parametrize("name", sorted(_module_name(p) for p in SIM2D.glob("*.py")
                                        if p.stem not in ("window",)))
def test_every_sim2d_module_imports(name: str) -> None:
    # window needs pygame, an optional dependency (teleor run --view)
    assert importlib.import_module(name).__name__ == name


def test_teleor_does_not_import_sim2d() -> None:
    found = [f"{p.relative_to(ROOT)}:{line}: {m}"
             for p in sorted(TELEOR.rglob("*.py"))
             for m, line in _imports(p) if m == "sim2d" or m.startswith("sim2d.")]
    assert found == []


def test_teleor_help_and_check_do_not_load_the_simulator() -> None:
    code = ("import sys, contextlib, io\n"
            "from teleor.cli import main\n"
            "for argv in (['--help'], ['check', 'examples/towers_two_arm.tr'],\n"
            "             ['trace', '--help']):\n"
            "    with contextlib.redirect_stdout(io.StringIO()):\n"
            "        try:\n"
            "            main(argv)\n"
            "        except SystemExit:\n"
            "            pass\n"
            "print(sorted(m for m in sys.modules if m.split('.')[0] in ('sim2d', 'pymunk')))\n")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


def test_teleor_run_help_still_lists_the_simulator_options() -> None:
    out = subprocess.run([sys.executable, "-m", "teleor", "run", "--help"], cwd=ROOT,
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    for option in ("--world", "--profile", "--layout", "--disturb", "--max-sim-time"):
        assert option in out.stdout


def test_a_command_no_package_provides_is_a_usage_error_not_a_traceback(
        capsys: pytest.CaptureFixture[str]) -> None:
    import argparse

    from teleor.plugins import PluginError, command, defer_arguments
    with pytest.raises(PluginError, match="no installed package provides `teleor nope`"):
        command("nope")
    ap = argparse.ArgumentParser(prog="teleor")
    sub = ap.add_subparsers(dest="command")
    defer_arguments(sub.add_parser("nope"), "nope")
    with pytest.raises(SystemExit) as exit_:
        ap.parse_args(["nope", "x"])
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert "teleor nope: error: no installed package provides `teleor nope`" in err
    assert "Traceback" not in err
