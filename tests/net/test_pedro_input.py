"""Bad input from a Pedro router never stops an agent: a malformed term, a half line, an
oversized line, a line that is not UTF-8, a router that vanishes in the middle of a line,
each is refused with a diagnostic (stderr and the trace), and nothing else is lost: the
messages around them are answered, and after the router comes back the agent registers
again and answers again.  The router here is the test's own (tests/net/pedro_router.py),
so it can send what a real one never would."""

from __future__ import annotations

from pathlib import Path

from tests.net.broker import PY, Proc, trace_events, wait_until
from tests.net.pedro_router import FakeRouter

ME = "sturdy @ '127.0.0.1'"
PEER = "tester @ '127.0.0.1'"


def _msg(body: str, to: str = ME, sender: str = PEER) -> bytes:
    return f"0 p2pmsg({to}, {sender}, {body})\n".encode()


def _pong(r: FakeRouter, n: int) -> str | None:
    return r.requested(lambda t: t.startswith("p2pmsg(") and f"pong({n})" in t)


def test_bad_lines_are_refused_and_the_agent_carries_on(tmp_path: Path) -> None:
    r = FakeRouter()
    trace = tmp_path / "t.jsonl"
    a = Proc([PY, "-m", "teleor", "agent", "tests/net/programs/echo.tr", "--name", "sturdy",
              "--broker", r.url, "--quiet", "--max-message-bytes", "2000", "--trace",
              str(trace)])
    try:
        assert r.requested(lambda t: t == "register(sturdy)")
        r.send(_msg("ping(1)"))
        reply = _pong(r, 1)
        assert reply == f"p2pmsg({PEER}, messages : {ME}, pong(1))", r.log
        cases = {
            "net-unparsable": _msg("ping(1"),
            "net-oversized": b"0 note(" + b"a" * 3000 + b")\n",
            "net-bad-field": b"zero p2pmsg(a, b, c)\n",
            "net-wrong-addressee": _msg("ping(3)", to="other @ '127.0.0.1'"),
            "net-ill-typed": _msg("ping(seven)"),
        }
        for payload in cases.values():
            r.send(payload)
        r.send(b"\xff\xfe\n")                       # not UTF-8
        r.send(b"0 hello(world)\n")                 # rock 0, but not p2pmsg(To, From, Msg)
        r.send(_msg("ping(3)", sender="42"))        # a sender that is not an address
        r.send(_msg("ping(X)"))                     # not ground
        r.send(b"0 " + b"b" * 2500)                 # an oversized line, in two parts
        r.send(b"c" * 100 + b"\n")
        line = _msg("ping(2)")
        r.send(line[:17])                           # a line in two pieces is one line
        r.send(line[17:])
        assert _pong(r, 2), (r.log, a.err())
        # the router vanishes in the middle of a line: refused; the agent reconnects
        r.send(b"0 p2pmsg(sturdy @ '127.0.0.1', tester @ '127")
        r.vanish()
        assert r.wait_connected(2, 20), a.err()
        assert r.requested(lambda t: t == "register(sturdy)" and r.log.count(t) == 2, 20)
        r.send(_msg("ping(4)"))
        assert _pong(r, 4), (r.log, a.err())
        assert wait_until(lambda: any(e.get("what") == "connected" and "connection 2" in
                                      e.get("detail", "")
                                      for e in trace_events(trace, "connection")))
    finally:
        assert a.stop() == 0, a.err()
        r.close()
    err = a.err()
    assert "Traceback" not in err, err
    for code in cases:
        assert f"[{code}]" in err, (code, err)
    assert err.count("[net-unparsable]") == 3          # ping(1, not UTF-8, ping(X)
    assert err.count("[net-bad-field]") == 3           # no rock, not p2pmsg, bad sender
    assert err.count("[net-oversized]") == 2
    assert "[net-truncated]" in err and "has variables" in err
    diags = trace_events(trace, "diagnostic")
    assert len(diags) == len(cases) + 6
    got = [e["message"] for e in trace_events(trace, "received")]
    assert got == ["ping(1)", "ping(2)", "ping(4)"]      # each once, nothing else
    lost = [e for e in trace_events(trace, "connection") if e["what"] == "lost"]
    assert len(lost) == 1


