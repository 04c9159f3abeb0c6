"""What `teleor agent` does alike on both transports, tested once, against each: MQTT (a
paho peer) and Pedro (the authors' own Pedro client as the peer, TeleoR 1.0's router).
Messages and presence, a send to an agent that went offline, two agent processes, the
allow-list, subscriptions (subscribe/2 with a condition, --subscribe, publications from
`pedro`), the robot link, handle_invalid_message, and a router that restarts."""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from tests.net.broker import trace_events, wait_until
from tests.net.nets import Net

P = "tests/net/programs"


def test_message_round_trip_and_presence(net: Net, tmp_path: Path) -> None:
    peer = net.peer("t1")
    a = net.agent(f"{P}/echo.tr", "echo1", trace=tmp_path / "t.jsonl")
    try:
        peer.send(a.address, "ping(7)")
        assert peer.wait(lambda: "pong(7)" in peer.messages()), a.err()
        peer.send(a.address, "note(hello)")
        assert wait_until(lambda: any(e["remember"] == ["noted(hello)"] for e in
                                      trace_events(tmp_path / "t.jsonl", "hook")))
    finally:
        assert a.stop() == 0, a.err()
        peer.close()
    ev = trace_events(tmp_path / "t.jsonl")
    assert {"received", "sent", "hook", "connection"} <= {e["event"] for e in ev}
    got = trace_events(tmp_path / "t.jsonl", "received")
    assert [(e["message"], e["from"]) for e in got] == \
        [("ping(7)", peer.address), ("note(hello)", peer.address)]
    sent = trace_events(tmp_path / "t.jsonl", "sent")
    assert [(e["message"], e["to"]) for e in sent] == [("pong(7)", peer.address)]


def test_a_send_to_an_agent_that_went_offline_is_a_send_failed_belief(
        net: Net, tmp_path: Path) -> None:
    peer = net.peer("asker")
    gone = net.agent(f"{P}/echo.tr", "gone")
    a = net.agent(f"{P}/relay.tr", "relay", trace=tmp_path / "t.jsonl")
    try:
        peer.send(a.address, f"relay(ping(1), {gone.address})")
        assert wait_until(lambda: any(e["message"] == "ping(1)" for e in
                                      trace_events(tmp_path / "t.jsonl", "sent")))
        assert gone.stop() == 0
        assert wait_until(lambda: any(e["address"] == gone.address and not e["online"]
                                      for e in trace_events(tmp_path / "t.jsonl", "presence")),
                          15), a.err()
        peer.send(a.address, f"relay(ping(2), {gone.address})")
        assert wait_until(lambda: trace_events(tmp_path / "t.jsonl", "beliefs")), a.err()
    finally:
        a.stop()
        gone.stop()
        peer.close()
    beliefs = trace_events(tmp_path / "t.jsonl", "beliefs")
    assert beliefs[0]["remember"] == [f"send_failed(ping(2), {gone.address})"]
    assert "[net-send-failed]" in a.err() and "offline" in a.err()


def test_two_agent_processes_ping_pong(net: Net, tmp_path: Path) -> None:
    echo = net.agent(f"{P}/echo.tr", "echo2")
    pinger = net.agent(f"{P}/pinger.tr", "pinger", "--task", f"go({echo.address}, 20)",
                       trace=tmp_path / "p.jsonl")
    try:
        assert wait_until(lambda: any(e["message"] == "pong(20)" for e in
                                      trace_events(tmp_path / "p.jsonl", "received"))), \
            pinger.err()
    finally:
        pinger.stop()
        echo.stop()
    got = [e["message"] for e in trace_events(tmp_path / "p.jsonl", "received")]
    assert got == [f"pong({i})" for i in range(21)]
    sent = [e["message"] for e in trace_events(tmp_path / "p.jsonl", "sent")]
    assert sent == [f"ping({i})" for i in range(21)]


def test_allow_list_refuses_a_task_start_from_a_stranger(net: Net, tmp_path: Path) -> None:
    boss = net.peer("boss")
    stranger = net.peer("stranger")
    robot = net.robot("lamp")
    a = net.agent(f"{P}/tasks.tr", "worker", "--allow", "boss@*", "--robot",
                  net.robot_option("lamp"), trace=tmp_path / "t.jsonl")
    try:
        stranger.send(a.address, "begin(red)")
        stranger.send(a.address, "chat(hi)")        # no task change: delivered
        assert wait_until(lambda: any(e["remember"] == ["heard(hi)"] for e in
                                      trace_events(tmp_path / "t.jsonl", "hook")))
        boss.send(a.address, "begin(blue)")
        assert robot.wait(lambda: robot.current() == {"glow(blue)"}), a.err()
        boss.send(a.address, "end(blue)")
        assert robot.wait(lambda: robot.current() == set()), a.err()
    finally:
        a.stop()
        boss.close()
        stranger.close()
        robot.close()
    ev = trace_events(tmp_path / "t.jsonl")
    assert not any(e.get("task_name") == "red" for e in ev)
    assert "[net-refused]" in a.err() and stranger.address in a.err()
    assert [e["code"] for e in ev if e["event"] == "diagnostic"] == ["net-refused"]


