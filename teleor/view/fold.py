"""Trace events folded, one at a time, into what a view of the run shows.

The events are those of docs/trace.md (JSON objects: ``teleor trace --format jsonl``,
``teleor run --trace``, ``teleor agent --trace``, and the live stream of the browser view).
A :class:`Fold` keeps two things:

* the state after the events so far (:meth:`Fold.state`): each task (its call, status,
  place in the wait order, held and awaited resources, fired stack with each rule's number,
  text and bindings, its actions and which of them are durative actions it is running, its
  failure or kill, whether its goal holds), each resource (who holds it, who waits for it in
  wait order: the arbiter's state), the BeliefStore (percepts, remembered facts, globals,
  and what the last update changed), and the latest notes;
* the timeline of ``teleor plot`` (:meth:`Fold.timeline`; teleor/plot.py draws it): a
  lane per resource coloured by its holder, a lane per task (running, waiting with its
  place, idle, failed, killed), the times a task's fired rules changed, and marks (percept
  batches, rejected facts, disturbances, safety events, world faults, failures, kills).

The browser view's page (teleor/view/static/fold.js) folds the same events the same way,
and a test holds the two to the same results; a snapshot (:meth:`Fold.snapshot`) is this
fold's state and timeline in the form the page keeps, so a page that joins late, or falls
behind, starts from it.  :func:`problem` says why an event's fields are not as
docs/trace.md gives them (such an event is reported, never folded); folding never raises
for an event it accepts.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Callable, Iterable

JSON = dict[str, object]

MAX_NOTES = 50
"""Notes (world faults, warnings, hook notes, disturbances, ...) the state keeps, newest last."""

MAX_PERCEPT_MARKS = 20_000
"""Percept-batch ticks the timeline keeps (the oldest go first; rejected ones stay)."""


# ---------------------------------------------------------------- reading JSON values
def _num(x: object) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _is_strs(x: object) -> bool:
    return isinstance(x, list) and all(isinstance(s, str) for s in x)


def _strs(x: object) -> list[str]:
    return [s for s in x if isinstance(s, str)] if isinstance(x, list) else []


def _list(x: object) -> list[object]:
    return list(x) if isinstance(x, list) else []


def _obj(x: object) -> JSON:
    return {str(k): v for k, v in x.items()} if isinstance(x, dict) else {}


def _int(x: object, default: int = 0) -> int:
    return x if isinstance(x, int) and not isinstance(x, bool) else default


def _float(x: object) -> float:
    return float(x) if isinstance(x, (int, float)) and not isinstance(x, bool) else 0.0


def _text(x: object) -> str:
    return x if isinstance(x, str) else json.dumps(x)


def problem(ev: object) -> str | None:
    """Why ``ev`` is not a trace event a view can fold (None: it is).  Events of kinds a
    view does not read need only a kind and a numeric time."""
    if not isinstance(ev, dict) or not isinstance(ev.get("event"), str):
        return 'each line is a trace event: {"event": ..., "time": ...}'
    kind = ev["event"]
    if not _num(ev.get("time")):
        return f"a `{kind}` event without a numeric time"
    bad = f"this `{kind}` event's fields are not as docs/trace.md gives them"

    def opt_strs(key: str) -> bool:
        return key not in ev or _is_strs(ev[key])
    if kind == "round":
        stack = ev.get("stack", [])
        ok = (isinstance(ev.get("task"), str) and isinstance(stack, list)
              and all(isinstance(s, dict) and isinstance(s.get("call"), str)
                      and _int(s.get("rule"), -1) >= 0
                      and isinstance(s.get("bindings", {}), dict) for s in stack)
              and opt_strs("actions") and opt_strs("controls") and opt_strs("remember")
              and opt_strs("forget") and isinstance(ev.get("task_name"), (str, type(None)))
              and isinstance(ev.get("globals", {}), dict)
              and isinstance(ev.get("error"), (dict, str, type(None))))
        return None if ok else bad + " (task, stack, actions, controls, error)"
    if kind == "arbiter":
        tasks = ev.get("tasks")
        if not isinstance(tasks, dict):
            return "an arbiter event without `tasks` (docs/trace.md)"
        for name, st in tasks.items():
            if not (isinstance(st, dict) and isinstance(st.get("status", "idle"), str)
                    and _is_strs(st.get("holds", [])) and _is_strs(st.get("need", []))
                    and isinstance(st.get("order", 0), int)):
                return f"arbiter state of {name} is not an object of status, holds, need, order"
        seq = ev.get("sequence", [])
        if not (isinstance(seq, list) and all(isinstance(s, list) and len(s) == 3
                                              and isinstance(s[0], str) for s in seq)
                and isinstance(ev.get("failed", {}), dict)):
            return bad + " (sequence, failed)"
        return None
    if kind == "percepts":
        ok = opt_strs("facts") and isinstance(ev.get("rejected", []), list)
        return None if ok else bad + " (facts, rejected)"
    if kind == "store":
        ok = all(isinstance(p, dict) and _is_strs(p.get("add", []))
                 and _is_strs(p.get("remove", [])) for p in (ev.get("percepts"), ev.get("beliefs"))
                 ) and isinstance(ev.get("globals", {}), dict)
        return None if ok else bad + " (percepts, beliefs, globals)"
    if kind == "task":
        ok = isinstance(ev.get("task"), str) and ev.get("what") in ("start", "kill")
        return None if ok else bad + " (task, what)"
    if kind in ("hook", "beliefs"):
        ok = opt_strs("remember") and opt_strs("forget")
        return None if ok else bad + " (remember, forget)"
    return None


# ---------------------------------------------------------------- the state
@dataclass
class Frame:
    """One entry of a task's fired stack."""
    call: str
    rule: int
    bindings: dict[str, str]
    new: bool
    text: str | None
    line: int | None

    def json(self) -> JSON:
        return {"call": self.call, "rule": self.rule, "bindings": dict(self.bindings),
                "new": self.new, "text": self.text, "line": self.line}


