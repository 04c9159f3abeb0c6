"""Trace validation: a run's arbiter events checked against spec/TaskArbiter.tla.

Each ``arbiter`` trace event (docs/trace.md) records, in order, the spec actions the
round took (``sequence``: task, action, resource set) and the state after the round.
:func:`replay_arbiter` re-enacts them from ``Init`` with :class:`SpecMachine`, an
interpreter of the spec's actions written from the TLA+ text (it does not use
:mod:`teleor.runtime.arbiter`, the implementation under test): a ``PerceptUpdate`` per
round event, then each action, its enabling condition evaluated as the spec states it.
Task start, kill, failure and normal end (``Start``, ``Kill``, ``Fail``, ``End``) are spec
actions too: a marker for a task that is not live (or already live, for ``Start``) is
rejected.  The replay rejects the trace at the first action the spec does not enable, at
any resource set the task may never ask for, at any state breaking a safety invariant,
at any event whose recorded state differs from the state the actions lead to, and at any
event whose ``uses`` (the resources each task's running robot actions use) are not all
held by that task (ResourceSafety).

The resource sets a task may ask for (the spec's ``Needs``) come from the program
(:func:`program_needs`: every task-atomic procedure's resource-typed parameters, over the
values of their declared types); without a program they are taken from the trace itself,
which cannot catch a grant of a set the program never asks for.

:func:`tlatools_job` turns the replay into a ``tlatools check`` job (crate ``tlatools``):
the spec's own text, the constants, every state and every step as an edge.  tlatools
then evaluates ``Init`` at the first state and ``Next`` at every edge, independently of
the Python code.
"""

from __future__ import annotations

import itertools
import json
import subprocess
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable

RESPONSES = {"RunStay", "RunLeave", "WaitKeep", "WaitChange", "Acquire", "StopWaiting",
             "IdleStay", "IdleEnter", "IdleWait"}
WITH_SET = {"WaitChange", "Acquire", "IdleEnter", "IdleWait"}
LIFECYCLE = {"Start", "End", "Kill", "Fail"}
BETWEEN_ROUNDS = {"Start", "Kill"}          # what an event outside a round may record
LEGACY = {"Add": "Start", "Remove": "Kill"}  # round-1 names of the markers

RSet = frozenset[str]
# a spec state: per task (sorted) status, need, holds, order, seen_; time_; jumped
SpecFrozen = tuple[tuple[tuple[str, str, RSet, RSet, int, int], ...], int, bool]


class TraceRejected(Exception):
    """The trace is not a behaviour of the spec; ``update`` says where."""

    def __init__(self, update: object, message: str) -> None:
        super().__init__(f"update {update}: {message}")
        self.update = update
        self.message = message


class NotEnabled(Exception):
    """The spec does not enable the action in this state."""


