"""The browser view's web server: the page, its files, and a WebSocket per page (aiohttp).

aiohttp serves HTTP and WebSockets from one asyncio loop with nothing else to install (no
separate ASGI server), and its WebSocket writer waits for the socket to drain, so a slow
page holds up only its own coroutine.  The server runs on a thread of its own, beside the
run (the simulator's loop or the agent's thread), and reads the run only through its
:class:`~teleor.view.hub.Hub`.

The WebSocket protocol (docs/view.md): the server sends text messages, JSON objects with a
``kind``:

* ``hello`` (first): the mode (``live`` or ``trace``), the run, the palette, whether
  controls are on, a recorded trace's bad lines;
* ``snapshot``: ``{"seq": N, "fold": ...}``, the fold of every event up to number N
  (teleor.view.fold's dump: the page's fold.js loads it);
* ``events``: ``{"seq": N, "wall": T, "events": [...]}``, the next trace events
  (docs/trace.md) up to number N, the first of them published at wall-clock time T (the
  page measures its update latency from it);
* ``loaded`` (trace mode: every event has been sent), ``ended`` (the run is over),
  ``reply`` (to a control request);

and binary messages, each a world frame: 4 bytes giving the length of a JSON header
(``{"seq": N, "time": T, "width": W, "height": H}``), the header, then a PNG.

The page answers each ``snapshot``, ``events`` and frame with ``{"kind": "ack", "seq": N}``
(``"frame": N`` for a frame).  Live, the server keeps sending while every event it sent
more than 1 s ago (:data:`BEHIND`) has been acknowledged; a page that falls further behind
is sent nothing more until it has caught up with what it was sent, then one snapshot of
the fold, then the stream again.  So no page is ever more than a second's events and one
snapshot behind, and the server queues nothing per page beyond that.  A recorded trace is
sent whole, a batch at a time, each once the page has taken the one before.
"""

from __future__ import annotations

import asyncio
import json
import struct
import threading
import time
from dataclasses import dataclass, field
from importlib import resources
from concurrent.futures import Future
from typing import Callable
from urllib.parse import urlsplit

from aiohttp import WSMsgType, web

from teleor.view.controls import Refused, read_request, request_id
from teleor.view.hub import Hub

BEHIND = 1.0
"""Seconds: a page whose oldest unacknowledged event was sent longer ago is behind."""

BATCH = 500
"""The most events one ``events`` message carries."""

IN_FLIGHT = 4
"""Trace mode: the batches sent and not yet acknowledged, at most."""

CONTROL_TIMEOUT = 10.0
"""Seconds a control request may take before the page is told it did not finish."""

MAX_MESSAGE = 64 * 1024
"""The largest message a page may send (bytes)."""

STATIC = {"index.html": "text/html", "view.css": "text/css", "app.js": "text/javascript",
          "fold.js": "text/javascript", "timeline.js": "text/javascript",
          "favicon.svg": "image/svg+xml"}
"""The page's files (teleor/view/static/, shipped with the package): nothing else is served."""


def static_file(name: str) -> bytes:
    return resources.files("teleor.view").joinpath("static", name).read_bytes()


@dataclass(eq=False)
class _Page:
    """One connected page."""
    ws: web.WebSocketResponse
    wake: asyncio.Event = field(default_factory=asyncio.Event)
    sent: int = 0                   # the last event sent
    acked: int = 0                  # the last event the page says it has taken
    unacked: list[tuple[int, float]] = field(default_factory=list)  # (last seq, sent at)
    frame_sent: int = 0
    frame_acked: int = 0
    snapshots: int = 0
    behind: bool = False            # it fell behind: its next message is a snapshot
    closed: bool = False


