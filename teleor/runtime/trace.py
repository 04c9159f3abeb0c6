"""Trace sinks, and the text form of trace events (schema: docs/trace.md; the events
themselves are built and encoded in :mod:`teleor.runtime.events`).

A :class:`TraceSink` receives events; the default :class:`NullSink` does nothing, so an
agent without a trace pays nothing.  Sinks only read what they are given.
"""

from __future__ import annotations

import json
from typing import IO, Any, Protocol

from teleor.runtime.evaluator import Round


class TraceSink(Protocol):
    def emit(self, event: dict[str, Any]) -> None: ...


class NullSink:
    def emit(self, event: dict[str, Any]) -> None:
        return None


class ListSink:
    def __init__(self) -> None:
        self.events: list[dict[str, Any]] = []

    def emit(self, event: dict[str, Any]) -> None:
        self.events.append(event)


class JsonlSink:
    """One JSON object per line, keys in a fixed order: the same run gives the same bytes."""

    def __init__(self, out: IO[str]) -> None:
        self.out = out

    def emit(self, event: dict[str, Any]) -> None:
        self.out.write(json.dumps(event, separators=(", ", ": ")) + "\n")


def round_event(update: int, time: float, task: str, cause: str, r: Round) -> dict[str, Any]:
    """The JSON object of a round (:func:`teleor.runtime.events.encode` writes it)."""
    from teleor.runtime.events import RoundEvent, encode
    return encode(RoundEvent(update, time, task, cause, r))


def text_line(event: dict[str, Any]) -> str:
    """A one-line human reading of an event."""
    if event["event"] == "round":
        stack = " > ".join(f"{s['call']}#{s['rule']}" for s in event["stack"]) or "-"
        who = f"{event['task_name']}: " if "task_name" in event else ""
        parts = [f"{event['time']:8.2f}s  {who}{stack}"]
        if event["controls"]:
            parts.append("  " + " ".join(event["controls"]))
        for m in event["messages"]:
            parts.append(f"  send {m['message']} to {m['to']}")
        if event["remember"]:
            parts.append("  remember " + ", ".join(event["remember"]))
        if event["forget"]:
            parts.append("  forget " + ", ".join(event["forget"]))
        if event["error"]:
            parts.append(f"  ERROR [{event['error']['code']}] {event['error']['message']}")
        return "".join(parts)
    if event["event"] == "arbiter":
        parts = []
        for name, st in event["tasks"].items():
            what = st["status"]
            if st["status"] == "running":
                what += " holding " + ", ".join(st["holds"])
            elif st["status"] == "waiting":
                what += f" #{st['order']} for " + ", ".join(st["need"])
            parts.append(f"{name} {what}")
        for name, why in event.get("failed", {}).items():
            parts.append(f"{name} FAILED {why}")
        return f"{event['time']:8.2f}s  arbiter: " + "; ".join(parts)
    if event["event"] == "percepts":
        return (f"{event['time']:8.2f}s  percepts: " + (", ".join(event["facts"]) or "(none)")
                + ("" if not event["rejected"] else
                   "  REJECTED " + "; ".join(f"{r['fact']}: {r['reason']}"
                                             for r in event["rejected"])))
    if event["event"] == "message":
        return f"{event['time']:8.2f}s  message {event['message']} from {event['from']}" + (
            f"  ({event['note']})" if event.get("note") else "")
    if event["event"] == "hook":
        parts = [f"{event['time']:8.2f}s  hook {event['hook']}"]
        for m in event["messages"]:
            parts.append(f"  send {m['message']} to {m['to']}")
        if event["remember"]:
            parts.append("  remember " + ", ".join(event["remember"]))
        if event["forget"]:
            parts.append("  forget " + ", ".join(event["forget"]))
        return "".join(parts)
    if event["event"] == "warning":
        return f"{event['time']:8.2f}s  warning: {event['message']}"
    if event["event"] == "note":
        return f"{event['time']:8.2f}s  note: {event['note']}"
    if event["event"] == "task":
        return f"{event['time']:8.2f}s  {event['what']} task {event['task']}: {event['call']}"
    if event["event"] == "store":
        parts = [f"{event['time']:8.2f}s  store"]
        for part in ("percepts", "beliefs"):
            if event[part]["add"]:
                parts.append(f"  {part} + " + ", ".join(event[part]["add"]))
            if event[part]["remove"]:
                parts.append(f"  {part} - " + ", ".join(event[part]["remove"]))
        if event["globals"]:
            parts.append("  globals " + ", ".join(f"${k} = {v}"
                                                 for k, v in event["globals"].items()))
        return "".join(parts)
    return json.dumps(event)


TEXT_LEAVES_OUT = frozenset({"store"})
"""Events the text form of ``teleor trace`` leaves out: a ``store`` event repeats, as
changes, what the percepts, rounds and hooks before it say (the JSON-lines form has it)."""