@dataclass
class Task:
    call: str | None = None
    status: str = "idle"          # running, waiting, idle, failed, killed
    arbiter: str | None = None    # the arbiter's own status (None: no arbiter events)
    order: int = 0                # the place in the wait order (0: not waiting)
    holds: list[str] = field(default_factory=list)
    need: list[str] = field(default_factory=list)
    stack: list[Frame] = field(default_factory=list)
    actions: list[str] = field(default_factory=list)
    durative: list[str] = field(default_factory=list)
    error: dict[str, str] | None = None
    reason: str | None = None
    goal: bool = False
    cause: str | None = None
    round: float | None = None    # the time of its latest round

    def json(self) -> JSON:
        return {"call": self.call, "status": self.status, "arbiter": self.arbiter,
                "order": self.order, "holds": list(self.holds), "need": list(self.need),
                "stack": [f.json() for f in self.stack], "actions": list(self.actions),
                "durative": list(self.durative),
                "error": None if self.error is None else dict(self.error),
                "reason": self.reason, "goal": self.goal, "cause": self.cause,
                "round": self.round}


@dataclass
class Changed:
    """What the last update changed in the BeliefStore (all its store events)."""
    update: int | None = None
    time: float | None = None
    add: list[str] = field(default_factory=list)
    remove: list[str] = field(default_factory=list)
    globals: list[str] = field(default_factory=list)

    def json(self) -> JSON:
        return {"update": self.update, "time": self.time, "add": list(self.add),
                "remove": list(self.remove), "globals": list(self.globals)}


@dataclass
class Seg:
    """A timeline segment [t0, t1) (t1 None: to the end so far)."""
    t0: float
    t1: float | None
    value: str
    label: str = ""


@dataclass
class TimelineData:
    """:meth:`Fold.timeline_data`: every segment's end is a time (no open ends)."""
    start: float
    end: float
    multi: bool
    tasks: list[str]
    calls: dict[str, str]
    resources: dict[str, list[Seg]]
    lanes: dict[str, list[Seg]]
    rules: dict[str, list[float]]
    marks: list[tuple[float, str, str, str | None]]
    updates: int


@dataclass
class _Open:
    """The last arbiter event's state, which holds until the next one."""
    time: float
    tasks: dict[str, JSON]
    failed: list[str]
    acting: dict[str, bool]
    killed: list[str]


