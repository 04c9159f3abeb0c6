"""Trace validation: a run's arbiter events checked against spec/TaskArbiter.tla.

Each ``arbiter`` trace event (docs/trace.md) records, in order, the spec actions the
round took (``sequence``: task, action, resource set) and the state after the round.
:func:`replay_arbiter` re-enacts them from ``Init``: a ``PerceptUpdate`` per event, then
each action through the transcription in :mod:`teleor.runtime.arbiter`, whose enabling
conditions are the spec's.  It rejects the trace at the first action the spec does not
enable, at any event whose recorded state differs from the state the actions lead
to, and at any event whose ``uses`` (the resources each task's running robot actions use)
are not all held by that task (ResourceSafety).  The result is the sequence of spec states visited and the steps between them.

:func:`tlatools_job` turns that result into a ``tlatools check`` job (crate ``tlatools``):
the spec's own text, the constants (the tasks, their resources, and as ``Needs`` the
resource sets each task asked for), every state, and every step as an edge.  tlatools
then evaluates ``Init`` at the first state and ``Next`` at every edge, independently of
the Python code, so a step the spec does not permit fails there too.

The spec's task set is fixed; a trace in which tasks start or end mid-run is checked up to
the first such event, and the result says so.
"""

from __future__ import annotations

import json
import subprocess
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable

from teleor.runtime.arbiter import Arbiter, ArbiterError, Frozen

ACTIONS = {
    "RunStay": "run_stay", "RunLeave": "run_leave", "RunLeaveAndWait": "run_leave_and_wait",
    "WaitKeep": "wait_keep", "WaitChange": "wait_change", "Acquire": "acquire",
    "StopWaiting": "stop_waiting", "IdleStay": "idle_stay", "IdleEnter": "idle_enter",
    "IdleWait": "idle_wait",
}
WITH_SET = {"RunLeaveAndWait", "WaitChange", "Acquire", "IdleEnter", "IdleWait"}


class TraceRejected(Exception):
    """The trace is not a behaviour of the spec; ``update`` says where."""

    def __init__(self, update: object, message: str) -> None:
        super().__init__(f"update {update}: {message}")
        self.update = update
        self.message = message


@dataclass
class Replayed:
    tasks: list[str]
    resources: set[str] = field(default_factory=set)
    needs: dict[str, set[frozenset[str]]] = field(default_factory=dict)
    states: list[Frozen] = field(default_factory=list)
    edges: list[tuple[int, int, str]] = field(default_factory=list)
    updates: int = 0
    stopped_at: object = None       # the update at which tasks changed, if they did

    @property
    def steps(self) -> int:
        return len(self.edges)


def arbiter_events(lines: Iterable[str]) -> list[dict[str, Any]]:
    out = []
    for line in lines:
        line = line.strip()
        if line:
            ev = json.loads(line)
            if ev.get("event") == "arbiter":
                out.append(ev)
    return out


def replay_arbiter(events: list[dict[str, Any]]) -> Replayed:
    """Re-enact the arbiter events against the spec's actions; TraceRejected if the
    trace is not a behaviour of the spec."""
    if not events:
        raise TraceRejected(None, "the trace has no arbiter events")
    first = events[0]
    added = {t for t, a, _ in first.get("sequence", []) if a == "Add"}
    tasks = [t for t in first["tasks"] if t not in added]
    arb = Arbiter(tasks)
    out = Replayed(tasks=list(tasks), needs={t: set() for t in tasks})
    out.states.append(arb.freeze())
    index = {arb.freeze(): 0}

    def visit(label: str) -> None:
        s = arb.freeze()
        if s not in index:
            index[s] = len(out.states)
            out.states.append(s)
        out.edges.append((prev[0], index[s], label))
        prev[0] = index[s]

    prev = [0]
    for ev in events:
        upd = ev.get("update")
        seq = ev.get("sequence")
        if seq is None:
            raise TraceRejected(upd, "the event has no `sequence` of arbiter actions")
        if any(a in ("Add", "Remove") for _, a, _ in seq):
            out.stopped_at = upd
            break
        try:
            arb.percept_update()
        except ArbiterError as err:
            raise TraceRejected(upd, f"PerceptUpdate is not enabled: {err}") from None
        visit("PerceptUpdate")
        for t, action, res in seq:
            if t not in arb.status:
                raise TraceRejected(upd, f"{action} by unknown task {t}")
            method = ACTIONS.get(action)
            if method is None:
                raise TraceRejected(upd, f"`{action}` is not an action of the spec")
            try:
                if action in WITH_SET:
                    if not res:
                        raise TraceRejected(upd, f"{action}({t}) needs a resource set")
                    s = frozenset(res)
                    out.needs[t].add(s)
                    out.resources |= s
                    getattr(arb, method)(t, s)
                else:
                    getattr(arb, method)(t)
            except ArbiterError as err:
                what = f"{action}({t}{', {' + ', '.join(res) + '}' if res else ''})"
                raise TraceRejected(upd, f"{what} is not enabled: {err}") from None
            visit(f"{action}({t})")
        bad = arb.check_invariants()
        if bad:
            raise TraceRejected(upd, "; ".join(bad))
        unsafe = _unsafe(ev, arb)
        if unsafe:
            raise TraceRejected(upd, unsafe)
        if ev.get("tasks") != arb.describe():
            raise TraceRejected(upd, f"the recorded state {json.dumps(ev.get('tasks'))} is not "
                                     f"the state its actions lead to "
                                     f"{json.dumps(arb.describe())}")
        out.updates += 1
    return out


