"""`receive` in an agent process: a message from the broker that no handle_message rule
takes joins the agent's mailbox, and a waiting `receive` takes it (docs/messaging.md)."""

from __future__ import annotations

from pathlib import Path

from tests.net.broker import BrokerProc, Peer, agent, trace_events

P = "tests/net/programs"


def test_a_receive_takes_a_message_from_the_broker(broker: BrokerProc, tmp_path: Path) -> None:
    peer = Peer(broker, address="bob@test")
    a = agent(broker, f"{P}/clerk.qlg", "clerk", "--task", "clerk()", "--until-done",
              "--settle", "0.2", trace=tmp_path / "c.jsonl")
    try:
        peer.send("clerk@lab", "pay(0)")          # the receive's test refuses it: it waits
        peer.send("clerk@lab", "pay(7)")
        assert peer.wait(lambda: [m["msg"] for m in peer.payloads("/inbox")] == ["thanks(7)"],
                         20), a.err()
        assert a.wait(30) == 0, a.err()           # paid(bob@test, 7): the task's goal holds
    finally:
        a.stop()
        peer.close()
    rounds = trace_events(tmp_path / "c.jsonl", "round")
    assert rounds and rounds[0]["actions"] == ["idle()"]
    hooks = [e for e in trace_events(tmp_path / "c.jsonl", "hook") if e.get("hook") == "receive"]
    assert any("paid(bob@test, 7)" in e.get("remember", []) for e in hooks), hooks
    notes = [e["note"] for e in trace_events(tmp_path / "c.jsonl", "note")]
    assert any("pay(0) from bob@test waits for a receive" in n for n in notes), notes
