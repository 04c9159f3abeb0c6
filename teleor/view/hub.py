"""The live stream between a run and the pages that watch it.

A :class:`Hub` is a trace sink (the run's driver emits its events to it, beside any trace
file: :class:`Tee`).  It folds every event (teleor.view.fold), keeps the latest ones in a
bounded log with the wall time each arrived, keeps the latest world frame (a PNG, for
sim2d runs), and wakes the server (teleor.view.server) to send them on.  Nothing in it
grows without bound: the log keeps at most ``log_size`` events, and a page that falls
behind is sent one snapshot of the fold instead of what it missed.

For ``teleor view TRACE`` the hub holds the whole recorded trace (mode ``trace``); for a
run, what the run emits (mode ``live``).  Publishers may be any thread; the server's
thread reads.
"""

from __future__ import annotations

import json
import threading
import time
from collections import deque
from dataclasses import dataclass
from typing import Callable, Iterable

from teleor.runtime.trace import TraceSink
from teleor.view.controls import Controller
from teleor.view.fold import JSON, Fold
from teleor.view.tracefile import BadLine

LOG_SIZE = 20_000
"""Live mode: the most recent events the hub keeps for pages that are catching up."""


@dataclass(frozen=True)
class Entry:
    seq: int            # from 1, in the order published
    mono: float         # time.monotonic() when it was published
    wall: float         # time.time() when it was published (pages measure their latency)
    text: str           # the event, as JSON


@dataclass(frozen=True)
class WorldFrame:
    seq: int            # from 1
    time: float         # simulated seconds
    png: bytes
    width: int
    height: int


class Tee:
    """A trace sink that passes each event to several (a trace file and a hub)."""

    def __init__(self, *sinks: TraceSink) -> None:
        self.sinks = sinks

    def emit(self, event: JSON) -> None:
        for s in self.sinks:
            s.emit(event)


class Hub:
    """See the module's text.  ``info`` is what the page's header says about the run
    (``title``, ``program``, ``world``, ``speed``, ...); ``controller`` takes the page's
    control requests (None: controls are off)."""

    def __init__(self, mode: str, info: JSON, controller: Controller | None = None,
                 problems: Iterable[BadLine] = (), log_size: int = LOG_SIZE) -> None:
        assert mode in ("live", "trace")
        self.mode = mode
        self.info = dict(info)
        self.controller = controller
        self.problems = list(problems)
        self.log_size = log_size if mode == "live" else 0      # 0: keep every event
        self.fold = Fold()
        self._lock = threading.Lock()
        self._log: deque[Entry] = deque()
        self._seq = 0
        self._frame: WorldFrame | None = None
        self._snap: tuple[int, str] | None = None
        self._wakers: list[Callable[[], None]] = []
        self.clients = 0                # pages connected now (the server counts them)
        self.ended = False              # the run is over (no more events will come)

    # -- publishing (any thread)
    def emit(self, event: JSON) -> None:
        """A trace event of the run (the hub is a trace sink)."""
        self.publish(event)

    def publish(self, event: JSON) -> None:
        text = json.dumps(event, separators=(",", ":"))
        with self._lock:
            self.fold.apply(event)
            self._seq += 1
            self._log.append(Entry(self._seq, time.monotonic(), time.time(), text))
            if self.log_size and len(self._log) > self.log_size:
                self._log.popleft()
            wakers = list(self._wakers)
        for w in wakers:
            w()

    def publish_all(self, events: Iterable[JSON]) -> None:
        """Many events at once (a recorded trace): one wake-up."""
        with self._lock:
            for event in events:
                self.fold.apply(event)
                self._seq += 1
                self._log.append(Entry(self._seq, 0.0, 0.0,
                                       json.dumps(event, separators=(",", ":"))))
            wakers = list(self._wakers)
        for w in wakers:
            w()

    def publish_frame(self, png: bytes, sim_time: float, size: tuple[int, int]) -> None:
        """The world's latest picture (only the latest is kept)."""
        with self._lock:
            seq = self._frame.seq + 1 if self._frame is not None else 1
            self._frame = WorldFrame(seq, sim_time, png, size[0], size[1])
            wakers = list(self._wakers)
        for w in wakers:
            w()

    def end(self) -> None:
        """The run is over: pages are told so."""
        self.ended = True
        for w in list(self._wakers):
            w()

    # -- reading (the server)
    def add_waker(self, waker: Callable[[], None]) -> None:
        """``waker`` is called (on the publishing thread) whenever there is news."""
        with self._lock:
            self._wakers.append(waker)

    def remove_waker(self, waker: Callable[[], None]) -> None:
        with self._lock:
            if waker in self._wakers:
                self._wakers.remove(waker)

    @property
    def seq(self) -> int:
        with self._lock:
            return self._seq

    def after(self, seq: int, limit: int) -> list[Entry] | None:
        """The events published after ``seq`` (at most ``limit``); None if some of them
        are no longer kept (the page must start again from a snapshot)."""
        with self._lock:
            if seq >= self._seq:
                return []
            first = self._log[0].seq if self._log else self._seq + 1
            if seq + 1 < first:
                return None
            start = seq + 1 - first
            return [self._log[i] for i in range(start, min(len(self._log), start + limit))]

    def snapshot(self) -> tuple[int, str]:
        """The fold now, as JSON (:meth:`teleor.view.fold.Fold.dump`), and the number of
        the last event folded into it."""
        with self._lock:
            if self._snap is None or self._snap[0] != self._seq:
                self._snap = (self._seq, json.dumps(self.fold.dump(), separators=(",", ":")))
            return self._snap

    def state(self) -> JSON:
        """The fold's state and timeline now (:meth:`teleor.view.fold.Fold.snapshot`)."""
        with self._lock:
            return self.fold.snapshot()

    def frame(self) -> WorldFrame | None:
        with self._lock:
            return self._frame

    def hello(self) -> JSON:
        """What a page is told first: the mode, the run, the palette, the problems of a
        recorded trace, and whether it may send controls."""
        from teleor import palette
        return {"kind": "hello", "mode": self.mode, "info": self.info,
                "palette": palette.as_json(), "control": self.controller is not None,
                "problems": [p.json() for p in self.problems], "ended": self.ended}