def _unsafe(ev: dict[str, Any], arb: Arbiter) -> str | None:
    """The safety invariant on a recorded event (its ``uses``: the resources each task's
    running robot actions use): no robot action with a resource argument runs for a task
    that does not hold that resource.  Events without ``uses`` are not checked."""
    for t, used in sorted((ev.get("uses") or {}).items()):
        held = arb.holds.get(t, frozenset())
        missing = sorted(set(used) - set(held))
        if missing:
            acts = ", ".join(ev.get("acting", {}).get(t, []))
            return (f"ResourceSafety: {t} runs {acts or 'robot actions'} without holding "
                    f"{', '.join(missing)}")
    return None


# ---- tlatools
SCHEMA_SET = {"kind": "set", "of": {"kind": "str"}}


def _state_json(s: Frozen) -> dict[str, Any]:
    rows, time_, jumped = s
    return {
        "status": {str(t): st for t, st, *_ in rows},
        "need": {str(t): sorted(map(str, nd)) for t, _, nd, *_ in rows},
        "holds": {str(t): sorted(map(str, hd)) for t, _, _, hd, *_ in rows},
        "order": {str(t): od for t, _, _, _, od, _ in rows},
        "time_": time_,
        "seen_": {str(t): sn for t, *_, sn in rows},
        "jumped": jumped,
    }


def tlatools_job(r: Replayed, spec_text: str) -> dict[str, Any]:
    """The ``tlatools check`` job: does the replayed run refine the spec?"""
    str_map = {"kind": "map", "of": {"kind": "str"}}
    int_map = {"kind": "map", "of": {"kind": "int"}}
    set_map = {"kind": "map", "of": SCHEMA_SET}
    needs = {t: sorted(sorted(s) for s in r.needs[t]) or [sorted(r.resources)[:1]]
             for t in r.tasks}
    return {
        "spec": spec_text,
        "constants": {
            "Tasks": {"value": sorted(r.tasks), "schema": SCHEMA_SET},
            "Resources": {"value": sorted(r.resources), "schema": SCHEMA_SET},
            "Needs": {"value": needs,
                      "schema": {"kind": "map", "of": {"kind": "set", "of": SCHEMA_SET}}},
        },
        "schema": {"status": str_map, "need": set_map, "holds": set_map, "order": int_map,
                   "time_": {"kind": "int"}, "seen_": int_map, "jumped": {"kind": "bool"}},
        "states": [_state_json(s) for s in r.states],
        "edges": [[a, b, label] for a, b, label in r.edges],
    }


@dataclass
class Verdict:
    ok: bool
    detail: str
    report: dict[str, Any]


def run_tlatools(job: dict[str, Any], binary: str | Path) -> Verdict:
    """Ask ``tlatools check`` whether the job's graph refines the spec."""
    proc = subprocess.run([str(binary), "check"], input=json.dumps(job), text=True,
                          capture_output=True, timeout=600)
    try:
        report = json.loads(proc.stdout)
    except json.JSONDecodeError:
        report = {"raw": proc.stdout}
    detail = str(report.get("detail", "")) or proc.stderr.strip() or proc.stdout.strip()
    if proc.returncode == 2:
        raise RuntimeError(f"tlatools could not check the job: {detail}")
    return Verdict(proc.returncode == 0, detail, report)
