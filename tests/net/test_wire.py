"""Addresses, topics and the wire format, without a broker."""

from __future__ import annotations

import json

import pytest

from teleor.lang.parser import parse_text
from teleor.logic.terms import Atom, Struct, term_text
from teleor.net.address import Address, AddressError, Topics, robot_name
from teleor.net.mqtt import Broker, BrokerError
from teleor.net.wire import (Seen, WireError, bare_parser, decode_control, decode_message,
                             decode_percepts, encode_control, encode_message, term_parser)
from teleor.runtime.evaluator import Program


def test_addresses_and_topics() -> None:
    a = Address.parse("bill@phone.home")
    assert (a.name, a.host, str(a)) == ("bill", "phone.home", "bill@phone.home")
    assert Address.parse("t1:bill@phone.home") == a
    for bad in ("bill", "Bill@h", "b@", "b@h/x", "b@h@i", "b@+", "b@#"):
        with pytest.raises(AddressError):
            Address.parse(bad)
    t = Topics()
    assert t.inbox(a) == "teleor/agent/phone.home/bill/inbox"
    assert t.presence(a) == "teleor/agent/phone.home/bill/presence"
    assert t.address_of_presence("teleor/agent/phone.home/bill/presence") == a
    assert t.address_of_presence("teleor/agent/phone.home/bill/inbox") is None
    assert Topics("site/a").inbox(a) == "site/a/agent/phone.home/bill/inbox"
    assert Topics("site/a").address_of_presence("site/a/agent/h/n/presence") == \
        Address("n", "h")
    assert t.publication("news", 2) == "teleor/pub/news/2"
    assert t.robot("arms", "controls") == "teleor/robot/arms/controls"
    with pytest.raises(AddressError):
        robot_name("arms/x")


def test_broker_urls() -> None:
    b = Broker.parse("mqtts://rob:s%40cret@broker.lab:9883", cafile="ca.crt")
    assert (b.host, b.port, b.tls, b.username, b.password, b.cafile) == \
        ("broker.lab", 9883, True, "rob", "s@cret", "ca.crt")
    assert Broker.parse("mqtt://h").port == 1883 and Broker.parse("mqtts://h").port == 8883
    assert Broker.parse("mqtt://u:p@h", username="v").username == "v"
    for bad in ("http://h", "mqtt://", "mqtt://h:99999"):
        with pytest.raises(BrokerError):
            Broker.parse(bad)
    with pytest.raises(BrokerError):
        Broker.parse("mqtts://h", certfile="c.pem")


def test_message_round_trip_and_strict_reading() -> None:
    prog = Program(parse_text("dyn x(int)\n", "p.tr").program)
    parse = term_parser(prog.db)
    me, you = Address("a", "h"), Address("b", "h")
    msg = parse("help(close_gripper(), wait(2, repeat(3)))")
    wm = decode_message(encode_message(me, you, msg, "id1", 5.0))
    assert (wm.sender, wm.to, wm.id, wm.sent) == (me, you, "id1", 5.0)
    assert parse(wm.text) == msg
    assert decode_message(encode_message(me, None, Atom("x"))).to is None   # to pedro
    for text in ("[1, 2, 3]", "bill@phone.home", "f(\"s\", -2.5)", "3 + 4"):
        assert parse(term_text(parse(text))) == parse(text)
    assert parse("3 + 4") == 7
    ok = {"from": "a@h", "to": "b@h", "msg": "x", "id": "1", "sent": 1.0}
    cases = [(b"\xff", "net-bad-json"), (b"[", "net-bad-json"), (b"[1]", "net-bad-field"),
             (json.dumps({**ok, "extra": 1}).encode(), "net-bad-field"),
             (json.dumps({**ok, "sent": "now"}).encode(), "net-bad-field"),
             (json.dumps({**ok, "sent": True}).encode(), "net-bad-field"),
             (json.dumps({**ok, "from": "nobody"}).encode(), "net-bad-field"),
             (json.dumps({**ok, "msg": ""}).encode(), "net-bad-field"),
             (json.dumps({**ok, "msg": "x" * 70000}).encode(), "net-oversized"),
             (b"[" * 100000, "net-oversized")]
    for payload, code in cases:
        with pytest.raises(WireError) as err:
            decode_message(payload)
        assert err.value.code == code, payload[:40]
    for text in ("f(", "a) & b(", "f(x)\ng(y)", "", "X Y"):
        with pytest.raises(WireError) as err:
            parse(text)
        assert err.value.code == "net-unparsable"


def test_percepts_and_controls() -> None:
    b = decode_percepts(b'{"t": 1.5, "percepts": ["on(1, table1)"]}')
    assert (b.t, b.kind, b.facts) == (1.5, "percepts", ["on(1, table1)"])
    d = decode_percepts(b'{"t": 2, "add": ["a"], "remove": ["b"]}')
    assert (d.kind, d.facts, d.remove) == ("delta", ["a"], ["b"])
    for bad in (b'{"percepts": []}', b'{"t": 1}', b'{"t": 1, "percepts": [1]}',
                b'{"t": 1, "percepts": [], "x": 0}'):
        with pytest.raises(WireError):
            decode_percepts(bad)
    parse = bare_parser()
    me = Address("a", "h")
    c = decode_control(encode_control(me, "modify(move(1), move(2))"), parse)
    assert (c.kind, c.old, c.action) == ("modify", Struct("move", (1,)), Struct("move", (2,)))
    c = decode_control(encode_control(me, "start(pickup(arm1, 2, table1))"), parse)
    assert c.kind == "start" and term_text(c.action) == "pickup(arm1, 2, table1)"
    for bad in ("go(x)", "start(X)", "start(3)", "stop(a, b)", "start(f("):
        with pytest.raises(WireError) as err:
            decode_control(encode_control(me, bad), parse)
        assert err.value.code == "net-bad-control", bad


def test_seen_drops_redeliveries_and_forgets_the_oldest() -> None:
    s = Seen(size=3)
    assert s.first("a") and not s.first("a")
    for x in "bcd":
        assert s.first(x)
    assert s.first("a")          # forgotten after three newer ids


def test_a_control_has_a_control_kind_and_an_ack_is_not_a_control() -> None:
    from teleor.net.wire import WireAck, WireControl, encode_ack
    from teleor.runtime.controls import ControlKind
    parse = bare_parser()
    me = Address("a", "h")
    for text, kind in (("start(go(1))", ControlKind.START), ("stop(go(1))", ControlKind.STOP),
                       ("do(beep)", ControlKind.DO),
                       ("modify(go(1), go(2))", ControlKind.MODIFY)):
        c = decode_control(encode_control(me, text), parse)
        assert isinstance(c, WireControl) and c.kind is kind, text
    with pytest.raises(WireError) as err:
        decode_control(encode_control(me, "redo(go(1))"), parse)   # sent as stop, start
    assert err.value.code == "net-bad-control"
    a = decode_control(encode_ack(me, 12.5), parse)
    assert isinstance(a, WireAck) and a.t == 12.5 and a.sender == me


def test_every_network_diagnostic_code_is_in_docs_messaging() -> None:
    """Each code a transport reports is a row of docs/messaging.md's table of bad input
    (net-duplicate is a trace event of its own, `duplicate`, not a diagnostic)."""
    from pathlib import Path

    from teleor.net.wire import CODES, DUPLICATE
    doc = (Path(__file__).resolve().parents[2] / "docs" / "messaging.md").read_text()
    rows = {line.split("`")[1] for line in doc.splitlines() if line.startswith("| `net-")}
    assert rows == set(CODES) - {DUPLICATE}
