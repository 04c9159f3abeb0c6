"""Message sending between agents: the Router protocol and an in-process router.

A rule's ``Msg to Handle`` action (``++`` or among its actions) is handed to the agent's
router after the round.  :class:`InProcessRouter` delivers between agents in one process
(tests, the simulator, replay): one mailbox per handle, in sending order.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import Protocol

from teleor.logic.terms import Term, term_text


@dataclass(frozen=True)
class Message:
    message: Term
    to: Term
    sender: Term | None = None


class Router(Protocol):
    def send(self, message: Term, to: Term, sender: Term | None = None) -> None: ...


class InProcessRouter:
    def __init__(self) -> None:
        self._boxes: dict[str, deque[Message]] = {}
        self.sent: list[Message] = []

    def send(self, message: Term, to: Term, sender: Term | None = None) -> None:
        m = Message(message, to, sender)
        self.sent.append(m)
        self._boxes.setdefault(term_text(to), deque()).append(m)

    def receive(self, handle: Term) -> list[Message]:
        """Take every message waiting for ``handle``, oldest first."""
        box = self._boxes.get(term_text(handle))
        if not box:
            return []
        out = list(box)
        box.clear()
        return out
