"""Agent processes on a real MQTT broker: what is MQTT's own (retained presence records
and last wills, a send to an agent never online, JSON payloads read strictly, bad input
from the broker, bad options).  What both transports do alike is in test_transports.py,
tested against each."""

from __future__ import annotations

import json
import signal
import time
from pathlib import Path

from tests.net.broker import BrokerProc, Peer, agent, trace_events, wait_until

P = "tests/net/programs"


def pongs(peer: Peer) -> list[str]:
    return [m["msg"] for m in peer.payloads("/inbox")]


def test_message_round_trip_and_presence(broker: BrokerProc, tmp_path: Path) -> None:
    watcher = Peer(broker)
    watcher.subscribe("teleor/agent/lab/echo1/presence")
    peer = Peer(broker, address="t1@test")
    a = agent(broker, f"{P}/echo.tr", "echo1", trace=tmp_path / "t.jsonl")
    try:
        assert watcher.wait(lambda: any(p.get("online") for p in watcher.payloads("presence")))
        peer.send("echo1@lab", "ping(7)")
        assert peer.wait(lambda: "pong(7)" in pongs(peer)), a.err()
        m = peer.payloads("/inbox")[0]
        assert m["from"] == "echo1@lab" and m["to"] == "t1@test" and m["id"] and m["sent"] > 0
    finally:
        assert a.stop() == 0
    ev = trace_events(tmp_path / "t.jsonl")
    kinds = {e["event"] for e in ev}
    assert {"received", "sent", "hook", "arbiter"} <= kinds
    hook = next(e for e in ev if e["event"] == "hook")
    assert hook["remember"] == ["got(7)"]
    # a clean shutdown publishes the retained offline record itself
    assert watcher.wait(lambda: any(p.get("online") is False and p.get("reason") == "shut down"
                                    for p in watcher.payloads("presence")))
    peer.close()
    watcher.close()


def test_last_will_when_the_process_dies(broker: BrokerProc) -> None:
    watcher = Peer(broker)
    watcher.subscribe("teleor/agent/lab/doomed/presence")
    a = agent(broker, f"{P}/echo.tr", "doomed")
    a.stop(signal.SIGKILL)
    assert watcher.wait(lambda: any(p.get("online") is False and
                                    p.get("reason") == "connection lost"
                                    for p in watcher.payloads("presence")), 20)
    watcher.close()


def test_send_to_an_absent_agent_is_a_send_failed_belief(broker: BrokerProc,
                                                        tmp_path: Path) -> None:
    a = agent(broker, f"{P}/notify.tr", "notifier", "--task", "notify(ghost@nowhere)",
              trace=tmp_path / "t.jsonl")
    try:
        assert wait_until(lambda: any("beep(ghost@nowhere)" in e["actions"] for e in
                                      trace_events(tmp_path / "t.jsonl", "round")))
    finally:
        a.stop()
    beliefs = trace_events(tmp_path / "t.jsonl", "beliefs")
    assert beliefs[0]["remember"] == ["send_failed(hello, ghost@nowhere)"]
    assert "[net-send-failed]" in a.err() and "ghost@nowhere" in a.err()
    assert not trace_events(tmp_path / "t.jsonl", "sent")


def test_bad_input_is_a_diagnostic_and_the_agent_carries_on(broker: BrokerProc,
                                                           tmp_path: Path) -> None:
    peer = Peer(broker, address="t2@test")
    a = agent(broker, f"{P}/echo.tr", "sturdy", "--max-message-bytes", "2000",
              trace=tmp_path / "t.jsonl")
    inbox = "teleor/agent/lab/sturdy/inbox"
    ok = {"from": "t2@test", "to": "sturdy@lab", "id": "x", "sent": time.time()}
    cases = {
        "net-bad-json": b"{not json",
        "net-oversized": json.dumps({**ok, "msg": "note(" + "a" * 3000 + ")"}).encode(),
        "net-bad-field": json.dumps({"from": "t2@test", "to": "sturdy@lab"}).encode(),
        "net-wrong-addressee": json.dumps({**ok, "to": "other@lab", "msg": "ping(1)"}).encode(),
        "net-unparsable": json.dumps({**ok, "id": "u", "msg": "ping(1"}).encode(),
        "net-ill-typed": json.dumps({**ok, "id": "i", "msg": "ping(seven)"}).encode(),
    }
    try:
        for code, payload in cases.items():
            peer.publish(inbox, payload)
        peer.publish(inbox, b"\xff\xfe")
        peer.publish(inbox, json.dumps([1, 2]).encode())
        peer.send("sturdy@lab", "ping(X)")          # not ground
        mid = peer.send("sturdy@lab", "ping(1)")
        peer.send("sturdy@lab", "ping(1)", mid)      # a redelivery: dropped by its id
        peer.send("sturdy@lab", "ping(2)")
        assert peer.wait(lambda: "pong(2)" in pongs(peer)), a.err()
        time.sleep(0.3)
    finally:
        a.stop()
    err = a.err()
    for code in cases:
        assert f"[{code}]" in err, (code, err)
    assert err.count("[net-bad-json]") == 2 and err.count("[net-bad-field]") == 2
    assert "has variables" in err
    assert pongs(peer) == ["pong(1)", "pong(2)"]     # each once, nothing else
    diags = trace_events(tmp_path / "t.jsonl", "diagnostic")
    assert len(diags) == len(cases) + 3
    assert len(trace_events(tmp_path / "t.jsonl", "duplicate")) == 1
    peer.close()


