"""Control requests from the browser view's page (off unless ``--web-control``).

A page sends ``{"kind": "control", "id": N, "op": OP, ...}`` over its WebSocket:

* ``{"op": "start", "task": "[NAME=]CALL"}``: start a task (read as ``--task`` reads it,
  with its refusals: teleor.tasks);
* ``{"op": "kill", "task": NAME}``: kill a task (its robot actions stop, its resources
  are released);
* ``{"op": "message", "message": TERM, "from": ADDRESS}``: deliver a message to the
  agent's ``handle_message`` (``from`` defaults to ``web``);
* ``{"op": "pause"}``, ``{"op": "resume"}``: pause and resume the simulated world.

Every request gets a reply, ``{"kind": "reply", "id": N, "ok": BOOL, "message": TEXT}``;
a request that is malformed, not allowed, or refused by the run is answered ``ok: false``
with the reason, which the page shows.  A run that takes controls implements
:class:`Controller`; it carries each request out on its own thread.
"""

from __future__ import annotations

import json
from concurrent.futures import Future
from dataclasses import dataclass
from typing import Protocol

OPS = ("start", "kill", "message", "pause", "resume")
MAX_TEXT = 4096
"""The longest task call or message a request may carry (characters)."""


class Refused(Exception):
    """A control request that is not carried out, and why."""

    def __init__(self, message: str) -> None:
        super().__init__(message)
        self.message = message


@dataclass(frozen=True)
class Request:
    id: int | None
    op: str                 # one of OPS
    text: str = ""          # start: the task; kill: its name; message: the message
    sender: str = "web"     # message: who it is from


class Controller(Protocol):
    """What a run that takes controls offers: each request is done on the run's own
    thread; the future is given the reply's text, or a :class:`Refused`."""

    def submit(self, request: Request) -> "Future[str]": ...


def request_id(raw: str) -> int | None:
    """The id of a request, if it has a readable one (for the reply to a bad request)."""
    try:
        data = json.loads(raw)
    except (ValueError, RecursionError):
        return None
    rid = data.get("id") if isinstance(data, dict) else None
    return rid if isinstance(rid, int) and not isinstance(rid, bool) else None


def read_request(data: object) -> Request:
    """A control request of the page, checked; Refused saying what is wrong with it."""
    if not isinstance(data, dict):
        raise Refused("a control request is a JSON object: "
                      '{"kind": "control", "id": N, "op": ...}')
    rid = data.get("id")
    if rid is not None and (not isinstance(rid, int) or isinstance(rid, bool)):
        raise Refused("a control request's `id` is a number")
    op = data.get("op")
    if op not in OPS:
        raise Refused(f"`op` is one of {', '.join(OPS)}; not {json.dumps(op)}")

    def text(key: str, what: str, default: str | None = None) -> str:
        v = data.get(key, default)
        if not isinstance(v, str) or not v.strip():
            raise Refused(f"a `{op}` request needs `{key}`: {what}")
        if len(v) > MAX_TEXT or "\n" in v or "\r" in v:
            raise Refused(f"`{key}` is one line of at most {MAX_TEXT} characters")
        return v.strip()
    if op == "start":
        return Request(rid, op, text("task", "the task, [NAME=]CALL"))
    if op == "kill":
        return Request(rid, op, text("task", "the name of the task to kill"))
    if op == "message":
        return Request(rid, op, text("message", "the message, a term"),
                       text("from", "the sender's address", "web"))
    return Request(rid, op)
