"""The browser view's server and its WebSocket protocol (docs/view.md), from a plain
WebSocket client: hello, snapshot, events and acknowledgements; a page that falls behind
gets a snapshot, never an unbounded queue; refusals; `teleor view`'s reading of a trace."""

from __future__ import annotations

import asyncio
import json
import threading
import time
from pathlib import Path
from typing import Any

import aiohttp
import pytest

from teleor.cli import main
from teleor.view.controls import Refused, Request, read_request
from teleor.view.fold import Fold
from teleor.view.hub import Hub
from teleor.view.server import ViewServer
from teleor.view.tracefile import read_trace


def _round(i: int, task: str = "t1") -> dict[str, Any]:
    return {"event": "round", "update": i, "time": i / 10, "task": f"go({task})",
            "task_name": task, "cause": "percepts",
            "stack": [{"call": f"go({task})", "rule": 2 + i % 2, "bindings": {"N": str(i)},
                       "new": True, "text": "p(N) ~> act(N)", "line": 3}],
            "actions": [f"act({i})"], "controls": [f"start(act({i}))"], "error": None}


def _arbiter(i: int) -> dict[str, Any]:
    holder = "t1" if i % 2 else "t2"
    other = "t2" if holder == "t1" else "t1"
    return {"event": "arbiter", "update": i, "time": i / 10,
            "tasks": {holder: {"status": "running", "holds": ["arm"], "need": ["arm"], "order": 0},
                      other: {"status": "waiting", "holds": [], "need": ["arm"], "order": 1}},
            "steps": {}, "sequence": [], "failed": {}}


class Client:
    """A page's WebSocket, read by hand (ack=False: a page that never acknowledges)."""

    def __init__(self, url: str) -> None:
        self.url = url.replace("http://", "ws://") + "ws"
        self.got: list[dict[str, Any]] = []
        self.frames = 0

    async def run(self, seconds: float, ack: bool = True, stall: tuple[int, float] = (0, 0.0),
                  send: list[str] | None = None, until: str | None = None) -> None:
        """Read for ``seconds``; ``stall`` (N, S): after N messages, read nothing for S
        seconds (a page whose script is busy)."""
        async with aiohttp.ClientSession() as s, s.ws_connect(self.url) as ws:
            for text in send or []:
                await ws.send_str(text)
            end = time.monotonic() + seconds
            while time.monotonic() < end:
                try:
                    m = await ws.receive(timeout=max(0.01, end - time.monotonic()))
                except asyncio.TimeoutError:
                    break
                if m.type == aiohttp.WSMsgType.TEXT:
                    msg = json.loads(m.data)
                    self.got.append(msg)
                    if ack and msg["kind"] in ("events", "snapshot"):
                        await ws.send_str(json.dumps({"kind": "ack", "seq": msg["seq"]}))
                    if msg["kind"] == until:
                        break
                elif m.type == aiohttp.WSMsgType.BINARY:
                    self.frames += 1
                else:
                    break
                if stall[1] and len(self.got) == stall[0]:
                    await asyncio.sleep(stall[1])

    def kinds(self) -> list[str]:
        return [m["kind"] for m in self.got]

    def events(self) -> list[dict[str, Any]]:
        return [e for m in self.got if m["kind"] == "events" for e in m["events"]]


@pytest.fixture
def live() -> Any:
    hub = Hub("live", {"title": "test"})
    server = ViewServer(hub)
    url = server.start()
    yield hub, url
    server.stop()


def test_a_page_gets_hello_then_a_snapshot_then_the_events(live: Any) -> None:
    hub, url = live
    for i in range(1, 4):
        hub.publish(_round(i))
    c = Client(url)

    def later() -> None:
        time.sleep(0.3)
        for i in range(4, 8):
            hub.publish(_round(i))
    threading.Thread(target=later).start()
    asyncio.run(c.run(1.0))
    assert c.kinds()[:2] == ["hello", "snapshot"]
    hello, snap = c.got[0], c.got[1]
    assert hello["mode"] == "live" and hello["control"] is False and hello["palette"]["tasks"]
    assert snap["seq"] == 3
    folded = Fold.load(snap["fold"])
    assert folded.state()["tasks"]["t1"]["stack"][0]["bindings"] == {"N": "3"}
    assert [e["update"] for e in c.events()] == [4, 5, 6, 7]     # then the stream
    folded.apply_all(c.events())
    assert folded.snapshot() == hub.state()                         # the page's fold


