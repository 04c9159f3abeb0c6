"""Time: clocks, and the timers that wake the evaluator.

Everything that depends on time (``min`` times, timed-sequence steps, ``wait`` deadlines)
reads a :class:`Clock`.  :class:`SimClock` is moved by hand (tests, the simulator, replay:
the same inputs give the same trace); :class:`WallClock` is the machine's monotonic clock.
:class:`Timers` holds named deadlines and says which have passed and when the next falls.
"""

from __future__ import annotations

import heapq
import time
from typing import Hashable, Protocol


class Clock(Protocol):
    def now(self) -> float: ...


class SimClock:
    """Simulated time, in seconds, advanced only by :meth:`advance` or :meth:`set`."""

    def __init__(self, start: float = 0.0) -> None:
        self._now = float(start)

    def now(self) -> float:
        return self._now

    def advance(self, dt: float) -> float:
        if dt < 0:
            raise ValueError(f"time cannot go back ({dt} s)")
        self._now += dt
        return self._now

    def set(self, t: float) -> float:
        if t < self._now:
            raise ValueError(f"time cannot go back (from {self._now} to {t})")
        self._now = float(t)
        return self._now


class WallClock:
    """Seconds since this clock was made, from the monotonic clock."""

    def __init__(self) -> None:
        self._start = time.monotonic()

    def now(self) -> float:
        return time.monotonic() - self._start


class Timers:
    """Deadlines by key; setting a key again replaces its deadline."""

    def __init__(self) -> None:
        self._deadline: dict[Hashable, float] = {}
        self._heap: list[tuple[float, int, Hashable]] = []
        self._seq = 0

    def set(self, key: Hashable, at: float) -> None:
        self._deadline[key] = at
        self._seq += 1
        heapq.heappush(self._heap, (at, self._seq, key))

    def cancel(self, key: Hashable) -> None:
        self._deadline.pop(key, None)

    def deadline(self, key: Hashable) -> float | None:
        return self._deadline.get(key)

    def _clean(self) -> None:
        while self._heap:
            at, _, key = self._heap[0]
            if self._deadline.get(key) == at:
                return
            heapq.heappop(self._heap)

    def next_deadline(self) -> float | None:
        self._clean()
        return self._heap[0][0] if self._heap else None

    def expired(self, now: float) -> list[Hashable]:
        """Remove and return, earliest first, every key whose deadline is at or before now."""
        out: list[Hashable] = []
        while True:
            self._clean()
            if not self._heap or self._heap[0][0] > now:
                return out
            at, _, key = heapq.heappop(self._heap)
            del self._deadline[key]
            out.append(key)

    def __len__(self) -> int:
        return len(self._deadline)