def test_bad_options_are_errors_not_tracebacks(broker: BrokerProc) -> None:
    from tests.net.broker import PY, Proc
    for extra, text in ((["--broker", "http://x"], "mqtt://HOST:PORT"),
                        (["--name", "Bad"], "must start with a lower-case"),
                        (["--robot", "arms"], "mqtt:ROBOT"),
                        (["--broker", "mqtt://127.0.0.1:1"], "cannot connect to the broker")):
        args = [PY, "-m", "teleor", "agent", f"{P}/echo.tr", "--name", "ok", "--host", "lab",
                "--broker", broker.url, *extra]
        p = Proc(args, ready=None)
        assert p.wait(30) == 2
        assert text in p.err() and "Traceback" not in p.err(), p.err()


def test_robot_link_percepts_in_bad_facts_reported(broker: BrokerProc, tmp_path: Path) -> None:
    robot = Peer(broker)
    robot.subscribe("teleor/robot/lamp3/controls")
    a = agent(broker, f"{P}/tasks.tr", "lit", "--robot", "mqtt:lamp3", "--task", "shine(red)",
              trace=tmp_path / "t.jsonl")
    try:
        assert robot.wait(lambda: robot.controls())
        robot.publish("teleor/robot/lamp3/percepts", b"{bad")
        robot.publish("teleor/robot/lamp3/percepts",
                      json.dumps({"t": 1, "percepts": ["light(", "light(X)", "light(red)"]}))
        assert robot.wait(lambda: len(robot.controls()) == 2)
    finally:
        a.stop()
    assert robot.controls() == \
        ["start(glow(red))", "stop(glow(red))"]
    assert "[net-bad-json]" in a.err() and a.err().count("[net-bad-percept]") == 2
    rounds = trace_events(tmp_path / "t.jsonl", "round")
    assert rounds[-1]["stack"][0]["rule"] == 1      # the goal: light(red) is perceived


def test_bad_program_or_task_is_exit_2(broker: BrokerProc, tmp_path: Path) -> None:
    from tests.net.broker import PY, Proc
    bad = tmp_path / "bad.tr"
    bad.write_text("foo(X) { true ~> \n")
    for args, text in (([str(bad)], "bad.tr:"),
                       ([f"{P}/tasks.tr", "--task", "shine(X)"], "not a ground call")):
        p = Proc([PY, "-m", "teleor", "agent", *args, "--name", "x", "--host", "lab",
                  "--broker", broker.url], ready=None)
        assert p.wait(30) == 2
        assert text in p.err() and "Traceback" not in p.err(), p.err()


def test_status_table_shows_tasks_and_counts() -> None:
    import io

    from rich.console import Console

    from teleor.lang.parser import parse_file
    from teleor.logic.terms import Atom, Struct
    from teleor.net.process import AgentProcess, status_table
    from teleor.net.transports import Spec
    from teleor.runtime.evaluator import Program
    prog = Program(parse_file(f"{P}/tasks.tr").program)
    p = AgentProcess(prog, [("shine_red", Struct("shine", (Atom("red"),)))],
                     Spec("mqtt://127.0.0.1:1", "s", "lab"))
    out = io.StringIO()
    Console(file=out, width=100).print(status_table(p))
    text = out.getvalue()
    assert "s@lab" in text and "RECONNECTING" in text and "shine_red" in text
    assert "sent 0" in text and "received 0" in text