def test_a_page_that_falls_behind_gets_one_snapshot_and_nothing_piles_up(live: Any) -> None:
    """A page that stops acknowledging is sent at most about a second of events; once it
    has taken them it gets a snapshot of everything, then the stream again.  A page that
    keeps up meanwhile gets every event."""
    hub, url = live
    stop = threading.Event()
    published: list[float] = []

    def publish() -> None:
        i = 0
        while not stop.is_set():
            i += 1
            hub.publish(_round(i))
            hub.publish(_arbiter(i))
            published.append(time.monotonic())
            time.sleep(0.004)
    t = threading.Thread(target=publish)
    slow, fast = Client(url), Client(url)

    async def both() -> None:
        await asyncio.gather(slow.run(4.0, stall=(3, 2.5)), fast.run(4.0))
    t.start()
    try:
        asyncio.run(both())
    finally:
        stop.set()
        t.join()
    assert slow.kinds().count("snapshot") == 2          # caught up by one snapshot
    # before it, about a second of events was sent while the page did not read, then
    # nothing until it had taken them
    before = slow.kinds().index("snapshot", 2)
    sent = sum(len(m["events"]) for m in slow.got[:before] if m["kind"] == "events")
    rate = 2 * len(published) / (published[-1] - published[0])
    assert 0 < sent <= 1.6 * rate
    # after the snapshot, the stream goes on from where the snapshot left off
    snap = slow.got[before]
    after = [e for m in slow.got[before + 1:] if m["kind"] == "events" for e in m["events"]]
    assert after and Fold.load(snap["fold"]).count == snap["seq"]
    fast_updates = [e["update"] for e in fast.events()]
    assert fast_updates == sorted(fast_updates) and len(fast.events()) > 400
    assert fast.kinds().count("snapshot") == 1          # the page that keeps up: no gap


def test_a_page_that_never_acknowledges_is_sent_no_more_than_a_second_of_events(live: Any) -> None:
    hub, url = live
    c = Client(url)
    stop = threading.Event()

    def publish() -> None:
        i = 0
        while not stop.is_set():
            i += 1
            hub.publish(_round(i))
            time.sleep(0.005)
    t = threading.Thread(target=publish)
    t.start()
    try:
        asyncio.run(c.run(2.5, ack=False))
    finally:
        stop.set()
        t.join()
    sent_for = [m for m in c.got if m["kind"] == "events"]
    # sent during the first second, then nothing: the page is behind and has not caught
    # up (in 2.5 s, 2.5 s of events were published)
    rate = hub.seq / 2.5
    assert sent_for and len(c.events()) < 1.6 * rate and hub.seq > 1.5 * len(c.events())


def test_a_page_that_disconnects_leaves_the_others_served(live: Any) -> None:
    hub, url = live
    gone, stays = Client(url), Client(url)

    async def both() -> None:
        async def publish() -> None:
            for i in range(1, 60):
                hub.publish(_round(i))
                await asyncio.sleep(0.01)
        await asyncio.gather(gone.run(0.2), stays.run(1.2), publish())
    asyncio.run(both())
    assert stays.events()[-1]["update"] == 59
    end = time.monotonic() + 3
    while hub.clients and time.monotonic() < end:    # the server notices both are gone
        time.sleep(0.02)
    assert hub.clients == 0


def test_refusals_are_replies_that_name_the_fault(live: Any) -> None:
    hub, url = live
    c = Client(url)
    asyncio.run(c.run(0.6, send=["{oops", '{"kind": "control", "id": 4, "op": "kill", "task": "t1"}',
                                 '{"kind": "dance"}', '[1, 2]']))
    replies = [m for m in c.got if m["kind"] == "reply"]
    assert all(not r["ok"] for r in replies) and len(replies) == 4
    texts = [r["message"] for r in replies]
    assert texts[0].startswith("not JSON")
    assert replies[1]["id"] == 4 and "--web-control" in texts[1]
    assert "unknown message kind" in texts[2]


def test_control_requests_are_read_strictly() -> None:
    assert read_request({"op": "start", "task": "t=go()", "id": 1}) == Request(1, "start", "t=go()")
    assert read_request({"op": "message", "message": "hi", "id": 2}).sender == "web"
    for bad, why in [({"op": "fly"}, "`op` is one of"), ({"op": "start"}, "needs `task`"),
                     ({"op": "kill", "task": 3}, "needs `task`"),
                     ({"op": "start", "task": "a\nb"}, "one line"),
                     ({"op": "pause", "id": "x"}, "`id` is a number"), ([], "JSON object")]:
        with pytest.raises(Refused, match=why):
            read_request(bad)