# ---------------------------------------------------------------- the spec's actions
class SpecMachine:
    """spec/TaskArbiter.tla's variables over the whole task set (``absent`` included) and
    its actions, each with the enabling condition the spec gives it."""

    def __init__(self, tasks: Iterable[str], live: Iterable[str],
                 needs: dict[str, set[RSet]] | None,
                 overlap: set[tuple[str, str]] | None = None) -> None:
        self.tasks = sorted(set(tasks))
        live_set = set(live)
        self.needs = needs
        self.overlap = overlap or set()
        self.status = {t: ("idle" if t in live_set else "absent") for t in self.tasks}
        self.need: dict[str, RSet] = {t: frozenset() for t in self.tasks}
        self.holds: dict[str, RSet] = {t: frozenset() for t in self.tasks}
        self.order = {t: 0 for t in self.tasks}
        self.time_ = 0
        self.seen_ = {t: 0 for t in self.tasks}
        self.jumped = False

    # -- helpers, as the spec defines them
    def _waiting(self) -> list[str]:
        return [t for t in self.tasks if self.status[t] == "waiting"]

    def _in_use(self) -> RSet:
        return frozenset(r for t in self.tasks for r in self.holds[t])

    def _earlier(self, t: str) -> list[str]:
        return [e for e in self.tasks if 0 < self.order[e] < self.order[t]]

    def _clash(self, a: RSet, b: RSet) -> bool:
        return any(x == y or (x, y) in self.overlap for x in a for y in b)

    def _responded(self, t: str) -> bool:
        return self.seen_[t] == self.time_

    def _can_acquire(self, t: str, s: RSet) -> bool:
        return not self._clash(s, self._in_use()) and \
            not any(self._clash(self.need[e], s) for e in self._earlier(t))

    def _can_enter(self, s: RSet) -> bool:
        return not self._clash(s, self._in_use()) and \
            not any(self._clash(self.need[w], s) for w in self._waiting())

    def _may_respond(self, t: str) -> str | None:
        """None if t may respond now, else why not."""
        st = self.status[t]
        if st == "absent":
            return f"{t} is not live"
        if self._responded(t):
            return f"{t} has already responded to this update"
        if st == "waiting":
            late = [r for r in self.tasks if self.status[r] in ("running", "idle")
                    and not self._responded(r)]
            if late:
                return f"{t} waits, and running or idle {', '.join(late)} has not responded"
            early = [e for e in self._earlier(t) if not self._responded(e)]
            if early:
                return f"{t} waits, and {', '.join(early)} has waited longer and not responded"
        if st == "left":
            early = [w for w in self._waiting() if not self._responded(w)]
            if early:
                return f"{t} left its call, and waiting {', '.join(early)} has not responded"
        return None

    def _join(self, t: str) -> None:
        self.order[t] = len(self._waiting()) + 1

    def _leave(self, t: str) -> None:
        ot = self.order[t]
        for u in self.tasks:
            self.order[u] = 0 if u == t else (self.order[u] - 1 if self.order[u] > ot
                                               else self.order[u])

    # -- the actions
    def percept_update(self) -> None:
        late = [t for t in self.tasks if self.status[t] != "absent" and not self._responded(t)]
        if late:
            raise NotEnabled(f"{', '.join(late)} has not responded to the last update")
        self.time_ = 1 - self.time_

    def step(self, action: str, t: str, s: RSet | None) -> None:
        """Take ``action`` for ``t`` (with resource set ``s``); NotEnabled if the spec does
        not enable it."""
        if t not in self.status:
            raise NotEnabled(f"there is no task {t}")
        st = self.status[t]
        if action == "Start":
            if st != "absent":
                raise NotEnabled(f"{t} is live already")
            self.status[t] = "idle"
            self.seen_[t] = self.time_
            return
        if action in ("End", "Kill", "Fail"):
            if st == "absent":
                raise NotEnabled(f"{t} is not live")
            if action == "End":
                why = self._may_respond(t)
                if why:
                    raise NotEnabled(why)
            if st == "waiting":
                self._leave(t)
            self.status[t], self.need[t], self.holds[t] = "absent", frozenset(), frozenset()
            self.order[t] = 0
            self.seen_[t] = 0
            return
        why = self._may_respond(t)
        if why:
            raise NotEnabled(why)
        if action in WITH_SET:
            if not s:
                raise NotEnabled(f"{action} needs a non-empty resource set")
            if self.needs is not None and s not in self.needs.get(t, set()):
                raise NotEnabled(f"{{{', '.join(sorted(s))}}} is not a resource set {t} "
                                 f"may ask for (Needs[{t}])")
        want = {"RunStay": ("running",), "RunLeave": ("running",), "WaitKeep": ("waiting",),
                "WaitChange": ("waiting",), "Acquire": ("waiting",), "StopWaiting": ("waiting",),
                "IdleStay": ("idle", "left"), "IdleEnter": ("idle", "left"),
                "IdleWait": ("idle", "left")}[action]
        if st not in want:
            raise NotEnabled(f"{t} is {st}, not {' or '.join(want)}")
        if action == "RunStay":
            pass
        elif action == "RunLeave":
            self.status[t], self.need[t], self.holds[t] = "left", frozenset(), frozenset()
            return                      # no Respond: it responds again after the waiters
        elif action == "WaitKeep":
            if self._can_acquire(t, self.need[t]):
                raise NotEnabled(f"{t} can acquire what it waits for, so must")
        elif action == "WaitChange":
            assert s is not None
            if s == self.need[t]:
                raise NotEnabled("not a change of needs")
            if self._can_acquire(t, s):
                raise NotEnabled(f"{t} can acquire its new needs, so must")
            self.need[t] = s
        elif action == "Acquire":
            assert s is not None
            if not self._can_acquire(t, s):
                raise NotEnabled(f"{t} may not acquire {{{', '.join(sorted(s))}}}: it clashes "
                                 "with a resource in use or a longer waiter's needs")
            jump = any(self.status[e] == "waiting" for e in self._earlier(t))
            self._leave(t)
            self.status[t], self.need[t], self.holds[t] = "running", s, s
            self.jumped = self.jumped or jump
        elif action == "StopWaiting":
            self._leave(t)
            self.status[t], self.need[t] = "idle", frozenset()
        elif action == "IdleStay":
            self.status[t] = "idle"
        elif action == "IdleEnter":
            assert s is not None
            if not self._can_enter(s):
                raise NotEnabled(f"{t} may not enter with {{{', '.join(sorted(s))}}}: it "
                                 "clashes with a resource in use or a waiter's needs")
            self.status[t], self.need[t], self.holds[t] = "running", s, s
        elif action == "IdleWait":
            assert s is not None
            if self._can_enter(s):
                raise NotEnabled(f"{t} could enter with {{{', '.join(sorted(s))}}}, so must")
            self._join(t)
            self.status[t], self.need[t] = "waiting", s
        self.seen_[t] = self.time_

    # -- the safety invariants, and the state as the trace records it
    def violations(self) -> list[str]:
        bad = []
        for i, a in enumerate(self.tasks):
            for b in self.tasks[i + 1:]:
                if self._clash(self.holds[a], self.holds[b]):
                    bad.append(f"MutualExclusion: {a} and {b} hold clashing resources")
        for t in self.tasks:
            st = self.status[t]
            if st != "running" and self.holds[t]:
                bad.append(f"NoHoldAndWait: {st} {t} holds resources")
            if (self.order[t] == 0) != (st != "waiting"):
                bad.append(f"WaitOrderOK: {st} {t} has place {self.order[t]}")
        ranks = sorted(self.order[t] for t in self._waiting())
        if ranks != list(range(1, len(ranks) + 1)):
            bad.append(f"WaitOrderOK: places {ranks}")
        return bad

    def describe(self) -> dict[str, dict[str, object]]:
        return {t: {"status": self.status[t], "holds": sorted(self.holds[t]),
                    "need": sorted(self.need[t]), "order": self.order[t]}
                for t in self.tasks if self.status[t] != "absent"}

    def freeze(self) -> SpecFrozen:
        rows = tuple((t, self.status[t], self.need[t], self.holds[t], self.order[t],
                      self.seen_[t]) for t in self.tasks)
        return rows, self.time_, self.jumped