class Fold:
    """The state and the timeline of the events folded so far (see the module's text)."""

    def __init__(self) -> None:
        self.count = 0
        self.time: float | None = None
        self.update = 0
        self.multi = False
        self.order: list[str] = []          # the tasks, in the order they appeared
        self.tasks: dict[str, Task] = {}
        self.holder: dict[str, str | None] = {}
        self.waiters: dict[str, list[str]] = {}
        self.percepts: set[str] = set()
        self.beliefs: set[str] = set()
        self.globals: JSON = {}
        self.changed = Changed()
        self.exact = False                  # store events seen: the beliefs are exact
        self.notes: list[tuple[float, str]] = []
        self.summary: JSON | None = None
        # the timeline, as teleor plot builds it
        self._start: float | None = None
        self._end: float | None = None
        self._calls: dict[str, str] = {}
        self._lanes: dict[str, list[Seg]] = {}
        self._res: dict[str, list[Seg]] = {}
        self._rules: dict[str, list[float]] = {}
        self._marks: list[tuple[float, str, str, str | None]] = []
        self._percept_marks = 0
        self._updates = 0
        self._sig: dict[str, str] = {}
        self._acting: dict[str, bool] = {}
        self._failed_seen: set[str] = set()
        self._killed: set[str] = set()
        self._single: dict[str, tuple[float, str]] = {}
        self._open: _Open | None = None
        self._running: dict[str, list[str]] = {}

    # ------------------------------------------------------------------ folding
    def apply(self, ev: JSON) -> None:
        """Fold one event (one :func:`problem` accepts; others are ignored)."""
        if problem(ev) is not None:
            return
        self.count += 1
        kind = str(ev["event"])
        t = _float(ev["time"])
        if kind != "summary":
            self.time = t
        self._start = t if self._start is None else min(self._start, t)
        self._end = t if self._end is None else max(self._end, t)
        upd = ev.get("update")
        if isinstance(upd, int) and not isinstance(upd, bool):
            self.update = max(upd, self.update)
        handler = _HANDLERS.get(kind)
        if handler is not None:
            handler(self, ev, t)

    def apply_all(self, events: Iterable[JSON]) -> "Fold":
        for ev in events:
            self.apply(ev)
        return self

    def _task(self, name: str, call: str | None = None) -> Task:
        st = self.tasks.get(name)
        if st is None:
            st = self.tasks[name] = Task()
            self.order.append(name)
            self._lanes.setdefault(name, [])
            self._rules[name] = []
        if call and st.call is None:
            st.call = call
            self._calls.setdefault(name, call)
        return st

    def _note(self, t: float, text: str) -> None:
        self.notes.append((t, text))
        del self.notes[:-MAX_NOTES]

    def _mark(self, t: float, kind: str, text: str, task: str | None = None) -> None:
        self._marks.append((t, kind, text, task))
        if kind == "percepts":
            self._percept_marks += 1
            if self._percept_marks > 2 * MAX_PERCEPT_MARKS:
                times = [m[0] for m in self._marks if m[1] == "percepts"]
                first = times[-MAX_PERCEPT_MARKS]
                self._marks = [m for m in self._marks if m[1] != "percepts" or m[0] >= first]
                self._percept_marks = sum(1 for m in self._marks if m[1] == "percepts")

    # -- rounds
    def _round(self, ev: JSON, t: float) -> None:
        name = str(ev.get("task_name") or ev["task"])
        st = self._task(name, str(ev["task"]))
        old = st.stack
        stack: list[Frame] = []
        for depth, raw in enumerate(_list(ev.get("stack"))):
            e = _obj(raw)
            text = e.get("text")
            line = e.get("line")
            frame = Frame(str(e["call"]), _int(e["rule"]),
                          {k: _text(v) for k, v in _obj(e.get("bindings")).items()},
                          bool(e.get("new")), text if isinstance(text, str) else None,
                          _int(line) if isinstance(line, int) else None)
            if frame.text is None and depth < len(old) and old[depth].rule == frame.rule \
                    and old[depth].call == frame.call:
                frame.text, frame.line = old[depth].text, old[depth].line
            stack.append(frame)
        st.stack = stack
        actions = _strs(ev.get("actions"))
        st.actions = actions
        cause = ev.get("cause")
        st.cause = cause if isinstance(cause, str) else None
        st.round = t
        running = self._running.setdefault(name, [])
        for c in _strs(ev.get("controls")):
            _control(running, c, actions)
        err = ev.get("error")
        if err:
            running.clear()
            e = _obj(err)
            code = _text(e.get("code", "error")) if isinstance(err, dict) else _text(err)
            message = _text(e.get("message", "")) if isinstance(err, dict) else ""
            st.error = {"code": code, "message": message}
            st.reason = f"{code}: {message}" if message else code
            st.status = "failed"
        st.durative = [a for a in actions if a in running]
        st.goal = bool(not err and stack and stack[0].rule == 1)
        self._approx_beliefs(ev)
        if not self.exact:
            self.globals.update(_obj(ev.get("globals")))
        # the timeline
        sig = json.dumps([[f.call, f.rule, f.bindings] for f in stack], sort_keys=True)
        if stack and self._sig.get(name) != sig:
            self._rules[name].append(t)
        if stack:
            self._sig[name] = sig
        self._acting[name] = bool(actions)
        if err:
            self._mark(t, "failure", f"{name}: {st.error['code'] if st.error else ''}", name)
            self._failed_seen.add(name)
            self._single_status(name, t, "failed")
        elif not self.multi:
            self._single_status(name, t, "running" if actions else "idle")
            if st.status != "killed":
                st.status = "running" if actions else "idle"

    def _single_status(self, name: str, t: float, status: str) -> None:
        """A task's status in a trace without arbiter events: it holds from this round to
        the task's next one (a failure and a kill to the end)."""
        if self.multi:
            return
        prev = self._single.get(name)
        if prev is not None:
            t0, s0 = prev
            _add(self._lanes[name], t0, None if s0 in ("failed", "killed") else t, s0)
        self._single[name] = (t, status)

    # -- the arbiter
    def _arbiter(self, ev: JSON, t: float) -> None:
        if not self.multi:
            self.multi = True
            for lane in self._lanes.values():      # plot draws the arbiter's lanes alone
                lane.clear()
            self._single.clear()
        tasks = {name: _obj(st) for name, st in _obj(ev["tasks"]).items()}
        for name, st in tasks.items():
            task = self._task(name)
            status = _text(st.get("status", "idle"))
            task.arbiter = status
            task.order = _int(st.get("order"))
            task.holds = _strs(st.get("holds"))
            task.need = _strs(st.get("need"))
            task.status = "running" if status == "idle" and self._acting.get(name) else status
        for entry in map(_list, _list(ev.get("sequence"))):
            who, act = str(entry[0]), entry[1]
            if act in ("Kill", "Remove") and who not in tasks:
                self._kill(who, t)
            elif act in ("Start", "Add"):
                task = self._task(who)
                self._killed.discard(who)
                if task.status == "killed":
                    task.status = "idle"
        failed = _obj(ev.get("failed"))
        for name, why in failed.items():
            task = self._task(name)
            task.status, task.reason = "failed", _text(why)
            task.holds, task.need, task.durative = [], [], []
            if name not in self._failed_seen:
                self._failed_seen.add(name)
                self._mark(t, "failure", f"{name}: {_text(why)}", name)
        # the resources: who holds each, who waits for it (in wait order)
        for r in self.holder:
            self.holder[r], self.waiters[r] = None, []
        for name, st in tasks.items():
            for r in _strs(st.get("holds")):
                self.holder[r] = name
                self.waiters.setdefault(r, [])
            for r in _strs(st.get("need")):
                self.holder.setdefault(r, None)
                self.waiters.setdefault(r, [])
        waiting = sorted((_int(st.get("order")), name) for name, st in tasks.items()
                         if st.get("status") == "waiting")
        for _, name in waiting:
            for r in _strs(tasks[name].get("need")):
                self.waiters[r].append(name)
        # the timeline: the last state holds from its event to this one
        if self._open is not None:
            self._close(self._open, t, self._lanes, self._res)
        self._open = _Open(t, tasks, list(failed), dict(self._acting), sorted(self._killed))
        for st in tasks.values():
            for r in _strs(st.get("need")):
                self._res.setdefault(r, [])

    @staticmethod
    def _close(o: _Open, t1: float, lanes: dict[str, list[Seg]],
               res: dict[str, list[Seg]]) -> None:
        for name, st in o.tasks.items():
            status = _text(st.get("status", "idle"))
            if status == "idle" and o.acting.get(name):
                status = "running"          # acting outside any task_atomic call
            order = _int(st.get("order"))
            label = f"#{order}" if status == "waiting" and order else ""
            _add(lanes.setdefault(name, []), o.time, t1, status, label)
            for r in _strs(st.get("holds")):
                _add(res.setdefault(r, []), o.time, t1, name)
        for name in o.failed:
            if name not in o.tasks:
                _add(lanes.setdefault(name, []), o.time, t1, "failed")
        for name in o.killed:
            if name not in o.tasks and name not in o.failed:
                _add(lanes.setdefault(name, []), o.time, t1, "killed")

    def _kill(self, name: str, t: float) -> None:
        task = self._task(name)
        if task.status == "failed" and name in self._failed_seen:
            return
        task.status = "killed"
        task.holds, task.need, task.durative = [], [], []
        self._running.pop(name, None)
        if name not in self._killed:
            self._killed.add(name)
            self._mark(t, "killed", f"{name} killed", name)

    def _task_event(self, ev: JSON, t: float) -> None:
        name = str(ev["task"])
        call = ev.get("call")
        task = self._task(name, call if isinstance(call, str) and call else None)
        if ev["what"] == "kill":
            self._kill(name, t)
            self._single_status(name, t, "killed")
        else:
            self._killed.discard(name)
            task.status = "idle"
            self._single_status(name, t, "idle")

    # -- the BeliefStore
    def _percepts(self, ev: JSON, t: float) -> None:
        self._updates += 1
        rejected = ev.get("rejected")
        n = len(rejected) if isinstance(rejected, list) else 0
        self._mark(t, "rejected" if n else "percepts", f"{n} rejected" if n else "")
        if not self.exact:      # an old trace: the batch as given, less what was rejected
            bad = {_obj(r).get("fact") for r in rejected} if isinstance(rejected, list) else set()
            facts = {f for f in _strs(ev.get("facts")) if f not in bad}
            self._changed(ev, sorted(facts - self.percepts), sorted(self.percepts - facts), [])
            self.percepts = facts

    def _store(self, ev: JSON, t: float) -> None:
        self.exact = True
        p, b = _obj(ev["percepts"]), _obj(ev["beliefs"])
        self.percepts.difference_update(_strs(p.get("remove")))
        self.percepts.update(_strs(p.get("add")))
        self.beliefs.difference_update(_strs(b.get("remove")))
        self.beliefs.update(_strs(b.get("add")))
        gl = _obj(ev.get("globals"))
        self.globals.update(gl)
        self._changed(ev, _strs(p.get("add")) + _strs(b.get("add")),
                      _strs(p.get("remove")) + _strs(b.get("remove")), sorted(gl))

    def _changed(self, ev: JSON, add: list[str], remove: list[str], globals_: list[str]) -> None:
        """What the last update changed: the changes of every store event of one update
        (a percept batch's, then its rounds' belief updates)."""
        ch = self.changed
        upd = ev.get("update")
        upd_no = upd if isinstance(upd, int) and not isinstance(upd, bool) else None
        if ch.update != upd_no or upd_no is None:
            self.changed = ch = Changed(upd_no, _float(ev["time"]))
        for f in remove:
            if f in ch.add:
                ch.add.remove(f)
            else:
                ch.remove.append(f)
        for f in add:
            if f in ch.remove:
                ch.remove.remove(f)
            else:
                ch.add.append(f)
        ch.globals = sorted(set(ch.globals) | set(globals_))

    def _approx_beliefs(self, ev: JSON) -> None:
        """In a trace without store events: remembered facts from the rounds, hooks and
        told beliefs (a forget removes the facts it names as written)."""
        if self.exact:
            return
        gone = [f for f in _strs(ev.get("forget")) if f in self.beliefs]
        came = [f for f in _strs(ev.get("remember")) if f not in self.beliefs]
        self.beliefs.difference_update(gone)
        self.beliefs.update(came)
        if gone or came:
            self._changed(ev, came, gone, [])

    def _hook(self, ev: JSON, t: float) -> None:
        self._approx_beliefs(ev)

    # -- the world and the rest
    def _disturbance(self, ev: JSON, t: float) -> None:
        text = _text(ev.get("disturbance", ""))
        self._mark(t, "disturbance", text)
        result = ev.get("result")
        self._note(t, f"disturbance {text}" + (f": {_text(result)}" if result else ""))

    def _safety(self, ev: JSON, t: float) -> None:
        what = f"{_text(ev.get('kind'))}: {_text(ev.get('detail', ''))}"
        self._mark(t, "safety", what)
        self._note(t, f"SAFETY {what}")

    def _world(self, ev: JSON, t: float) -> None:
        note = ev.get("note")
        if note:
            self._mark(t, "fault", _text(note))
            self._note(t, f"world: {_text(note)}")

    def _noted(self, ev: JSON, t: float) -> None:
        what = ev.get("note") or ev.get("message")
        if what:
            self._note(t, f"{_text(ev['event'])}: {_text(what)}")

    def _summary(self, ev: JSON, t: float) -> None:
        self.summary = {k: v for k, v in ev.items() if not k.startswith("_")}

    # ------------------------------------------------------------------ reading
    def state(self) -> JSON:
        """The state now, as JSON data."""
        return {
            "time": self.time, "update": self.update, "multi": self.multi,
            "order": list(self.order),
            "tasks": {n: self.tasks[n].json() for n in self.order},
            "resources": {r: {"holder": self.holder[r], "waiters": list(self.waiters[r])}
                          for r in sorted(self.holder)},
            "percepts": sorted(self.percepts), "beliefs": sorted(self.beliefs),
            "globals": dict(sorted(self.globals.items())), "changed": self.changed.json(),
            "exact": self.exact, "notes": [[t, n] for t, n in self.notes],
            "summary": None if self.summary is None else dict(self.summary)}

    def timeline(self) -> JSON:
        """:meth:`timeline_data` as JSON data."""
        d = self.timeline_data()

        def out(lanes: dict[str, list[Seg]]) -> JSON:
            return {n: [[s.t0, s.t1, s.value, s.label] for s in lane] for n, lane in lanes.items()}
        return {"start": d.start, "end": d.end, "multi": d.multi, "tasks": list(d.tasks),
                "calls": dict(d.calls), "resources": out(d.resources), "lanes": out(d.lanes),
                "rules": {n: list(v) for n, v in d.rules.items()},
                "marks": [[t, k, x, n] for t, k, x, n in d.marks], "updates": d.updates}

    def timeline_data(self) -> "TimelineData":
        """The timeline so far, each open segment drawn to the latest event's time (the
        last arbiter state at least a thousandth of the span long), as teleor plot draws
        it: ``start``, ``end``, ``multi``, ``tasks`` (in the order they appeared),
        ``calls``, ``resources`` and ``lanes`` (segments; in JSON ``[t0, t1, value,
        label]``), ``rules`` (the times each task's fired rules changed), ``marks``
        (``[t, kind, text, task]``) and ``updates`` (percept batches)."""
        start = self._start if self._start is not None else 0.0
        end = self._end if self._end is not None else 0.0
        lanes = {n: [Seg(s.t0, s.t1, s.value, s.label) for s in lane]
                 for n, lane in self._lanes.items()}
        res = {r: [Seg(s.t0, s.t1, s.value, s.label) for s in lane]
               for r, lane in self._res.items()}
        if self.multi and self._open is not None:
            t0 = self._open.time
            self._close(self._open, end if end > t0 else t0 + max(1e-3, (end - start) * 1e-3),
                        lanes, res)
        elif not self.multi:
            for name, (t0, status) in self._single.items():
                _add(lanes[name], t0, None, status)

        def out(lane: list[Seg]) -> list[Seg]:
            segs = [Seg(s.t0, end if s.t1 is None else s.t1, s.value, s.label) for s in lane]
            if segs and segs[-1].value == "failed" and (segs[-1].t1 or 0.0) < end:
                segs[-1].t1 = end
            return segs
        return TimelineData(start, end, self.multi, list(self.order), dict(self._calls),
                            {r: out(lane) for r, lane in sorted(res.items())},
                            {n: out(lane) for n, lane in lanes.items()},
                            {n: list(v) for n, v in self._rules.items()}, list(self._marks),
                            self._updates)

    def snapshot(self) -> JSON:
        """What a page shows: the number of events folded, the state and the timeline."""
        return {"events": self.count, "state": self.state(), "timeline": self.timeline()}

    def dump(self) -> JSON:
        """Everything the fold keeps, as JSON data: :meth:`load` of it folds on exactly as
        this fold would (the browser view sends it to a page that joins late or falls
        behind; the page's fold.js loads it)."""
        def segs(lanes: dict[str, list[Seg]]) -> JSON:
            return {n: [[s.t0, s.t1, s.value, s.label] for s in lane] for n, lane in lanes.items()}
        o = self._open
        return {
            "count": self.count, "time": self.time, "update": self.update, "multi": self.multi,
            "order": list(self.order), "tasks": {n: t.json() for n, t in self.tasks.items()},
            "holder": dict(self.holder), "waiters": {r: list(w) for r, w in self.waiters.items()},
            "percepts": sorted(self.percepts), "beliefs": sorted(self.beliefs),
            "globals": dict(self.globals), "changed": self.changed.json(), "exact": self.exact,
            "notes": [[t, n] for t, n in self.notes], "summary": self.summary,
            "start": self._start, "end": self._end, "calls": dict(self._calls),
            "lanes": segs(self._lanes), "res": segs(self._res),
            "rules": {n: list(v) for n, v in self._rules.items()},
            "marks": [[t, k, x, n] for t, k, x, n in self._marks],
            "percept_marks": self._percept_marks, "updates": self._updates,
            "sig": dict(self._sig), "acting": dict(self._acting),
            "failed_seen": sorted(self._failed_seen), "killed": sorted(self._killed),
            "single": {n: [t, st] for n, (t, st) in self._single.items()},
            "open": None if o is None else {"time": o.time, "tasks": o.tasks,
                                             "failed": o.failed, "acting": o.acting,
                                             "killed": o.killed},
            "running": {n: list(v) for n, v in self._running.items()}}

    @classmethod
    def load(cls, d: JSON) -> "Fold":
        """The fold :meth:`dump` described."""
        f = cls()
        f.count = _int(d["count"])
        f.time = None if d["time"] is None else _float(d["time"])
        f.update, f.multi = _int(d["update"]), bool(d["multi"])
        f.order = _strs(d["order"])
        for n, t in _obj(d["tasks"]).items():
            t = _obj(t)
            err = t["error"]
            f.tasks[n] = Task(
                None if t["call"] is None else _text(t["call"]), _text(t["status"]),
                None if t["arbiter"] is None else _text(t["arbiter"]), _int(t["order"]),
                _strs(t["holds"]), _strs(t["need"]),
                [Frame(_text(e["call"]), _int(e["rule"]),
                       {k: _text(v) for k, v in _obj(e["bindings"]).items()}, bool(e["new"]),
                       None if e["text"] is None else _text(e["text"]),
                       None if e["line"] is None else _int(e["line"]))
                 for e in map(_obj, _list(t["stack"]))],
                _strs(t["actions"]), _strs(t["durative"]),
                None if err is None else {k: _text(v) for k, v in _obj(err).items()},
                None if t["reason"] is None else _text(t["reason"]), bool(t["goal"]),
                None if t["cause"] is None else _text(t["cause"]),
                None if t["round"] is None else _float(t["round"]))
        f.holder = {r: None if h is None else _text(h) for r, h in _obj(d["holder"]).items()}
        f.waiters = {r: _strs(w) for r, w in _obj(d["waiters"]).items()}
        f.percepts, f.beliefs = set(_strs(d["percepts"])), set(_strs(d["beliefs"]))
        f.globals = dict(_obj(d["globals"]))
        ch = _obj(d["changed"])
        f.changed = Changed(None if ch["update"] is None else _int(ch["update"]),
                            None if ch["time"] is None else _float(ch["time"]),
                            _strs(ch["add"]), _strs(ch["remove"]), _strs(ch["globals"]))
        f.exact = bool(d["exact"])
        f.notes = [(_float(x[0]), _text(x[1])) for x in map(_list, _list(d["notes"]))]
        f.summary = None if d["summary"] is None else _obj(d["summary"])
        f._start = None if d["start"] is None else _float(d["start"])
        f._end = None if d["end"] is None else _float(d["end"])
        f._calls = {k: _text(v) for k, v in _obj(d["calls"]).items()}

        def segs(x: object) -> dict[str, list[Seg]]:
            return {n: [Seg(_float(s[0]), None if s[1] is None else _float(s[1]), _text(s[2]),
                            _text(s[3])) for s in map(_list, _list(lane))]
                    for n, lane in _obj(x).items()}
        f._lanes, f._res = segs(d["lanes"]), segs(d["res"])
        f._rules = {n: [_float(t) for t in _list(v)] for n, v in _obj(d["rules"]).items()}
        f._marks = [(_float(m[0]), _text(m[1]), _text(m[2]), None if m[3] is None else _text(m[3]))
                    for m in map(_list, _list(d["marks"]))]
        f._percept_marks, f._updates = _int(d["percept_marks"]), _int(d["updates"])
        f._sig = {k: _text(v) for k, v in _obj(d["sig"]).items()}
        f._acting = {k: bool(v) for k, v in _obj(d["acting"]).items()}
        f._failed_seen, f._killed = set(_strs(d["failed_seen"])), set(_strs(d["killed"]))
        f._single = {n: (_float(v[0]), _text(v[1])) for n, v in
                     ((n, _list(v)) for n, v in _obj(d["single"]).items())}
        o = d["open"]
        if o is not None:
            oo = _obj(o)
            f._open = _Open(_float(oo["time"]), {n: _obj(v) for n, v in _obj(oo["tasks"]).items()},
                            _strs(oo["failed"]),
                            {k: bool(v) for k, v in _obj(oo["acting"]).items()},
                            _strs(oo["killed"]))
        f._running = {n: _strs(v) for n, v in _obj(d["running"]).items()}
        return f