def test_a_websocket_from_another_site_is_refused(live: Any) -> None:
    hub, url = live

    async def go() -> int:
        async with aiohttp.ClientSession() as s:
            try:
                async with s.ws_connect(url.replace("http", "ws") + "ws",
                                        origin="http://evil.example"):
                    return 101
            except aiohttp.WSServerHandshakeError as err:
                return err.status
    assert asyncio.run(go()) == 403


def test_only_the_page_s_own_files_are_served(live: Any) -> None:
    hub, url = live

    async def get(path: str) -> tuple[int, str]:
        async with aiohttp.ClientSession() as s, s.get(url + path) as r:
            return r.status, await r.text()
    assert asyncio.run(get(""))[0] == 200
    status, body = asyncio.run(get("static/app.js"))
    assert status == 200 and "WebSocket" in body
    assert asyncio.run(get("static/..%2Fserver.py"))[0] == 404
    assert asyncio.run(get("static/secret.txt"))[0] == 404
    hub.publish(_round(1))
    status, body = asyncio.run(get("state.json"))
    assert status == 200 and json.loads(body)["state"]["order"] == ["t1"]


def test_a_recorded_trace_is_sent_whole_and_its_bad_lines_named(tmp_path: Path) -> None:
    lines = [json.dumps(_round(i)) for i in range(1, 1200)]
    lines[2] = "{not json"
    lines[5] = '{"event": "round", "time": "soon"}'
    events, bad = read_trace("\n".join(lines))
    assert [(b.line, b.message.split(":")[0]) for b in bad] == [
        (3, "not JSON"), (6, "a `round` event without a numeric time")]
    hub = Hub("trace", {"title": "t"}, problems=bad)
    hub.publish_all(events)
    server = ViewServer(hub)
    url = server.start()
    try:
        c = Client(url)
        asyncio.run(c.run(10.0, until="loaded"))
    finally:
        server.stop()
    assert c.got[0]["problems"][0]["line"] == 3
    assert "loaded" in c.kinds() and len(c.events()) == len(events) == 1197


def test_teleor_view_reports_bad_lines_with_their_numbers(tmp_path: Path,
                                                          capsys: pytest.CaptureFixture[str]) -> None:
    trace = tmp_path / "t.jsonl"
    trace.write_text("\n".join([json.dumps(_round(1)), "oops", json.dumps(_round(2))]) + "\n")
    assert main(["view", str(trace), "--web", "127.0.0.1:0", "--for", "0"]) == 0
    out, err = capsys.readouterr()
    assert f"{trace}:2:1: error: not JSON" in err and "[bad-trace]" in err
    assert "2 events" in out and "1 bad line left out" in out and "http://127.0.0.1:" in out
    empty = tmp_path / "e.jsonl"
    empty.write_text("nothing here\n")
    assert main(["view", str(empty), "--for", "0"]) == 2
    assert "no events to show" in capsys.readouterr().err
    assert main(["view", str(tmp_path / "missing.jsonl"), "--for", "0"]) == 2
    assert "cannot read" in capsys.readouterr().err


def test_web_addresses() -> None:
    from teleor.validate import web_address
    assert web_address("8080") == ("127.0.0.1", 8080)
    assert web_address("0.0.0.0:80") == ("0.0.0.0", 80)
    assert web_address("[::1]:9000") == ("::1", 9000)
    assert web_address(":0") == ("127.0.0.1", 0)
    for bad in ("http", "1:2:x", "[::1]9000", "70000"):
        with pytest.raises(Exception, match="not \\[HOST:\\]PORT"):
            web_address(bad)


def test_a_port_in_use_is_an_error_not_a_traceback(live: Any, tmp_path: Path,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    hub, url = live
    port = url.rsplit(":", 1)[1].strip("/")
    trace = tmp_path / "t.jsonl"
    trace.write_text(json.dumps(_round(1)) + "\n")
    assert main(["view", str(trace), "--web", f"127.0.0.1:{port}", "--for", "0"]) == 2
    assert "cannot serve the page there" in capsys.readouterr().err