# ---------------------------------------------------------------- the program's Needs
def program_needs(path: str | Path) -> tuple[set[RSet], set[tuple[str, str]]]:
    """The resource sets the program's task-atomic calls may need (each resource-typed
    parameter over the values of its declared type), and the pairs of distinct resources
    its ``overlapping_resources`` relation makes clash (asked of one-element lists,
    against the program's initial beliefs).  ValueError if the program does not load or a type's values cannot be
    listed."""
    from teleor.lang import ast as A
    from teleor.lang.parser import parse_file, parse_query
    from teleor.logic.solve import Query
    from teleor.logic.terms import term_text
    from teleor.runtime.beliefs import BeliefStore
    from teleor.runtime.evaluator import Program

    res = parse_file(str(path))
    if not res.ok or res.program is None:
        first = next((d for d in res.diagnostics if d.is_error), None)
        raise ValueError(f"{path} does not load: {first.message if first else 'errors'}")
    prog = Program(res.program)
    types = {it.name: it for it in res.program.items if isinstance(it, A.TypeDef)}

    def values(name: str, seen: frozenset[str] = frozenset()) -> set[str]:
        if name in seen:
            raise ValueError(f"type {name} is defined in terms of itself")
        td = types.get(name)
        if td is None:
            return {name}           # an atom of an enumeration
        if isinstance(td.body, A.Range):
            return {str(i) for i in range(td.body.lo, td.body.hi + 1)}
        out: set[str] = set()
        for item in td.body.items:
            if not isinstance(item, A.TypeName):
                raise ValueError(f"the values of type {name} cannot be listed")
            out |= values(item.name, seen | {name})
        return out

    if prog.implicit_resource:
        return {frozenset({"$agent"})}, set()
    decls = {(it.name, len(it.params)): it for it in res.program.items
             if isinstance(it, A.Decl) and it.params is not None
             and it.kind in ("tel", "tel_atomic", "tel_start")}
    sets: set[RSet] = set()
    for key, positions in sorted(prog.atomic.items()):
        decl = decls.get(key)
        if decl is None or decl.params is None or not positions:
            continue
        choices = []
        for i in positions:
            ty = decl.params[i].type
            if not isinstance(ty, A.TypeName):
                raise ValueError(f"{key[0]}'s parameter {i + 1} has a type whose values "
                                 "cannot be listed")
            choices.append(sorted(values(ty.name)))
        for combo in itertools.product(*choices):
            sets.add(frozenset(combo))
    overlap: set[tuple[str, str]] = set()
    defined = any(isinstance(it, A.RelRule) and isinstance(it.head, A.Call)
                  and it.head.name == "overlapping_resources" for it in res.program.items)
    if defined:
        resources = sorted({r for s in sets for r in s})
        # asked of the program's own initial beliefs (its dyn facts), as the agent starts
        snap = BeliefStore(prog.ast, *prog.db.initial_facts()).snapshot()
        for a in resources:
            for b in resources:
                if a != b and Query(prog.db, parse_query(
                        f"overlapping_resources([{a}], [{b}])")).holds(snap, snap.globals):
                    overlap |= {(a, b), (b, a)}
        _ = term_text
    return sets, overlap