def test_a_router_that_is_not_pedro_is_a_clear_error(tmp_path: Path) -> None:
    import socket
    import threading
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(1)
    port = srv.getsockname()[1]

    def answer() -> None:
        c, _ = srv.accept()
        c.sendall(b"HTTP/1.0 400 Bad Request\r\n\r\n")
        c.close()
    threading.Thread(target=answer, daemon=True).start()
    p = Proc([PY, "-m", "teleor", "agent", "tests/net/programs/echo.tr", "--name", "x",
              "--broker", f"pedro://127.0.0.1:{port}"], ready=None)
    assert p.wait(30) == 2
    assert "is not a Pedro router" in p.err() and "Traceback" not in p.err(), p.err()
    srv.close()
    closed = Proc([PY, "-m", "teleor", "agent", "tests/net/programs/echo.tr", "--name", "x",
                   "--broker", "pedro://127.0.0.1:1"], ready=None)
    assert closed.wait(30) == 2
    assert "cannot connect to the Pedro router" in closed.err(), closed.err()


def test_thread_addresses_and_bare_names_go_out_as_pedro_writes_them(tmp_path: Path) -> None:
    """`Msg to t7:tester@host` keeps the thread (as to_thread does), a bare name is an
    agent on this host, `to pedro` is a notification; a message to an agent the router
    refuses is a send_failed belief."""
    r = FakeRouter()
    trace = tmp_path / "t.jsonl"
    a = Proc([PY, "-m", "teleor", "agent", "tests/net/programs/relay.tr", "--name", "relay",
              "--broker", r.url, "--quiet", "--trace", str(trace)])
    me = "relay @ '127.0.0.1'"
    try:
        assert r.requested(lambda t: t == "register(relay)")
        for body in ("relay(ping(1), t7 : tester @ '127.0.0.1')", "relay(ping(2), tester)",
                     "relay(news(n, 3), pedro)", "relay(ping(go('$none_')), tester)"):
            r.send(_msg(body, to=me))
        sent = [f"p2pmsg(t7 : {PEER}, messages : {me}, ping(1))",
                f"p2pmsg({PEER}, messages : {me}, ping(2))", "news(n, 3)",
                f"p2pmsg({PEER}, messages : {me}, ping(go('$none_')))"]
        for line in sent:
            assert r.requested(lambda t: t == line), (line, r.log)
        assert wait_until(lambda: len(trace_events(trace, "sent")) == 4)
    finally:
        a.stop()
        r.close()
    assert [(e["message"], e["to"]) for e in trace_events(trace, "sent")] == [
        ("ping(1)", "t7:tester@127.0.0.1"), ("ping(2)", "tester"), ("news(n, 3)", "pedro"),
        ("ping(go())", "tester")]
    assert "Traceback" not in a.err()


def test_the_percept_conventions_of_teleor1s_robot_interface() -> None:
    from teleor.logic.terms import term_text
    from teleor.net import robot1

    def dec(text: str, conv: str) -> tuple[str, list[str], list[str], int]:
        d = robot1.decode(P.from_wire(P.read(text)), conv)
        return (d.kind, [term_text(f) for f in d.facts], [term_text(f) for f in d.remove],
                len(d.refused))
    from teleor.logic import prolog_text as P
    assert dec("[on(1, 2), holding, see(a, 3)]", "all") == \
        ("percepts", ["on(1, 2)", "holding()", "see(a, 3)"], [], 0)
    assert dec("holding", "all") == ("percepts", ["holding()"], [], 0)
    assert dec("[r_(on(1, 2)), f_(on_table(1, t)), fa_(on(_, _)), u_(see_at(!(r1), b, 3, left)),"
               " u_(level(low)), radar(5)]", "updates") == \
        ("delta", ["on(1, 2)", "see_at(r1, b, 3, left)", "level(low)"],
         ["on_table(1, t)", "on(_G0, _G1)", "see_at(r1, _G0, _G1, _G2)", "level(_G0)"], 1)
    assert dec("[r_(on(1, 2))]", "all")[3] == 1
    assert robot1.is_updates(robot1.elements(P.read("[r_(a), f_(b)]")))
    assert not robot1.is_updates(robot1.elements(P.read("[r_(a), b]")))
    assert robot1.encode_updates([], []) is None
    a, b = P.read("on(1, 2)"), P.read("on(2, 3)")
    assert term_text(robot1.encode_updates([a], [b]) or a) == "[f_(on(1, 2)), r_(on(2, 3))]"
    assert robot1.read_actions(P.read("actions(t1, [go(1), stop])")) is not None
    assert robot1.read_actions(P.read("actions(t1, oops)")) == ("t1", [])
    assert robot1.read_actions(P.read("finish")) is None
