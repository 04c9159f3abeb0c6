"""The JSON payloads on the broker (docs/messaging.md), read strictly.

A message::

    {"from": "a@h", "to": "b@h", "msg": "<TeleoR term>", "id": "<unique>", "sent": 1.5e9}

a percept batch (the percept-script shapes, docs/percepts.md)::

    {"t": 3.2, "percepts": ["on(1, table1)", ...]}
    {"t": 3.3, "add": [...], "remove": [...]}

a control (the trace's control text), and an agent's acknowledgement of a percept batch::

    {"from": "a@h", "id": "<unique>", "sent": 1.5e9, "control": "start(pickup(arm1, 2, table1))"}
    {"from": "a@h", "id": "<unique>", "sent": 1.5e9, "ack": 3.2}

Everything read from the broker goes through :func:`decode_message`,
:func:`decode_percepts` or :func:`decode_control`; anything wrong is a :class:`WireError`
with a code (``net-…``) and a message a user can act on, never an exception out of the
network thread.
"""

from __future__ import annotations

import itertools
import json
import os
import time
from dataclasses import dataclass
from typing import Any, Callable

from teleor.diagnostics import DiagnosticError
from teleor.logic.builtins import EvalError
from teleor.logic.terms import Atom, Struct, Term, deref, is_ground, term_text
from teleor.net.address import PUBLISH_TO, Address, AddressError
from teleor.runtime.controls import ControlKind

from teleor.net.options import MAX_BYTES

"""The largest payload read (bytes); larger ones are refused with ``net-oversized``."""

# diagnostic codes of the network layer (docs/messaging.md lists each with an example)
BAD_JSON = "net-bad-json"
OVERSIZED = "net-oversized"
BAD_FIELD = "net-bad-field"
WRONG_ADDRESSEE = "net-wrong-addressee"
UNPARSABLE = "net-unparsable"
ILL_TYPED = "net-ill-typed"
REFUSED = "net-refused"
SEND_FAILED = "net-send-failed"
BAD_PERCEPT = "net-bad-percept"
BAD_CONTROL = "net-bad-control"
DUPLICATE = "net-duplicate"
TRUNCATED = "net-truncated"
SUBSCRIPTION_REFUSED = "net-subscription-refused"
CODES = (BAD_JSON, OVERSIZED, BAD_FIELD, WRONG_ADDRESSEE, UNPARSABLE, ILL_TYPED, REFUSED,
         SEND_FAILED, BAD_PERCEPT, BAD_CONTROL, DUPLICATE, TRUNCATED, SUBSCRIPTION_REFUSED)


class WireError(ValueError):
    def __init__(self, code: str, message: str) -> None:
        super().__init__(message)
        self.code = code
        self.message = message


TermParser = Callable[[str], Term]


def term_parser(db: Any) -> TermParser:
    """A parser of one TeleoR term in program syntax (``retry(close_gripper())``,
    ``[1, 2]``, ``bill@phone.home``), with the program's database (for arithmetic and
    constructors); raises WireError ``net-unparsable``."""
    from teleor.logic.ground import term_of
    from teleor.lang.parser import parse_query

    def parse(text: str) -> Term:
        if "\n" in text or "\r" in text:
            raise WireError(UNPARSABLE, "a term is written on one line")
        try:
            t = term_of(parse_query(f"msg_({text})", "<message>"), db)  # type: ignore[arg-type]
        except DiagnosticError as err:
            raise WireError(UNPARSABLE, f"`{_short(text)}` is not a term: "
                                        f"{err.diagnostics[0].message}") from None
        except (EvalError, RecursionError, TypeError, ValueError) as err:
            raise WireError(UNPARSABLE, f"`{_short(text)}`: {err}") from None
        t = deref(t)
        if type(t) is not Struct or t.name != "msg_" or len(t.args) != 1:
            raise WireError(UNPARSABLE, f"`{_short(text)}` is not one term")
        return t.args[0]
    return parse