# ---------------------------------------------------------------- replay
@dataclass
class Replayed:
    tasks: list[str]
    live: list[str] = field(default_factory=list)          # live at Init
    resources: set[str] = field(default_factory=set)
    needs: dict[str, set[RSet]] = field(default_factory=dict)
    overlap: set[tuple[str, str]] = field(default_factory=set)
    needs_from_program: bool = False
    states: list[SpecFrozen] = field(default_factory=list)
    edges: list[tuple[int, int, str]] = field(default_factory=list)
    updates: int = 0
    lifecycle: int = 0                                      # Start/End/Kill/Fail steps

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


def _sequence(ev: dict[str, Any], upd: object) -> list[tuple[str, str, RSet | None]]:
    seq = ev.get("sequence")
    if not isinstance(seq, list):   # bad input, not a behaviour the spec rejects
        raise ValueError(f"update {upd}: the event has no `sequence` of arbiter actions")
    out = []
    for entry in seq:
        if not isinstance(entry, list) or len(entry) != 3:
            raise ValueError(f"update {upd}: `{json.dumps(entry)}` is not "
                             "[task, action, resources]")
        t, action, res = entry
        action = LEGACY.get(action, action)
        if action not in RESPONSES | LIFECYCLE:
            raise TraceRejected(upd, f"`{action}` is not an action of the spec")
        if res is not None and not (isinstance(res, list) and all(isinstance(r, str)
                                                                   for r in res)):
            raise ValueError(f"update {upd}: the resources of {action}({t}) are not a list "
                             "of names")
        out.append((str(t), action, None if res is None else frozenset(res)))
    return out


