"""The reachable state graph of `spec/TaskArbiter.tla` on one model, as the model checker
tla-checker exports it (`--export-dot FILE --dot-mode full`): every state, with the value
of each variable, and every edge.

Two checks compare other state graphs with it: `proofs/graph_agreement.py` (the Z3
transition relation of `proofs/arbiter_induction.py`, edge for edge) and
`tests/conformance/test_arbiter_graph.py` (the Python arbiter driven through its API).
"""

from __future__ import annotations

import re
import subprocess
from dataclasses import dataclass
from pathlib import Path


@dataclass(frozen=True)
class SpecState:
    """One state of the spec: its variables, each function as a dict over the tasks."""
    status: dict[str, str]
    need: dict[str, frozenset[str]]
    holds: dict[str, frozenset[str]]
    order: dict[str, int]
    seen: dict[str, int]
    time: int
    jumped: bool


@dataclass(frozen=True)
class SpecGraph:
    states: dict[str, SpecState]        # the checker's node name -> its state
    edges: list[tuple[str, str]]        # (from, to), node names


class ExportError(Exception):
    """tla-checker did not export the graph (its output says why)."""


# one `key :> value` entry of a function printed as `(a :> x @@ b :> y)`
_ENTRY = re.compile(r'(\w+) :> ("[^"]*"|\{[^}]*\}|-?\d+)')
_NODE = re.compile(r'\s*(s\d+) \[label="(.*)"\];$')
_EDGE = re.compile(r"\s*(s\d+) -> (s\d+)")


def _entries(text: str) -> dict[str, str]:
    return dict(_ENTRY.findall(text))


def _strings(text: str) -> dict[str, str]:
    return {k: v.strip('"') for k, v in _entries(text).items()}


def _sets(text: str) -> dict[str, frozenset[str]]:
    out = {}
    for k, v in _entries(text).items():
        inner = v[1:-1].strip()
        out[k] = frozenset(x.strip() for x in inner.split(",")) if inner else frozenset()
    return out


def _ints(text: str) -> dict[str, int]:
    return {k: int(v) for k, v in _entries(text).items()}


def read_dot(text: str) -> SpecGraph:
    """The graph of a DOT file tla-checker wrote in its full mode (each node labelled
    `var=value` per line)."""
    states: dict[str, SpecState] = {}
    edges: list[tuple[str, str]] = []
    for line in text.splitlines():
        m = _NODE.match(line)
        if m:
            f = dict(p.split("=", 1) for p in m.group(2).replace('\\"', '"').split("\\n"))
            states[m.group(1)] = SpecState(
                _strings(f["status"]), _sets(f["need"]), _sets(f["holds"]), _ints(f["order"]),
                _ints(f["seen_"]), int(f["time_"]), f["jumped"] == "true")
            continue
        m = _EDGE.match(line)
        if m:
            edges.append((m.group(1), m.group(2)))
    return SpecGraph(states, edges)


def export_graph(spec_dir: Path, cfg_name: str, tla: Path, workdir: Path,
                 max_states: int = 5_000_000, timeout: float = 1800) -> SpecGraph:
    """Run tla-checker on the model `cfg_name` of `spec_dir` (its invariants and
    properties left out: only the graph is wanted) in `workdir`; the graph it exports."""
    cfg = (spec_dir / f"{cfg_name}.cfg").read_text()
    cfg = re.sub(r"^(INVARIANT|PROPERTY).*$", "", cfg, flags=re.M)
    for name in ("TaskArbiter.tla", "MCTaskArbiter.tla"):
        (workdir / name).write_text((spec_dir / name).read_text())
    (workdir / "G.cfg").write_text(cfg)
    proc = subprocess.run([str(tla), "MCTaskArbiter.tla", "--config", "G.cfg",
                           "--export-dot", "g.dot", "--dot-mode", "full",
                           "--max-states", str(max_states)], cwd=workdir,
                          capture_output=True, text=True, timeout=timeout)
    if proc.returncode != 0:
        raise ExportError(f"tla-checker failed on {cfg_name}:\n"
                          f"{proc.stdout[-2000:]}{proc.stderr[-2000:]}")
    return read_dot((workdir / "g.dot").read_text())
