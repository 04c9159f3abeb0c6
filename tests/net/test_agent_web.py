"""`teleor agent --web`: the browser view of an agent process (its WebSocket, read by a
plain client): the agent's tasks and beliefs, and with --web-control tasks started and
killed and messages delivered from the page; nothing to pause."""

from __future__ import annotations

import asyncio
import json
from typing import Any

import aiohttp

from teleor.view.fold import Fold
from tests.net.broker import BrokerProc, agent

P = "tests/net/programs"


async def _talk(url: str, requests: list[dict[str, Any]], seconds: float) -> list[dict[str, Any]]:
    got: list[dict[str, Any]] = []
    async with aiohttp.ClientSession() as s, s.ws_connect(url.replace("http", "ws") + "ws") as ws:
        loop = asyncio.get_running_loop()
        end = loop.time() + seconds
        sent = False
        while loop.time() < end:
            try:
                m = await ws.receive(timeout=max(0.05, end - loop.time()))
            except asyncio.TimeoutError:
                break
            if m.type != aiohttp.WSMsgType.TEXT:
                break
            msg = json.loads(m.data)
            got.append(msg)
            if msg["kind"] in ("events", "snapshot"):
                await ws.send_str(json.dumps({"kind": "ack", "seq": msg["seq"]}))
            if msg["kind"] == "snapshot" and not sent:
                sent = True
                for r in requests:
                    await ws.send_str(json.dumps(r))
                    await asyncio.sleep(0.3)
    return got


def test_the_agent_s_page_and_its_controls(broker: BrokerProc) -> None:
    a = agent(broker, f"{P}/tasks.tr", "web1", "--task", "a=shine(red)", "--web", "127.0.0.1:0",
              "--web-control")
    try:
        line = a.wait_for("the live view is at")
        url = line.split(" at ", 1)[1].split()[0]
        got = asyncio.run(_talk(url, [
            {"kind": "control", "id": 1, "op": "start", "task": "b=shine(blue)"},
            {"kind": "control", "id": 2, "op": "message", "message": "chat(hello)",
             "from": "bob@lab"},
            {"kind": "control", "id": 3, "op": "kill", "task": "a"},
            {"kind": "control", "id": 4, "op": "kill", "task": "nobody"},
            {"kind": "control", "id": 5, "op": "pause"},
            {"kind": "control", "id": 6, "op": "start", "task": "shine(X)"}], 4.0))
    finally:
        a.stop()
    assert got[0]["kind"] == "hello" and got[0]["mode"] == "live" and got[0]["control"]
    replies = {r["id"]: r for r in got if r["kind"] == "reply"}
    assert replies[1]["ok"] and replies[2]["ok"] and replies[3]["ok"]
    assert not replies[4]["ok"] and "no task named nobody" in replies[4]["message"]
    assert not replies[5]["ok"] and "nothing to pause" in replies[5]["message"]
    assert not replies[6]["ok"] and "not a ground call" in replies[6]["message"]
    fold = Fold.load(next(m["fold"] for m in got if m["kind"] == "snapshot"))
    fold.apply_all(e for m in got if m["kind"] == "events" for e in m["events"])
    st = fold.state()
    assert st["tasks"]["a"]["status"] == "killed"
    assert st["tasks"]["b"]["call"] == "shine(blue)"
    assert "heard(hello)" in st["beliefs"]
