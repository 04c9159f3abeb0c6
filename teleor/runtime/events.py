"""Trace events as typed values, and the one place they become JSON objects.

The driver (:mod:`teleor.runtime.driver`), the real-time and network agents and the API
build these dataclasses; :func:`encode` turns each into the dict a
:class:`~teleor.runtime.trace.TraceSink` receives, with the keys in the order of
docs/trace.md (the JSONL format on disk: ``teleor conform``, ``teleor plot`` and the trace
check read it).  :func:`emit` does both, and builds nothing for a :class:`NullSink`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Union

from teleor.logic.terms import Term, term_text
from teleor.runtime.evaluator import Round, describe_stack
from teleor.runtime.rounds import Entry


def _t(time: float) -> float:
    return round(time, 6)


@dataclass(frozen=True)
class RoundEvent:
    """One evaluation round of one task; ``task_name`` is given when several tasks run."""
    update: int
    time: float
    task: str                   # the task's start call, in program syntax
    cause: str                  # percepts, timer, message, beliefs, time
    round: Round
    task_name: str | None = None


@dataclass(frozen=True)
class ArbiterEvent:
    """After an update with several tasks (``acting``/``uses`` None: a start or kill
    between rounds, which has no round)."""
    update: int
    time: float
    tasks: dict[str, dict[str, object]]
    steps: dict[str, str]
    sequence: list[tuple[str, str, list[str] | None]]
    failed: dict[str, str]
    acting: dict[str, list[Term]] | None = None
    uses: dict[str, frozenset[Term]] | None = None


@dataclass(frozen=True)
class RejectedFact:
    fact: str
    reason: str


@dataclass(frozen=True)
class PerceptsEvent:
    """A percept batch was applied (its time is written as given, not rounded)."""
    update: int
    time: float
    facts: list[Term]
    rejected: list[RejectedFact] = field(default_factory=list)


@dataclass(frozen=True)
class MessageEvent:
    time: float
    message: Term
    sender: Term


@dataclass(frozen=True)
class HookEvent:
    """A hook ran (handle_message, handle_invalid_message, resources_hook,
    post_process_percepts)."""
    time: float
    hook: str
    round: Round


@dataclass(frozen=True)
class NoteEvent:
    time: float
    note: str


@dataclass(frozen=True)
class WarningEvent:
    time: float
    task: str | None
    message: str


@dataclass(frozen=True)
class BeliefsEvent:
    """Beliefs told to the agent from outside its program (the network runtime's)."""
    time: float
    remember: list[Term]
    rejected: list[RejectedFact] = field(default_factory=list)


@dataclass(frozen=True)
class StoreEvent:
    """What one update changed in the BeliefStore: percept facts and remembered facts
    added and removed, globals set.  The coordination facts (``time_``, ``seen_``,
    ``running_``, ...) are left out: the arbiter events say what they say."""
    update: int
    time: float
    percepts_added: list[Term]
    percepts_removed: list[Term]
    beliefs_added: list[Term]
    beliefs_removed: list[Term]
    globals: dict[str, int | float]


@dataclass(frozen=True)
class TaskEvent:
    """A task started or killed between rounds in a run without ``arbiter`` events (one
    task of a program without task_atomic procedures: there the arbiter event says it)."""
    time: float
    task: str                   # the task's name
    call: str                   # its start call
    what: str                   # "start" or "kill"


Event = Union[RoundEvent, ArbiterEvent, PerceptsEvent, MessageEvent, HookEvent, NoteEvent,
              WarningEvent, BeliefsEvent, StoreEvent, TaskEvent]


def _messages(r: Round) -> list[dict[str, str]]:
    return [{"message": term_text(m), "to": term_text(t)} for m, t in r.messages]


def _rejected(rs: list[RejectedFact]) -> list[dict[str, str]]:
    return [{"fact": r.fact, "reason": r.reason} for r in rs]


def _entry(call: str, rule: int, bindings: dict[str, str], e: Entry) -> dict[str, object]:
    """A stack entry; a new firing also gives its rule's text and line (a continued one
    fires the rule the task's previous round gave them for)."""
    out: dict[str, object] = {"call": call, "rule": rule, "bindings": bindings, "new": e.new}
    if e.new:
        rc = e.proc.rules[e.firing.rule]
        text = rc.text()
        if text:
            out["text"] = text
            out["line"] = rc.line
    return out


def encode(ev: Event) -> dict[str, Any]:
    """The JSON object of an event (schema: docs/trace.md)."""
    if isinstance(ev, RoundEvent):
        r = ev.round
        out: dict[str, Any] = {
            "event": "round", "update": ev.update, "time": _t(ev.time), "task": ev.task,
            "cause": ev.cause,
            "stack": [_entry(call, rule, bindings, e)
                      for (call, rule, bindings), e in zip(describe_stack(r.stack), r.stack)],
            "actions": [term_text(a) for a in r.actions],
            "controls": [c.text() for c in r.controls],
            "remember": [term_text(f) for f in r.remember],
            "forget": [term_text(f) for f in r.forget],
            "messages": _messages(r),
            "globals": dict(sorted(r.globals.items())),
            "wakeup": None if r.wakeup is None else _t(r.wakeup),
            "error": None if r.error is None else {"code": r.error.code,
                                                   "message": r.error.message},
        }
        if ev.task_name is not None:
            out["task_name"] = ev.task_name
        return out
    if isinstance(ev, ArbiterEvent):
        out = {"event": "arbiter", "update": ev.update, "time": _t(ev.time), "tasks": ev.tasks,
               "steps": dict(sorted(ev.steps.items())),
               "sequence": [[t, a, r] for t, a, r in ev.sequence],
               "failed": dict(sorted(ev.failed.items()))}
        if ev.acting is not None:
            out["acting"] = {t: [term_text(x) for x in acts] for t, acts in ev.acting.items()}
        if ev.uses is not None:
            out["uses"] = {t: sorted(term_text(x) for x in used) for t, used in ev.uses.items()}
        return out
    if isinstance(ev, PerceptsEvent):
        return {"event": "percepts", "update": ev.update, "time": ev.time,
                "facts": [term_text(f) for f in ev.facts], "rejected": _rejected(ev.rejected)}
    if isinstance(ev, MessageEvent):
        return {"event": "message", "time": _t(ev.time), "message": term_text(ev.message),
                "from": term_text(ev.sender)}
    if isinstance(ev, HookEvent):
        r = ev.round
        return {"event": "hook", "time": _t(ev.time), "hook": ev.hook,
                "remember": [term_text(f) for f in r.remember],
                "forget": [term_text(f) for f in r.forget], "messages": _messages(r)}
    if isinstance(ev, NoteEvent):
        return {"event": "note", "time": _t(ev.time), "note": ev.note}
    if isinstance(ev, WarningEvent):
        return {"event": "warning", "time": _t(ev.time), "task": ev.task, "message": ev.message}
    if isinstance(ev, StoreEvent):
        return {"event": "store", "update": ev.update, "time": _t(ev.time),
                "percepts": {"add": [term_text(f) for f in ev.percepts_added],
                             "remove": [term_text(f) for f in ev.percepts_removed]},
                "beliefs": {"add": [term_text(f) for f in ev.beliefs_added],
                            "remove": [term_text(f) for f in ev.beliefs_removed]},
                "globals": dict(sorted(ev.globals.items()))}
    if isinstance(ev, TaskEvent):
        return {"event": "task", "time": _t(ev.time), "task": ev.task, "call": ev.call,
                "what": ev.what}
    return {"event": "beliefs", "time": _t(ev.time), "remember": [term_text(f) for f in ev.remember],
            "rejected": _rejected(ev.rejected)}


def emit(sink: Any, ev: Event) -> None:
    """Send an event to a sink (a :class:`~teleor.runtime.trace.TraceSink`); a
    :class:`~teleor.runtime.trace.NullSink` costs nothing (the event is not encoded)."""
    from teleor.runtime.trace import NullSink
    if type(sink) is not NullSink:
        sink.emit(encode(ev))