def bare_parser() -> TermParser:
    """A term parser without a program (robots: actions are plain terms)."""
    from teleor.lang import ast as A
    from teleor.logic.compile import Database
    return term_parser(Database.load(A.Program(())))


def _short(text: str, n: int = 80) -> str:
    return text if len(text) <= n else text[:n] + "…"


def _load(payload: bytes, limit: int) -> dict[str, Any]:
    if len(payload) > limit:
        raise WireError(OVERSIZED, f"a payload of {len(payload)} bytes (the limit is {limit})")
    try:
        obj = json.loads(payload.decode("utf-8"))
    except UnicodeDecodeError:
        raise WireError(BAD_JSON, "the payload is not UTF-8 text") from None
    except json.JSONDecodeError as err:
        raise WireError(BAD_JSON, f"the payload is not JSON: {err.msg} at column "
                                  f"{err.colno}") from None
    except RecursionError:
        raise WireError(BAD_JSON, "the payload nests too deeply") from None
    if not isinstance(obj, dict):
        raise WireError(BAD_FIELD, "the payload must be a JSON object")
    return obj


def _str_field(obj: dict[str, Any], key: str) -> str:
    v = obj.get(key)
    if not isinstance(v, str) or not v:
        raise WireError(BAD_FIELD, f'"{key}" must be a non-empty string')
    return v


def _time_field(obj: dict[str, Any], key: str) -> float:
    v = obj.get(key)
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise WireError(BAD_FIELD, f'"{key}" must be a number (seconds)')
    return float(v)


@dataclass(frozen=True)
class WireMessage:
    sender: Address
    to: Address | None          # None: a publication (sent ``to pedro``)
    text: str
    id: str
    sent: float


_seq = itertools.count(1)
_session = os.urandom(4).hex()


def new_id(sender: str) -> str:
    """Unique per sender process: the address, a random session tag, a sequence number."""
    return f"{sender}/{_session}/{next(_seq)}"


def encode_message(sender: Address, to: Address | None, msg: Term, mid: str | None = None,
                   sent: float | None = None) -> bytes:
    return json.dumps({"from": str(sender), "to": PUBLISH_TO if to is None else str(to),
                       "msg": term_text(msg),
                       "id": mid or new_id(str(sender)),
                       "sent": time.time() if sent is None else sent}).encode()


def decode_message(payload: bytes, limit: int = MAX_BYTES) -> WireMessage:
    obj = _load(payload, limit)
    unknown = set(obj) - {"from", "to", "msg", "id", "sent"}
    if unknown:
        raise WireError(BAD_FIELD, f"unknown field(s) {', '.join(sorted(unknown))}")
    try:
        sender = Address.parse(_str_field(obj, "from"))
        to_text = _str_field(obj, "to")
        to = None if to_text == PUBLISH_TO else Address.parse(to_text)
    except AddressError as err:
        raise WireError(BAD_FIELD, str(err)) from None
    return WireMessage(sender, to, _str_field(obj, "msg"), _str_field(obj, "id"),
                       _time_field(obj, "sent"))


@dataclass(frozen=True)
class PerceptBatch:
    t: float
    kind: str                   # "percepts" (all) or "delta" (add / remove)
    facts: list[str]
    remove: list[str]


def encode_percepts(t: float, facts: list[str]) -> bytes:
    return json.dumps({"t": round(t, 6), "percepts": facts}).encode()