def _add(lane: list[Seg], t0: float, t1: float | None, value: str, label: str = "") -> None:
    """Append [t0, t1) (t1 None: to the end) with ``value``, merged with the last segment
    when it has the same value and label and reaches t0 (teleor plot's rule)."""
    if t1 is not None and t1 <= t0:
        return
    if lane:
        last = lane[-1]
        if last.value == value and last.label == label and (last.t1 is None or last.t1 >= t0):
            if last.t1 is not None and (t1 is None or t1 > last.t1):
                last.t1 = t1
            return
    lane.append(Seg(t0, t1, value, label))


def _control(running: list[str], c: str, actions: list[str]) -> None:
    """Follow one control: which durative actions run (``start``/``stop``/``modify``; a
    ``do`` is a discrete action, a ``redo`` changes nothing)."""
    if c.startswith("start(") and c.endswith(")"):
        a = c[6:-1]
        if a not in running:
            running.append(a)
    elif c.startswith("stop(") and c.endswith(")"):
        a = c[5:-1]
        if a in running:
            running.remove(a)
    elif c.startswith("modify(") and c.endswith(")"):
        for a in actions:           # modify(Old, New): New is one of the round's actions
            if c.endswith(f", {a})") and len(c) > len(a) + 10:
                old = c[7:len(c) - len(a) - 3]
                if old in running:
                    running.remove(old)
                if a not in running:
                    running.append(a)
                return


_HANDLERS: dict[str, Callable[[Fold, JSON, float], None]] = {
    "round": Fold._round, "arbiter": Fold._arbiter, "percepts": Fold._percepts,
    "store": Fold._store, "task": Fold._task_event, "hook": Fold._hook,
    "beliefs": Fold._hook, "disturbance": Fold._disturbance, "safety": Fold._safety,
    "world": Fold._world, "note": Fold._noted, "warning": Fold._noted,
    "diagnostic": Fold._noted, "summary": Fold._summary,
}