class ViewServer:
    """Serves ``hub``'s page on ``host:port`` (port 0: any free port) from a thread of
    its own: :meth:`start` returns once it listens (OSError if it cannot)."""

    def __init__(self, hub: Hub, host: str = "127.0.0.1", port: int = 0) -> None:
        self.hub = hub
        self.host = host
        self.port = port
        self.url = ""
        self._loop: asyncio.AbstractEventLoop | None = None
        self._thread: threading.Thread | None = None
        self._runner: web.AppRunner | None = None
        self._pages: set[_Page] = set()
        self._stopped = asyncio.Event()

    # -- life
    def start(self) -> str:
        ready = threading.Event()
        failure: list[BaseException] = []

        def main() -> None:
            loop = asyncio.new_event_loop()
            self._loop = loop
            try:
                loop.run_until_complete(self._serve(ready))
            except BaseException as err:          # reported to start()'s caller
                failure.append(err)
                ready.set()
            finally:
                loop.close()
        self._thread = threading.Thread(target=main, name="teleor-view", daemon=True)
        self._thread.start()
        ready.wait()
        if failure:
            err = failure[0]
            raise err if isinstance(err, OSError) else OSError(str(err))
        return self.url

    async def _serve(self, ready: threading.Event) -> None:
        app = web.Application(client_max_size=MAX_MESSAGE)
        app.router.add_get("/", self._index)
        app.router.add_get("/static/{name}", self._static)
        app.router.add_get("/ws", self._websocket)
        app.router.add_get("/state.json", self._state)
        self._runner = web.AppRunner(app, access_log=None, handle_signals=False)
        await self._runner.setup()
        site = web.TCPSite(self._runner, self.host, self.port, reuse_address=True)
        await site.start()
        addr = self._runner.addresses[0]
        port = addr[1]
        host = self.host if ":" not in self.host else f"[{self.host}]"
        self.url = f"http://{host}:{port}/"
        self._stopped = asyncio.Event()
        waker = self._waker()
        self.hub.add_waker(waker)
        ready.set()
        try:
            await self._stopped.wait()
        finally:
            self.hub.remove_waker(waker)
            for page in list(self._pages):
                page.closed = True
                await page.ws.close(code=1001, message=b"teleor is stopping")
            await self._runner.cleanup()

    def stop(self) -> None:
        """Close every page's connection and stop serving."""
        loop, thread = self._loop, self._thread
        if loop is None or thread is None or not thread.is_alive():
            return
        loop.call_soon_threadsafe(self._stopped.set)
        thread.join(10.0)

    def _waker(self) -> Callable[[], None]:
        """A hub waker: wakes every page's sender, from the publishing thread, at most
        once per loop turn."""
        pending = threading.Event()

        def wake_all() -> None:
            pending.clear()
            for page in self._pages:
                page.wake.set()

        def waker() -> None:
            loop = self._loop
            if loop is not None and not pending.is_set():
                pending.set()
                try:
                    loop.call_soon_threadsafe(wake_all)
                except RuntimeError:        # the loop has closed
                    pass
        return waker

    # -- HTTP
    async def _index(self, request: web.Request) -> web.StreamResponse:
        return web.Response(body=static_file("index.html"), content_type="text/html",
                            headers={"Cache-Control": "no-store"})

    async def _static(self, request: web.Request) -> web.StreamResponse:
        name = request.match_info["name"]
        kind = STATIC.get(name)
        if kind is None:
            raise web.HTTPNotFound(text=f"no such file: {name}")
        return web.Response(body=static_file(name), content_type=kind,
                            headers={"Cache-Control": "no-store"})

    async def _state(self, request: web.Request) -> web.StreamResponse:
        """The fold's state and timeline now (for scripts, and to look at by hand)."""
        return web.json_response(self.hub.state())

    # -- the WebSocket
    async def _websocket(self, request: web.Request) -> web.StreamResponse:
        origin = request.headers.get("Origin")
        if origin is not None and urlsplit(origin).netloc != request.host:
            raise web.HTTPForbidden(text="the view's WebSocket takes pages it served itself")
        ws = web.WebSocketResponse(heartbeat=20.0, max_msg_size=MAX_MESSAGE)
        await ws.prepare(request)
        page = _Page(ws)
        self._pages.add(page)
        self.hub.clients = len(self._pages)
        sender = asyncio.ensure_future(self._send_trace(page) if self.hub.mode == "trace"
                                       else self._send_live(page))
        try:
            await self._receive(page)
        finally:
            page.closed = True
            page.wake.set()
            self._pages.discard(page)
            self.hub.clients = len(self._pages)
            sender.cancel()
            try:
                await sender
            except (asyncio.CancelledError, ConnectionError, RuntimeError):
                pass
        return ws

    async def _text(self, page: _Page, text: str) -> None:
        if not page.closed and not page.ws.closed:
            await page.ws.send_str(text)

    async def _receive(self, page: _Page) -> None:
        async for msg in page.ws:
            if msg.type == WSMsgType.TEXT:
                await self._take(page, msg.data)
            elif msg.type == WSMsgType.BINARY:
                await self._reply(page, None, False, "the view takes JSON text messages only")
            elif msg.type == WSMsgType.ERROR:
                return

    async def _take(self, page: _Page, raw: str) -> None:
        try:
            data = json.loads(raw)
        except (ValueError, RecursionError) as err:
            await self._reply(page, None, False, f"not JSON: {err}")
            return
        kind = data.get("kind") if isinstance(data, dict) else None
        if kind == "ack":
            seq, frame = data.get("seq"), data.get("frame")
            if isinstance(seq, int) and not isinstance(seq, bool):
                page.acked = max(page.acked, min(seq, page.sent))
                while page.unacked and page.unacked[0][0] <= seq:
                    page.unacked.pop(0)
            if isinstance(frame, int) and frame > page.frame_acked:
                page.frame_acked = frame
            page.wake.set()
            return
        if kind != "control":
            await self._reply(page, request_id(raw), False,
                              f"unknown message kind {json.dumps(kind)} (the page sends "
                              "`ack` and `control` messages)")
            return
        rid = request_id(raw)
        controller = self.hub.controller
        if controller is None:
            await self._reply(page, rid, False, "controls are off: start teleor with "
                                                "--web-control to use them")
            return
        try:
            req = read_request(data)
        except Refused as err:
            await self._reply(page, rid, False, f"refused: {err.message}")
            return
        asyncio.ensure_future(self._control(page, rid, controller.submit(req)))

    async def _control(self, page: _Page, rid: int | None, future: "Future[str]") -> None:
        try:
            said = await asyncio.wait_for(asyncio.wrap_future(future), CONTROL_TIMEOUT)
        except Refused as err:
            await self._reply(page, rid, False, f"refused: {err.message}")
        except asyncio.TimeoutError:
            await self._reply(page, rid, False, f"not done within {CONTROL_TIMEOUT:g} s (the "
                                                "run may be over)")
        except Exception as err:       # the run's fault, reported on the page
            await self._reply(page, rid, False, f"failed: {type(err).__name__}: {err}")
        else:
            await self._reply(page, rid, True, said)

    async def _reply(self, page: _Page, rid: int | None, ok: bool, message: str) -> None:
        await self._text(page, json.dumps({"kind": "reply", "id": rid, "ok": ok,
                                           "message": message}))

    async def _send_events(self, page: _Page, limit: int = BATCH) -> bool:
        """Send the next events; False if there were none."""
        entries = self.hub.after(page.sent, limit)
        if not entries:
            return False
        last = entries[-1]
        await self._text(page, '{"kind":"events","seq":%d,"wall":%.6f,"events":[%s]}' % (
            last.seq, entries[0].wall, ",".join(e.text for e in entries)))
        page.sent = last.seq
        page.unacked.append((last.seq, time.monotonic()))
        return True

    async def _snapshot(self, page: _Page) -> None:
        seq, fold = self.hub.snapshot()
        await self._text(page, '{"kind":"snapshot","seq":%d,"fold":%s}' % (seq, fold))
        page.sent = seq
        page.acked = min(page.acked, seq)
        page.unacked = [(seq, time.monotonic())]
        page.snapshots += 1

    async def _frame(self, page: _Page) -> None:
        f = self.hub.frame()
        if f is None or f.seq <= page.frame_sent or page.frame_acked < page.frame_sent:
            return
        head = json.dumps({"seq": f.seq, "time": f.time, "width": f.width,
                           "height": f.height}).encode()
        if not page.closed and not page.ws.closed:
            await page.ws.send_bytes(struct.pack(">I", len(head)) + head + f.png)
        page.frame_sent = f.seq

    async def _idle(self, page: _Page, timeout: float) -> None:
        try:
            await asyncio.wait_for(page.wake.wait(), timeout)
        except asyncio.TimeoutError:
            pass
        page.wake.clear()

    async def _send_live(self, page: _Page) -> None:
        await self._text(page, json.dumps(self.hub.hello()))
        await self._snapshot(page)
        told_end = False
        while not page.closed:
            now = time.monotonic()
            if (page.unacked and now - page.unacked[0][1] > BEHIND) \
                    or self.hub.after(page.sent, 1) is None:
                page.behind = True
            if page.behind:
                # wait until the page has taken what it was sent, then start it again
                # from a snapshot
                if page.acked >= page.sent:
                    page.behind = False
                    await self._snapshot(page)
                else:
                    await self._idle(page, 0.25)
                continue
            sent = await self._send_events(page)
            await self._frame(page)
            if self.hub.ended and not told_end and self.hub.after(page.sent, 1) == []:
                told_end = True
                await self._text(page, '{"kind":"ended"}')
            if not sent:
                await self._idle(page, 0.25)

    async def _send_trace(self, page: _Page) -> None:
        await self._text(page, json.dumps(self.hub.hello()))
        await self._text(page, '{"kind":"snapshot","seq":0,"fold":null}')
        while not page.closed:
            if len(page.unacked) >= IN_FLIGHT:
                await self._idle(page, 1.0)
                continue
            if not await self._send_events(page):
                break
        await self._text(page, '{"kind":"loaded","seq":%d}' % page.sent)
        while not page.closed:
            await self._idle(page, 5.0)