def decode_percepts(payload: bytes, limit: int = MAX_BYTES * 16) -> PerceptBatch:
    obj = _load(payload, limit)
    unknown = set(obj) - {"t", "percepts", "add", "remove", "id"}
    if unknown:
        raise WireError(BAD_FIELD, f"unknown field(s) {', '.join(sorted(unknown))}")
    t = _time_field(obj, "t")

    def facts(key: str) -> list[str]:
        v = obj.get(key, [])
        if not isinstance(v, list) or not all(isinstance(x, str) for x in v):
            raise WireError(BAD_FIELD, f'"{key}" must be a list of facts written as strings')
        return list(v)
    if "percepts" in obj:
        return PerceptBatch(t, "percepts", facts("percepts"), [])
    if "add" in obj or "remove" in obj:
        return PerceptBatch(t, "delta", facts("add"), facts("remove"))
    raise WireError(BAD_FIELD, 'a percept batch has "percepts" or "add"/"remove"')


# The controls a robot's controls topic carries (a ``redo`` goes out as a stop and a start).
WIRE_KINDS = frozenset({ControlKind.START, ControlKind.STOP, ControlKind.DO, ControlKind.MODIFY})


@dataclass(frozen=True)
class WireControl:
    """A control for the robot: ``start``/``stop``/``do`` ``action``, or ``modify`` ``old``
    into ``action``."""
    sender: Address
    id: str
    sent: float
    kind: ControlKind
    action: Term
    old: Term | None = None


@dataclass(frozen=True)
class WireAck:
    """The agent has answered the percept batch of time ``t`` (its controls went before)."""
    sender: Address
    id: str
    sent: float
    t: float


def encode_control(sender: Address, text: str) -> bytes:
    return json.dumps({"from": str(sender), "id": new_id(str(sender)), "sent": time.time(),
                       "control": text}).encode()


def encode_ack(sender: Address, t: float) -> bytes:
    """The agent has answered the percept batch of time ``t`` (its controls went before)."""
    return json.dumps({"from": str(sender), "id": new_id(str(sender)), "sent": time.time(),
                       "ack": t}).encode()


def decode_control(payload: bytes, parse: TermParser, limit: int = MAX_BYTES
                   ) -> WireControl | WireAck:
    obj = _load(payload, limit)
    unknown = set(obj) - {"from", "id", "sent", "control", "ack"}
    if unknown:
        raise WireError(BAD_FIELD, f"unknown field(s) {', '.join(sorted(unknown))}")
    try:
        sender = Address.parse(_str_field(obj, "from"))
    except AddressError as err:
        raise WireError(BAD_FIELD, str(err)) from None
    if "ack" in obj and "control" not in obj:
        return WireAck(sender, _str_field(obj, "id"), _time_field(obj, "sent"),
                       _time_field(obj, "ack"))
    text = _str_field(obj, "control")
    try:
        c = deref(parse(text))
    except WireError as err:
        raise WireError(BAD_CONTROL, err.message) from None
    ok = type(c) is Struct and c.name in WIRE_KINDS and (
        len(c.args) == (2 if c.name == ControlKind.MODIFY else 1))
    if not ok or not is_ground(c):
        raise WireError(BAD_CONTROL, f"`{_short(text)}` is not start(A), stop(A), do(A) or "
                                     f"modify(Old, New) of ground actions")
    assert type(c) is Struct
    kind = ControlKind(c.name)
    action, old = (c.args[1], c.args[0]) if kind is ControlKind.MODIFY else (c.args[0], None)
    for a in (action, old):
        if a is not None and type(deref(a)) not in (Struct, Atom):
            raise WireError(BAD_CONTROL, f"`{term_text(a)}` is not an action")
    return WireControl(sender, _str_field(obj, "id"), _time_field(obj, "sent"), kind,
                       action, old)


class Seen:
    """Ids already taken (QoS 1 delivers at least once: a redelivery is dropped here),
    the most recent ``size`` of them."""

    def __init__(self, size: int = 100_000) -> None:
        from collections import OrderedDict
        self._ids: OrderedDict[str, None] = OrderedDict()
        self.size = size

    def first(self, mid: str) -> bool:
        if mid in self._ids:
            return False
        self._ids[mid] = None
        if len(self._ids) > self.size:
            self._ids.popitem(last=False)
        return True