def test_subscriptions_with_conditions_and_publications_from_pedro(net: Net,
                                                                  tmp_path: Path) -> None:
    pub = net.peer("press")
    a = net.agent(f"{P}/subscriber.qlg", "reader", "--subscribe", "news(weather, _)",
                  trace=tmp_path / "t.jsonl")
    trace = tmp_path / "t.jsonl"

    def seen() -> list[str]:
        return [r for e in trace_events(trace, "hook") for r in e["remember"]
                if r.startswith("seen(")]
    try:
        pub.publish("news(weather, 1)")
        pub.publish("news(sport, 50)")                 # nobody subscribes to sport yet
        assert wait_until(lambda: seen() == ["seen(weather, 1, pedro)"]), a.err()
        pub.send(a.address, "listen()")                # subscribe("news(sport, N) :: N > 10")
        assert wait_until(lambda: any("sub(2)" in e["remember"] for e in
                                      trace_events(trace, "hook"))), a.err()
        time.sleep(0.3)
        for msg in ("news(sport, 5)", "news(sport, 20)", "news(weather, 3)"):
            pub.publish(msg)
        assert wait_until(lambda: len(seen()) == 3), (seen(), a.err())
        pub.send(a.address, "quiet(2)")
        time.sleep(0.5)
        pub.publish("news(sport, 30)")                 # unsubscribed: not delivered
        pub.publish("news(weather, 4)")
        assert wait_until(lambda: len(seen()) == 4), (seen(), a.err())
        time.sleep(0.3)
    finally:
        a.stop()
        pub.close()
    assert seen() == ["seen(weather, 1, pedro)", "seen(sport, 20, pedro)",
                      "seen(weather, 3, pedro)", "seen(weather, 4, pedro)"]


def test_a_bad_subscription_is_number_0_and_a_note(net: Net, tmp_path: Path) -> None:
    a = net.agent(f"{P}/subscriber.qlg", "bad", "--subscribe", "news(X, _) :: frob(X)",
                  ready=False)
    assert a.wait(30) == 2
    assert "frob/1" in a.err() and "is not a condition Pedro knows" in a.err(), a.err()
    assert "Traceback" not in a.err()


def test_robot_link_percepts_in_controls_out(net: Net, tmp_path: Path) -> None:
    robot = net.robot("lamp3")
    a = net.agent(f"{P}/tasks.tr", "lit", "--robot", net.robot_option("lamp3"), "--task",
                  "shine(red)", trace=tmp_path / "t.jsonl")
    try:
        assert robot.wait(lambda: robot.current() == {"glow(red)"}), a.err()
        robot.percepts(["light(X)", "light(blue)"])
        time.sleep(0.3)
        assert robot.current() == {"glow(red)"}
        robot.percepts(["light(red)"])
        assert robot.wait(lambda: robot.current() == set()), a.err()
    finally:
        a.stop()
        robot.close()
    assert "[net-bad-percept]" in a.err() and "not ground" in a.err()
    rounds = trace_events(tmp_path / "t.jsonl", "round")
    assert rounds[-1]["stack"][0]["rule"] == 1      # the goal: light(red) is perceived


def test_a_message_no_handler_rule_accepts_goes_to_handle_invalid_message(
        net: Net, tmp_path: Path) -> None:
    peer = net.peer("gossip")
    a = net.agent(f"{P}/news.tr", "picky", trace=tmp_path / "t.jsonl")
    try:
        peer.send(a.address, "rumour(42)")
        assert wait_until(lambda: trace_events(tmp_path / "t.jsonl", "hook"))
    finally:
        a.stop()
        peer.close()
    hooks = trace_events(tmp_path / "t.jsonl", "hook")
    assert [(h["hook"], h["remember"]) for h in hooks] == \
        [("handle_invalid_message", [f"odd(rumour(42), {peer.address})"])]


@pytest.mark.slow
def test_the_agent_reconnects_after_the_router_restarts(own_net: Net, tmp_path: Path) -> None:
    """(Slow on Pedro: the restarted router can bind its port only after TIME_WAIT.)"""
    net = own_net
    trace = tmp_path / "t.jsonl"
    a = net.agent(f"{P}/echo.tr", "phoenix", trace=trace)
    try:
        peer = net.peer("before")
        peer.send(a.address, "ping(1)")
        assert peer.wait(lambda: "pong(1)" in peer.messages()), a.err()
        peer.close()
        net.restart()
        assert wait_until(lambda: sum(e["what"] == "connected" for e in
                                      trace_events(trace, "connection")) >= 2, 60), a.err()
        peer = net.peer("after")
        peer.send(a.address, "ping(2)")
        assert peer.wait(lambda: "pong(2)" in peer.messages(), 15), a.err()
        peer.close()
    finally:
        assert a.stop() == 0, a.err()
    lost = [e for e in trace_events(trace, "connection") if e["what"] == "lost"]
    assert lost and "Traceback" not in a.err()
