"""The pipeline's layers (docs/architecture.md): every module imports only its own layer
and the layers below it, at top level, inside functions and under TYPE_CHECKING alike.

    base      teleor.diagnostics, teleor.validate, teleor.frozen, teleor.palette
    lang      teleor.lang
    model     teleor.model                  (the one semantic model of a program)
    check     teleor.check                  logic  teleor.logic   (side by side)
    runtime   teleor.runtime
    net       teleor.net
    tools     teleor.api, facts, shell, plot, plugins, tasks, view, cli, __init__, __main__
    sim2d     sim2d                         (teleor never imports it: a plugin)
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

LAYERS: dict[str, int] = {
    "teleor.diagnostics": 0, "teleor.validate": 0, "teleor.frozen": 0, "teleor.palette": 0,
    "teleor.lang": 1,
    "teleor.model": 2,
    "teleor.check": 3, "teleor.logic": 3,
    "teleor.runtime": 4,
    "teleor.net": 5,
    "teleor": 6,                      # the tools: api, facts, shell, plot, plugins, cli, ...
    "sim2d": 7,
}
SIDE_BY_SIDE = {("teleor.check", "teleor.logic"), ("teleor.logic", "teleor.check")}


def layer_of(module: str) -> str | None:
    """The layer a dotted module name belongs to (None: not ours)."""
    best = None
    for name in LAYERS:
        if module == name or module.startswith(name + "."):
            if best is None or len(name) > len(best):
                best = name
    return best


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def imports(path: Path) -> set[str]:
    """Every module a file names in an import, wherever the import sits (relative imports
    resolved against the file's package)."""
    mod = module_name(path)
    package = mod if path.name == "__init__.py" else mod.rpartition(".")[0]
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[:len(package.split(".")) - node.level + 1]
                base = ".".join(anchor + ([base] if base else []))
            # `from teleor import diagnostics` imports teleor.diagnostics, not the tools
            out.update(f"{base}.{a.name}" for a in node.names)
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
    return out


def sources() -> list[Path]:
    return sorted(p for d in ("teleor", "sim2d") for p in (ROOT / d).rglob("*.py"))


def violations() -> list[str]:
    bad = []
    for path in sources():
        me = layer_of(module_name(path))
        assert me is not None, path
        for target in imports(path):
            other = layer_of(target)
            if other is None or other == me:
                continue
            if (me, other) in SIDE_BY_SIDE:
                bad.append(f"{module_name(path)} imports {target} (check and logic are "
                           "side by side: neither uses the other)")
            elif LAYERS[other] > LAYERS[me]:
                bad.append(f"{module_name(path)} imports {target}, a layer above it")
    return bad


def test_every_module_imports_only_the_layers_below_it() -> None:
    assert violations() == []


def test_every_source_file_has_a_layer() -> None:
    assert all(layer_of(module_name(p)) is not None for p in sources())


@pytest.mark.parametrize("name,expect", [
    ("teleor.runtime.agent", "teleor.runtime"), ("teleor.cli", "teleor"),
    ("teleor.model.keys", "teleor.model"), ("sim2d.world", "sim2d"), ("os.path", None),
])
def test_layer_of_names_the_longest_matching_layer(name: str, expect: str | None) -> None:
    assert layer_of(name) == expect


def test_an_arrow_back_up_is_found(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The check itself: a logic module that imports the runtime (inside a function) is
    reported.  The probe is a file of its own, read as if it were teleor/logic/_probe.py."""
    probe = tmp_path / "_probe.py"
    probe.write_text("def f() -> None:\n    from teleor.runtime import agent\n",
                     encoding="utf-8")
    monkeypatch.setattr("tests.test_layering.sources", lambda: [probe])
    monkeypatch.setattr("tests.test_layering.module_name",
                        lambda path: "teleor.logic._probe" if path == probe else "")
    found = violations()
    assert found and "a layer above it" in found[0]