def replay_arbiter(events: list[dict[str, Any]], needs: set[RSet] | None = None,
                   overlap: set[tuple[str, str]] | None = None) -> Replayed:
    """Re-enact the arbiter events against the spec's actions; TraceRejected if the
    trace is not a behaviour of the spec.  ``needs``: the resource sets every task may ask
    for (from :func:`program_needs`); None takes them from the trace."""
    if not events:
        raise TraceRejected(None, "the trace has no arbiter events")
    seqs = [_sequence(ev, ev.get("update")) for ev in events]
    # live at Init: the tasks the first event mentions other than by starting them (every
    # live task responds in every round, so a task first mentioned later was not live)
    first_mention: dict[str, tuple[int, str]] = {}
    for k, (ev, seq) in enumerate(zip(events, seqs)):
        for t, action, _ in seq:
            first_mention.setdefault(t, (k, action))
        for t in (ev.get("tasks") or {}):
            first_mention.setdefault(str(t), (k, "state"))
    names = sorted(first_mention)
    live0 = [t for t in names if first_mention[t][0] == 0 and first_mention[t][1] != "Start"]
    if needs is not None:
        table = {t: set(needs) for t in names}
    else:
        table = {t: set() for t in names}
        for seq in seqs:
            for t, action, s in seq:
                if action in WITH_SET and s:
                    table[t].add(s)
    out = Replayed(tasks=names, live=live0, needs=table, overlap=set(overlap or ()),
                   needs_from_program=needs is not None)
    out.resources = {r for v in table.values() for s in v for r in s}
    m = SpecMachine(names, live0, table, overlap)
    index = {m.freeze(): 0}
    out.states.append(m.freeze())
    prev = 0

    def visit(label: str) -> None:
        nonlocal prev
        s = m.freeze()
        if s not in index:
            index[s] = len(out.states)
            out.states.append(s)
        out.edges.append((prev, index[s], label))
        prev = index[s]

    for ev, seq in zip(events, seqs):
        upd = ev.get("update")
        between = bool(seq) and not ev.get("steps") and all(a in BETWEEN_ROUNDS
                                                            for _, a, _ in seq)
        if not between:
            try:
                m.percept_update()
            except NotEnabled as err:
                raise TraceRejected(upd, f"PerceptUpdate is not enabled: {err}") from None
            visit("PerceptUpdate")
        for t, action, s in seq:
            if action in WITH_SET and not s:
                raise TraceRejected(upd, f"{action}({t}) needs a resource set")
            try:
                m.step(action, t, s)
            except NotEnabled as err:
                what = f"{action}({t}{', {' + ', '.join(sorted(s)) + '}' if s else ''})"
                raise TraceRejected(upd, f"{what} is not enabled: {err}") from None
            visit(f"{action}({t})")
            out.lifecycle += action in LIFECYCLE
        bad = m.violations()
        if bad:
            raise TraceRejected(upd, "; ".join(bad))
        unsafe = _unsafe(ev, m)
        if unsafe:
            raise TraceRejected(upd, unsafe)
        if not between:
            late = [t for t in m.tasks if m.status[t] != "absent" and not m._responded(t)]
            if late:
                raise TraceRejected(upd, f"the update ends with {', '.join(late)} not having "
                                         "responded")
        if ev.get("tasks") != m.describe():
            raise TraceRejected(upd, f"the recorded state {json.dumps(ev.get('tasks'))} is not "
                                     f"the state its actions lead to {json.dumps(m.describe())}")
        out.updates += not between
    return out


def _unsafe(ev: dict[str, Any], m: SpecMachine) -> str | None:
    """The safety invariant on a recorded event (its ``uses``: the resources each task's
    running robot actions use): no robot action with a resource argument runs for a task
    that does not hold that resource.  Events without ``uses`` are not checked."""
    for t, used in sorted((ev.get("uses") or {}).items()):
        held = m.holds.get(str(t), frozenset())
        missing = sorted(set(used) - set(held))
        if missing:
            acts = ", ".join(ev.get("acting", {}).get(t, []))
            return (f"ResourceSafety: {t} runs {acts or 'robot actions'} without holding "
                    f"{', '.join(missing)}")
    return None


# ---- tlatools
SCHEMA_SET = {"kind": "set", "of": {"kind": "str"}}


def _state_json(s: SpecFrozen) -> dict[str, Any]:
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
    resources = sorted(r.resources) or ["$none"]
    needs = {t: sorted(sorted(s) for s in r.needs[t]) for t in r.tasks}
    overlap = sorted({(a, a) for a in resources} | set(r.overlap))
    return {
        "spec": spec_text,
        "constants": {
            "Tasks": {"value": sorted(r.tasks), "schema": SCHEMA_SET},
            "Resources": {"value": resources, "schema": SCHEMA_SET},
            "Needs": {"value": needs,
                      "schema": {"kind": "map", "of": {"kind": "set", "of": SCHEMA_SET}}},
            "Overlap": {"value": [list(p) for p in overlap],
                        "schema": {"kind": "set", "of": {"kind": "seq", "of": {"kind": "str"}}}},
            "Dynamic": {"value": sorted(r.tasks), "schema": SCHEMA_SET},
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
