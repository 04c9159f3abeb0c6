"""Replaying a percept script against a task on the simulated clock (``teleor trace``).

A script is JSON lines (docs/percepts.md): ``{"t": 0.0, "percepts": [...]}`` replaces all
percepts, ``{"t": 1.0, "add": [...], "remove": [...]}`` changes some, ``{"t": 2.0,
"message": "...", "from": "..."}`` delivers a message to ``handle_message``, and
``{"t": 3.0}`` lets time pass.  Facts are written in program syntax.  Between lines, the
task also runs at every timer it asks for (a ``min`` time, a timed step, a ``wait``).
Belief updates that a round makes (``++ remember/forget``) form the next update, at the
same time.  The same program and script give the same events, byte for byte.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from teleor import diagnostics as d
from teleor.diagnostics import Diagnostic, DiagnosticError, Span
from teleor.facts import parse_term, term_of
from teleor.logic.builtins import EvalError
from teleor.logic.terms import Struct, Term, deref, is_ground, term_text
from teleor.runtime.beliefs import BeliefStore, ChangeSet, Update
if TYPE_CHECKING:
    from teleor.runtime.agent import AgentRound
from teleor.runtime.controls import RobotInterface, send
from teleor.runtime.evaluator import Evaluator, Program, Round, TaskError, run_action
from teleor.runtime.faults import fault_round
from teleor.runtime.messages import InProcessRouter, Router
from teleor.runtime.timers import SimClock
from teleor.runtime.trace import NullSink, TraceSink, round_event
from teleor.validate import JsonError, loads

MAX_CHAINED = 20
"""Rounds whose own belief updates trigger another round, at one instant, at most."""

MAX_TIMER_ROUNDS = 10_000
"""Timer rounds in one stretch without script input (up to the next line, or to
``--until``), at most: a periodic timer and a far-off time (``--until 1e9``) would
otherwise run, and trace, without end.  Past it a ``warning`` event says so."""


def _timers_cut(now: float, until: float, task: str) -> dict[str, Any]:
    return {"event": "warning", "time": round(now, 6), "task": task,
            "message": f"timers fell due {MAX_TIMER_ROUNDS} times on the way to t={until}; "
                       f"stopped at t={round(now, 6)} (a periodic timer: ask for less time)"}


ROUND_WINDOW = 1000
"""The most recent rounds :class:`Replay` keeps (``round_count`` counts them all)."""


@dataclass
class ScriptLine:
    line: int
    t: float
    kind: str                      # "percepts", "delta", "message", "time"
    facts: list[Term] = field(default_factory=list)
    remove: list[Term] = field(default_factory=list)
    message: Term | None = None
    sender: Term | None = None


def read_script(path: str, program: Program) -> list[ScriptLine]:
    """Read and check a percept script; raise DiagnosticError on any bad line."""
    diags: list[Diagnostic] = []
    out: list[ScriptLine] = []
    try:
        text = open(path, encoding="utf-8").read()
    except (OSError, UnicodeDecodeError) as err:
        raise DiagnosticError([Diagnostic.error(d.FILE_UNREADABLE, Span(0, 0, 0, 1),
                                                f"cannot read `{path}`: {err}", path)]) from None
    last_t = None
    for n, raw in enumerate(text.splitlines()):
        if not raw.strip():
            continue
        span = Span(n, 0, n, max(1, len(raw)))

        def bad(msg: str) -> None:
            diags.append(Diagnostic.error(d.BAD_SCRIPT, span, msg, path))
        try:
            obj = loads(raw)
        except JsonError as err:
            diags.append(Diagnostic.error(d.BAD_SCRIPT, Span(n, err.column - 1, n, err.column),
                                          f"not JSON: {err.message}", path))
            continue
        if not isinstance(obj, dict) or not isinstance(obj.get("t"), (int, float)) \
                or isinstance(obj.get("t"), bool):
            bad('each line is an object with a time: {"t": 1.5, ...}')
            continue
        try:
            t = float(obj["t"])
        except OverflowError:
            t = math.inf
        if not math.isfinite(t) or t < 0:
            bad(f"the time must be a finite number of seconds, 0 or more, not {obj['t']}")
            continue
        if last_t is not None and t < last_t:
            bad(f"time goes back: {t} after {last_t}")
            continue
        last_t = t
        unknown = set(obj) - {"t", "percepts", "add", "remove", "message", "from"}
        if unknown:
            bad(f"unknown field(s) {', '.join(sorted(unknown))}")
            continue

        def facts_of(key: str, ground: bool = True) -> list[Term]:
            items = obj.get(key, [])
            if not isinstance(items, list) or not all(isinstance(x, str) for x in items):
                bad(f'"{key}" must be a list of facts written as strings')
                return []
            terms = []
            for item in items:
                try:
                    term = term_of(parse_term(item), program.db)
                except DiagnosticError as err:
                    bad(f"`{item}`: {err.diagnostics[0].message}")
                    continue
                except EvalError as err:  # an evaluation fault in the fact
                    bad(f"`{item}`: {err.message}")
                    continue
                if ground and not is_ground(term):
                    bad(f"`{item}` is not ground")
                    continue
                terms.append(term)
            return terms
        if "percepts" in obj:
            out.append(ScriptLine(n + 1, t, "percepts", facts_of("percepts")))
        elif "add" in obj or "remove" in obj:
            out.append(ScriptLine(n + 1, t, "delta", facts_of("add"), facts_of("remove", False)))
        elif "message" in obj:
            terms: list[Term] = []
            for key, default in (("message", None), ("from", "unknown")):
                given: Any = obj.get(key, default)
                if isinstance(given, list) and len(given) == 1:
                    given = given[0]
                if not isinstance(given, str):
                    bad(f'"{key}" must be a term written as a string')
                    break
                try:
                    term = term_of(parse_term(given), program.db)
                except DiagnosticError as err:
                    bad(f"`{given}`: {err.diagnostics[0].message}")
                    break
                except EvalError as err:
                    bad(f"`{given}`: {err.message}")
                    break
                if not is_ground(term):
                    bad(f"`{given}` is not ground")
                    break
                terms.append(term)
            if len(terms) == 2:
                out.append(ScriptLine(n + 1, t, "message", message=terms[0], sender=terms[1]))
        else:
            out.append(ScriptLine(n + 1, t, "time"))
    if diags:
        raise DiagnosticError(diags)
    return out


def _warn_ignored_hooks(program: Program, sink: TraceSink) -> None:
    from teleor.runtime.agent import ignored_hooks
    for message in ignored_hooks(program):
        sink.emit({"event": "warning", "time": 0.0, "task": None, "message": message})


def _pred(fact: Term) -> tuple[str, int]:
    f = deref(fact)
    return (f.name, len(f.args)) if isinstance(f, Struct) else (term_text(f), 0)


def hook_event(now: float, name: str, r: Round) -> dict[str, Any]:
    """The trace event of a hook that ran (handle_message, post_process_percepts, ...)."""
    return {"event": "hook", "time": round(now, 6), "hook": name,
            "remember": [term_text(f) for f in r.remember],
            "forget": [term_text(f) for f in r.forget],
            "messages": [{"message": term_text(m), "to": term_text(t)} for m, t in r.messages]}


def percept_update(line: ScriptLine, now: float) -> Update:
    """The BeliefStore update of a ``percepts`` (all) or ``delta`` (add/remove) line."""
    if line.kind == "percepts":
        return Update(percepts=line.facts, time=now, new_percepts=True)
    return Update(add=line.facts, remove=line.remove, time=now, new_percepts=True)


class Replay:
    """One task, a BeliefStore, a simulated clock; feed it script lines."""

    def __init__(self, program: Program, call: Term, sink: TraceSink, step7: bool = True,
                 router: Router | None = None, me: Term | None = None) -> None:
        self.program = program
        self.router: Router = router if router is not None else InProcessRouter()
        self.me = me
        self.store = BeliefStore(program.ast)
        self.clock = SimClock()
        self.task = Evaluator(program, call, step7=step7)
        self.name = term_text(call)
        self.sink = sink
        self.wakeup: float | None = None
        self.rounds: deque[Round] = deque(maxlen=ROUND_WINDOW)  # the most recent rounds
        self.round_count = 0
        _warn_ignored_hooks(program, sink)

    def _round(self, cause: str, change: ChangeSet | None) -> None:
        now = self.clock.now()
        changed = None if change is None else change.changed
        for _ in range(MAX_CHAINED):
            snap = self.store.snapshot()
            try:
                r = self.task.step(snap, now, snap.globals, changed=changed)
            except Exception as err:  # an unexpected fault fails the task, reported
                r = fault_round(self.task, err)
            self.rounds.append(r)
            self.round_count += 1
            self.sink.emit(round_event(snap.update, now, self.name, cause, r))
            for msg, to in r.messages:
                self.router.send(msg, to, self.me)
            for kind, _call, task in r.tasks:   # said, never dropped silently
                self.sink.emit({"event": "note", "time": round(now, 6), "note":
                                f"{kind}_task{'' if task is None else ' ' + term_text(task)} "
                                "ignored: a single-task run cannot start or kill tasks"})
            self.wakeup = r.wakeup
            for note in self.task.threads.take_notes():   # suspended sequences' faults
                self.sink.emit({"event": "note", "time": round(now, 6), "note": note})
            if r.error is not None or not (r.remember or r.forget or r.globals):
                return
            change = self.store.apply(Update(remember=r.remember, forget=r.forget,
                                             globals=r.globals, time=now))
            changed, cause = change.changed, "beliefs"
        self.sink.emit({"event": "warning", "time": now, "task": self.name,
                        "message": f"belief updates kept triggering rounds at t={now}; stopped "
                                   f"after {MAX_CHAINED}"})

    def _timers_until(self, t: float) -> None:
        n = 0
        while self.wakeup is not None and self.wakeup < t and self.task.failed is None:
            n += 1
            if n > MAX_TIMER_ROUNDS:
                self.sink.emit(_timers_cut(self.clock.now(), t, self.name))
                return
            self.clock.set(self.wakeup)
            self._round("timer", ChangeSet(self.store.snapshot().update, self.wakeup,
                                           frozenset()))

    def feed(self, line: ScriptLine) -> None:
        self._timers_until(line.t)
        if self.task.failed is not None:
            return
        self.clock.set(max(line.t, self.clock.now()))
        now = self.clock.now()
        if line.kind in ("percepts", "delta"):
            from teleor.runtime.agent import percept_batch
            change, hooks = percept_batch(self.program, self.store, percept_update(line, now), now)
            # the facts in a fixed order (predicate, then as stored): not the hash seed's
            facts = [term_text(f) for f in sorted(self.store.snapshot().all_facts(), key=_pred)
                     if not term_text(f).startswith("time_(")]
            self.sink.emit({"event": "percepts", "update": change.update, "time": now,
                            "facts": facts if line.kind == "percepts" else
                            [term_text(f) for f in line.facts],
                            "rejected": [{"fact": r.fact, "reason": r.reason}
                                         for r in change.rejected]})
            self._hooks_ran(hooks, now)
            self._round("percepts", change)
        elif line.kind == "message":
            assert line.message is not None and line.sender is not None
            self._message(line.message, line.sender)
        else:
            self._round("time", ChangeSet(self.store.snapshot().update, now, frozenset()))

    def _message(self, msg: Term, sender: Term) -> None:
        """As in multi-task mode (:func:`teleor.runtime.agent.deliver`): handle_message,
        else handle_invalid_message, else a note; the hooks' messages are sent and their
        belief updates form the next update."""
        from teleor.runtime.agent import deliver
        now = self.clock.now()
        self.sink.emit({"event": "message", "time": round(now, 6), "message": term_text(msg),
                        "from": term_text(sender)})
        out = deliver(self.program, self.store, now, msg, sender, self.task.threads)
        remember: list[Term] = []
        forget: list[Term] = []
        globals_: dict[str, int | float] = {}
        for name, r in out.hooks:
            remember += r.remember
            forget += r.forget
            globals_.update(r.globals)
        self._hooks_ran(out, now)
        change = self.store.apply(Update(remember=remember, forget=forget, globals=globals_,
                                         time=now))
        self._round("message", change)

    def _hooks_ran(self, out: "AgentRound", now: float) -> None:
        """Trace the hooks that ran and send their messages; their notes become events."""
        for name, r in out.hooks:
            self.sink.emit(hook_event(now, name, r))
            for m, to in r.messages:
                self.router.send(m, to, self.me)
            for kind, _call, task in r.tasks:
                out.notes.append(f"{name}: {kind}_task{'' if task is None else ' ' + term_text(task)}"
                                 " ignored: a single-task run cannot start or kill tasks")
        for note in out.notes:
            self.sink.emit({"event": "note", "time": round(now, 6), "note": note})

    def finish(self, until: float | None = None) -> None:
        if until is not None:
            self._timers_until(until + 1e-9)



class AgentReplay:
    """Several tasks under the multi-task agent; the same script format as :class:`Replay`.
    Each update also emits an ``arbiter`` event: every task's status, held and awaited
    resources and place in the wait order, and the arbiter action it took."""

    def __init__(self, program: Program, tasks: list[tuple[str, Term]], sink: TraceSink,
                 step7: bool = True, robot: RobotInterface | None = None,
                 router: Router | None = None, monitor: bool = True) -> None:
        from teleor.runtime.agent import Agent
        self.program = program
        self.agent = Agent(program, step7=step7, monitor=monitor)
        self.router: Router = router if router is not None else InProcessRouter()
        self.robot = robot
        self.last: dict[str, Round] = {}
        for name, call in tasks:
            self.agent.start_task(name, call)
        self.names = {name: term_text(call) for name, call in tasks}
        self.sink = sink
        self.clock = SimClock()
        self.wakeup: float | None = None
        _warn_ignored_hooks(program, sink)

    @property
    def failed(self) -> dict[str, str]:
        return self.agent.failed

    def _round(self, cause: str, change: ChangeSet | None) -> None:
        now = self.clock.now()
        for _ in range(MAX_CHAINED):
            snap = self.agent.store.snapshot()
            out = self.agent.step(now, change)
            remember: list[Term] = []
            forget: list[Term] = []
            globals_: dict[str, int | float] = {}
            for name, r in out.rounds.items():
                self.last[name] = r
                if self.robot is not None:
                    send(self.robot, r.controls)
                call = self.names.get(name) or (term_text(self.agent.tasks[name].root)
                                               if name in self.agent.tasks else name)
                ev = round_event(snap.update, now, call, cause, r)
                ev["task_name"] = name
                self.sink.emit(ev)
                remember += r.remember
                forget += r.forget
                globals_.update(r.globals)
                for msg, to in r.messages:
                    self.router.send(msg, to, None)
            if self.robot is not None:
                for stops in out.killed.values():
                    send(self.robot, stops)
            self._hook_outputs(out, now, remember, forget, globals_)
            wakeups = [r.wakeup for r in out.rounds.values() if r.wakeup is not None]
            self.wakeup = min(wakeups) if wakeups else None
            self.sink.emit({"event": "arbiter", "update": snap.update, "time": round(now, 6),
                            "tasks": self.agent.state(), "steps": dict(sorted(out.steps.items())),
                            "sequence": [[t, a, r] for t, a, r in out.sequence],
                            "failed": dict(sorted(self.agent.failed.items())),
                            "acting": {t: [term_text(x) for x in acts]
                                       for t, acts in out.acting.items()},
                            "uses": {t: sorted(term_text(x) for x in used)
                                     for t, used in out.uses.items()}})
            if not (remember or forget or globals_):
                return
            change = self.agent.store.apply(Update(remember=remember, forget=forget,
                                                   globals=globals_, time=now))
            cause = "beliefs"
        self.sink.emit({"event": "warning", "time": round(now, 6), "task": None,
                        "message": f"belief updates kept triggering rounds at t={now}; stopped "
                                   f"after {MAX_CHAINED}"})

    def _hook_outputs(self, out: AgentRound, now: float, remember: list[Term],
                      forget: list[Term], globals_: dict[str, int | float]) -> None:
        """The belief updates and messages of the hooks that ran (handle_message,
        resources_hook); notes (hook faults, ignored messages) become trace events."""
        for name, r in out.hooks:
            self.sink.emit(hook_event(now, name, r))
            remember += r.remember
            forget += r.forget
            globals_.update(r.globals)
            for msg, to in r.messages:
                self.router.send(msg, to, None)
        for note in out.notes:
            self.sink.emit({"event": "note", "time": round(now, 6), "note": note})

    def message(self, msg: Term, sender: Term) -> None:
        """Deliver a message now: handle_message decides; then every task responds."""
        now = self.clock.now()
        self.sink.emit({"event": "message", "time": round(now, 6), "message": term_text(msg),
                        "from": term_text(sender)})
        out = self.agent.message(now, msg, sender)
        remember: list[Term] = []
        forget: list[Term] = []
        globals_: dict[str, int | float] = {}
        self._hook_outputs(out, now, remember, forget, globals_)
        if self.robot is not None:      # tasks the handler killed: their actions stop
            for stops in out.killed.values():
                send(self.robot, stops)
        if out.sequence:                # tasks the handler started or killed
            self.sink.emit({"event": "arbiter", "update": self.agent.store.snapshot().update,
                            "time": round(now, 6), "tasks": self.agent.state(), "steps": {},
                            "sequence": [[t, a, r] for t, a, r in out.sequence],
                            "failed": dict(sorted(self.agent.failed.items()))})
        change = self.agent.store.apply(Update(remember=remember, forget=forget,
                                               globals=globals_, time=now))
        self._round("message", change)

    def _timers_until(self, t: float) -> None:
        n = 0
        while self.wakeup is not None and self.wakeup < t:
            n += 1
            if n > MAX_TIMER_ROUNDS:
                self.sink.emit(_timers_cut(self.clock.now(), t, "agent"))
                break
            self.clock.set(self.wakeup)
            self._round("timer", ChangeSet(self.agent.store.snapshot().update, self.wakeup,
                                           frozenset()))

    def finish(self, until: float | None = None) -> None:
        """After the script: run the timers the tasks ask for (min times, timed steps,
        waits) up to ``until``, as :meth:`Replay.finish` does for one task."""
        if until is not None:
            self._timers_until(until + 1e-9)

    def feed(self, line: ScriptLine) -> None:
        self._timers_until(line.t)
        self.clock.set(max(line.t, self.clock.now()))
        now = self.clock.now()
        if line.kind in ("percepts", "delta"):
            from teleor.runtime.agent import percept_batch
            change, hooks = percept_batch(self.program, self.agent.store,
                                          percept_update(line, now), now)
            if type(self.sink) is not NullSink:   # (the facts' text is not free)
                self.sink.emit({"event": "percepts", "update": change.update, "time": now,
                                "facts": [term_text(f) for f in line.facts],
                                "rejected": [{"fact": r.fact, "reason": r.reason}
                                             for r in change.rejected]})
            self._hook_outputs(hooks, now, [], [], {})   # its updates are applied already
            self._round("percepts", change)
        elif line.kind == "message":
            assert line.message is not None and line.sender is not None
            self.message(line.message, line.sender)
        else:
            self._round("time", ChangeSet(self.agent.store.snapshot().update, now, frozenset()))
