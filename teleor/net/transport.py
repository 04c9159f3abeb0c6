"""The transport: an agent's mailbox and its robot link, as one interface.

An agent process (:mod:`teleor.net.process`) talks to the world only through a
:class:`Transport`: it registers a name (:meth:`Transport.start`), sends to an address
(:meth:`Transport.send`, the runtime's Router), receives (:class:`Events.message`), follows
the program's subscriptions (:meth:`Transport.follow`), knows who is online
(:meth:`Transport.online`, :class:`Events.presence`), and drives a robot
(:meth:`Transport.robot`: controls out, percept batches in).  Two implementations:

- :mod:`teleor.net.mqtt` (``mqtt://``, ``mqtts://``): JSON payloads on an MQTT broker;
- :mod:`teleor.net.pedro` (``pedro://``): Pedro's text terms over TCP, the router of
  TeleoR 1.0, whose agents, robot interfaces and simulators it talks to unchanged.

:func:`teleor.net.transports.open_transport` picks one by the URL's scheme; the process
never knows which it has.  docs/messaging.md sets them side by side.

Everything a transport reads from the network reaches the process already decoded: a
message as a term with its sender (:class:`Incoming`), a percept batch as terms
(:class:`Batch`); every fault in the input is :meth:`Events.fault` (a code of
:mod:`teleor.net.wire`, where, and a message a user can act on) and never an exception
out of the transport's thread.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

from teleor.logic.terms import Term
from teleor.net.address import Address
from teleor.runtime.subscriptions import Subscriptions

PUBLICATION_SENDER = "pedro"
"""The sender a published message (``Msg to pedro``) is delivered from, as in TeleoR 1.0."""


class TransportError(RuntimeError):
    """The router cannot be reached or refused us (the name is taken, bad credentials):
    a message for the user."""


@dataclass(frozen=True)
class Incoming:
    """A message for the program: ``handle_message(message, sender)``."""
    message: Term
    sender: str                 # name@host, or "pedro" for a publication
    id: str                     # unique per message: redeliveries are dropped by it
    sent: float | None          # the sender's wall clock, where the transport carries it
    origin: str                 # who sent it, for the trace (a publisher's address where known)
    where: str                  # where it arrived, for diagnostics (a topic, a Pedro thread)
    publication: bool = False


@dataclass(frozen=True)
class Batch:
    """A percept batch from the robot: a full set (``kind`` "percepts", convention
    ``all``) or changes (``kind`` "delta": ``facts`` added, ``remove`` patterns removed)."""
    t: float | None
    kind: str
    facts: list[Term]
    remove: list[Term]
    where: str = "percepts"


class Events(Protocol):
    """What the process hears from its transport (called from the transport's threads)."""

    def message(self, m: Incoming) -> None: ...

    def fault(self, code: str, where: str, message: str) -> None: ...

    def presence(self, address: str, online: bool, reason: str) -> None: ...

    def connection(self, what: str, detail: str) -> None: ...

    def batch(self, b: Batch) -> None: ...

    def robot_presence(self, online: bool, reason: str) -> None: ...

    def sent(self, message: Term, to: Term, mid: str) -> None: ...

    def send_failed(self, message: Term, to: Term, why: str) -> None: ...


class RobotLink(Protocol):
    """The agent's robot: a RobotInterface (teleor.runtime.controls) over the transport."""
    name: str
    sent: int

    def start(self, action: Term) -> None: ...

    def stop(self, action: Term) -> None: ...

    def modify(self, old: Term, new: Term) -> None: ...

    def do(self, action: Term) -> None: ...

    def ack(self) -> None:
        """After the round that took the latest batch (a simulator in lockstep waits)."""

    def finish(self) -> None:
        """The agent stops: its last word to the robot (TeleoR 1.0's ``finish``)."""


class Transport(Protocol):
    kind: str                   # "mqtt" or "pedro"
    noun: str                   # what its users call the router: "broker", "router"

    @property
    def connects(self) -> int:
        """Connections so far (1 after start; more after reconnects)."""

    @property
    def me(self) -> Address:
        """This agent's address (on Pedro known once connected: the router's view of
        this machine)."""

    @property
    def connected(self) -> bool: ...

    def url(self) -> str: ...

    def start(self, timeout: float = 10.0) -> None:
        """Connect and register the name; TransportError if that cannot be done."""

    def stop(self, timeout: float = 3.0) -> None:
        """Say goodbye (offline, deregister), wait for what is in flight, disconnect."""

    def send(self, message: Term, to: Term, sender: Term | None = None) -> None:
        """The runtime's Router: ``Msg to Handle`` (``pedro`` publishes; a bare name is an
        agent on this host).  A message that cannot go is ``Events.send_failed``."""

    def robot(self, name: str) -> RobotLink:
        """The link to robot ``name`` (made before :meth:`start`)."""

    def online(self, address: str) -> bool | None:
        """True / False as far as the transport knows; None when it cannot tell."""

    def follow(self, subscriptions: Subscriptions) -> None:
        """Subscribe to what the program subscribes to, now and as it changes."""


class NoRobot:
    """An agent without a robot link: its controls are counted (and traced), not sent."""

    name = ""

    def __init__(self) -> None:
        self.sent = 0

    def start(self, action: Term) -> None:
        self.sent += 1

    def stop(self, action: Term) -> None:
        self.sent += 1

    def modify(self, old: Term, new: Term) -> None:
        self.sent += 1

    def do(self, action: Term) -> None:
        self.sent += 1

    def ack(self) -> None:
        return None

    def finish(self) -> None:
        return None

