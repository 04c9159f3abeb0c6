"""Agent addresses ``name@host`` and the MQTT topics they map to (docs/messaging.md).

=========================================  ==============================================
``teleor/agent/HOST/NAME/inbox``           messages addressed to ``NAME@HOST``
``teleor/agent/HOST/NAME/presence``        retained ``online`` record; last will ``offline``
``teleor/pub/FUNCTOR/ARITY``               messages sent ``to pedro`` (Pedro-style
                                           publication), seen by agents subscribed to a
                                           pattern with that functor and arity
``teleor/robot/ROBOT/percepts``            percept batches from robot ``ROBOT``
``teleor/robot/ROBOT/controls``            controls to robot ``ROBOT``
``teleor/robot/ROBOT/presence``            the robot's online / offline record
``teleor/robot/ROBOT/state``               the robot's retained summary (simulator)
=========================================  ==============================================

A deployment may put every topic under another root (``--topic-root``), so that several
systems share one broker or a bridge maps them; nothing here assumes one host.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from teleor.logic.terms import Atom, Term, deref, term_text

NAME = re.compile(r"^[a-z][A-Za-z0-9_]*$")
HOST = re.compile(r"^[A-Za-z0-9_]+(\.[A-Za-z0-9_]+)*$")
ROOT = "teleor"
PUBLISH_TO = "pedro"
"""``Msg to pedro`` publishes ``Msg`` to the agents subscribed to a pattern it matches."""


class AddressError(ValueError):
    pass


@dataclass(frozen=True)
class Address:
    name: str
    host: str

    @staticmethod
    def parse(text: str) -> "Address":
        """``name@host`` (a thread prefix ``thread:`` is accepted and ignored: one inbox per
        agent process)."""
        body = text.split(":", 1)[1] if ":" in text.split("@", 1)[0] else text
        if body.count("@") != 1:
            raise AddressError(f"`{text}` is not an agent address name@host")
        name, host = body.split("@")
        if not NAME.match(name):
            raise AddressError(f"`{text}`: the name `{name}` must start with a lower-case "
                               f"letter and hold only letters, digits and _")
        if not HOST.match(host):
            raise AddressError(f"`{text}`: the host `{host}` must be words of letters, "
                               f"digits and _ separated by dots")
        return Address(name, host)

    def __str__(self) -> str:
        return f"{self.name}@{self.host}"


@dataclass(frozen=True)
class Topics:
    root: str = ROOT

    def inbox(self, a: Address) -> str:
        return f"{self.root}/agent/{a.host}/{a.name}/inbox"

    def presence(self, a: Address) -> str:
        return f"{self.root}/agent/{a.host}/{a.name}/presence"

    def all_presence(self) -> str:
        return f"{self.root}/agent/+/+/presence"

    def address_of_presence(self, topic: str) -> Address | None:
        parts = topic.split("/")
        base = self.root.split("/")
        if len(parts) != len(base) + 4 or parts[:len(base)] != base or parts[-1] != "presence":
            return None
        try:
            return Address.parse(f"{parts[-2]}@{parts[-3]}")
        except AddressError:
            return None

    def publication(self, functor: str, arity: int) -> str:
        return f"{self.root}/pub/{functor}/{arity}"

    def robot(self, robot: str, what: str) -> str:
        """``what``: percepts, controls, presence or state."""
        return f"{self.root}/robot/{robot}/{what}"


@dataclass(frozen=True)
class Target:
    """Where ``Msg to Handle`` goes: an agent (and, on Pedro, one of its threads), or every
    subscriber (``address`` None: ``Msg to pedro``)."""
    address: Address | None
    thread: str | None = None


def target(to: Term, me: Address) -> Target:
    """The target of a send: ``pedro`` (a publication), ``name@host``,
    ``thread:name@host``, or a bare ``name`` / ``thread:name``: an agent on this agent's
    host.  AddressError if ``to`` is none of these."""
    t = deref(to)
    if type(t) is not Atom:
        raise AddressError(f"`{term_text(t)}` is not an agent address name@host")
    if t.name == PUBLISH_TO:
        return Target(None)
    text = t.name
    thread = None
    head = text.split("@", 1)[0]
    if ":" in head:
        thread, text = text.split(":", 1)
        if not NAME.match(thread):
            raise AddressError(f"`{t.name}`: the thread `{thread}` must start with a "
                               f"lower-case letter and hold only letters, digits and _")
    if "@" not in text:
        if not NAME.match(text):
            raise AddressError(f"`{t.name}` is not an agent address name@host (or a name "
                               f"on this host)")
        text = f"{text}@{me.host}"
    return Target(Address.parse(text), thread)


def robot_name(text: str) -> str:
    if not NAME.match(text):
        raise AddressError(f"`{text}`: a robot name starts with a lower-case letter and "
                           f"holds only letters, digits and _")
    return text


def default_host() -> str:
    """This machine's name as an address host (characters outside [A-Za-z0-9_.] become _)."""
    import socket
    host = re.sub(r"[^A-Za-z0-9_.]", "_", socket.gethostname()).strip(".") or "localhost"
    host = re.sub(r"\.+", ".", host)
    return host if HOST.match(host) else "localhost"
