"""The multi-task resource arbiter: spec/TaskArbiter.tla, transcribed.

Hold the two side by side: the state variables have the spec's names (``status``,
``need``, ``holds``, ``order``, ``time_``, ``seen_``, ``jumped``), each action of the spec is
one method here with the same enabling condition (``percept_update`` is ``PerceptUpdate``,
``acquire`` is ``Acquire``, ...), and the spec's helper operators are methods of the same
names (``can_acquire`` is ``CanAcquire``).  An action whose condition does not hold raises
:class:`ArbiterError` and changes nothing.

The agent uses :meth:`Arbiter.respond`, which picks the one action that a task's wish (the
resources of its outermost task-atomic call now, or none) calls for.  ``successors``
enumerates every enabled action, for the conformance tests that compare this machine's
reachable state graph with the model checker's.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass
from functools import partial
from itertools import count
from typing import Callable, Generic, Hashable, Iterable, Iterator, Mapping, TypeVar

Task = Hashable
Resource = Hashable
RSet = frozenset[Resource]

IDLE, WAITING, RUNNING, LEFT = "idle", "waiting", "running", "left"
ABSENT = "absent"   # the spec's status of a task that is not live: here, not in the tables

Frozen = tuple[tuple[tuple[Task, str, RSet, RSet, int, int], ...], int, bool]
Overlap = Callable[[Resource, Resource], bool]
REMOVALS = ("End", "Kill", "Fail")


V = TypeVar("V")


class _Table(dict[Task, V], Generic[V]):
    """A state table (``status``, ``need``, ``holds``, ``order``, ``seen_``): a dict that
    tells its arbiter which task's entry changed, for the incremental bookkeeping behind
    the helpers (:meth:`Arbiter._changed`); reading it is a plain dict's."""

    __slots__ = ("_tell",)

    def __init__(self, tell: Callable[[Task], None]) -> None:
        super().__init__()
        self._tell = tell

    def __setitem__(self, k: Task, v: V) -> None:
        super().__setitem__(k, v)
        self._tell(k)

    def __delitem__(self, k: Task) -> None:
        super().__delitem__(k)
        self._tell(k)


class ArbiterError(Exception):
    """An action was asked for when the spec does not enable it."""


@dataclass(frozen=True)
class Step:
    """One action taken: the spec's action name, the task, the resource set (if any)."""
    action: str
    task: Task | None = None
    resources: RSet | None = None


class Arbiter:
    """The arbiter's state and actions.  ``needs[t]``, if given, lists the resource sets
    ``t`` may ask for (the spec's ``Needs``); without it any non-empty set is allowed.
    ``overlap(a, b)`` (the spec's ``Overlap``; the program's ``overlapping_resources``)
    says whether two distinct resources clash; without it only equal resources do.
    The live tasks are the keys of the tables; a task that is not live (the spec's
    status ``"absent"``) is in none of them.

    Incremental bookkeeping (not in the spec; it only answers the spec's helpers faster):
    the tables tell the arbiter which task's entry changed, and it keeps (a) per task
    whether it has yet to respond, with counts of those that are running or idle and of
    those that wait, and a heap of their places in the wait order (``may_respond`` without
    scanning the tasks); (b) until a status, need, holding or place changes, ``in_use``,
    the union of the waiters' needs and, per place in the wait order, the union of the
    needs of the waiters before it (``Clash`` of a set with each of several sets is
    ``Clash`` with their union, so ``can_acquire`` and ``can_enter`` ask one clash)."""

    def __init__(self, tasks: Iterable[Task], resources: Iterable[Resource] = (),
                 needs: Mapping[Task, Iterable[RSet]] | None = None,
                 overlap: Overlap | None = None) -> None:
        self.tasks: list[Task] = list(tasks)
        self.resources = frozenset(resources)
        self.needs = ({t: [frozenset(s) for s in v] for t, v in needs.items()}
                      if needs is not None else None)
        self.overlap = overlap
        self._fresh_tables()
        # Init
        self.time_ = 0
        for t in self.tasks:
            self.status[t] = IDLE
            self.need[t] = frozenset()
            self.holds[t] = frozenset()
            self.order[t] = 0
            self.seen_[t] = 0
        self.jumped = False

    # ------------------------------------------------------------ bookkeeping
    def _fresh_tables(self) -> None:
        """Empty state tables, and bookkeeping for no task (``time_`` is set next)."""
        self._derived: tuple[RSet, RSet, dict[int, RSet]] | None = None
        self._pending: dict[Task, tuple[bool, bool, int]] = {}
        self._first = 0     # tasks yet to respond that are running or idle
        self._waits = 0     # tasks yet to respond that wait
        self._places: list[tuple[int, int, Task]] = []   # (order, tie, task), lazily pruned
        self._tie = count()
        self.status: dict[Task, str] = _Table(self._changed)
        self.need: dict[Task, RSet] = _Table(self._changed)
        self.holds: dict[Task, RSet] = _Table(self._changed)
        self.order: dict[Task, int] = _Table(self._changed)
        self.seen_: dict[Task, int] = _Table(self._pending_changed)

    @property
    def time_(self) -> int:
        return self._time

    @time_.setter
    def time_(self, value: int) -> None:
        self._time = value
        for t in list(self._pending):   # who has responded is asked afresh
            self._pending_changed(t)
        for t in self.status:
            if t not in self._pending:
                self._pending_changed(t)

    def _changed(self, t: Task) -> None:
        self._derived = None
        self._pending_changed(t)

    def _pending_changed(self, t: Task) -> None:
        """Task ``t``'s entry changed: whether (and as what) it has yet to respond."""
        old = self._pending.pop(t, None)
        if old is not None:
            self._first -= old[0]
            self._waits -= old[1]
        if t in self.status and t in self.seen_ and t in self.order:
            pending = self.seen_[t] != self._time
            st = self.status[t]
            place = self.order[t] if pending and self.order[t] > 0 else 0
            new = (pending and st in (RUNNING, IDLE), pending and st == WAITING, place)
            self._pending[t] = new
            self._first += new[0]
            self._waits += new[1]
            if place:
                heapq.heappush(self._places, (place, next(self._tie), t))

    def _earlier_pending(self, t: Task) -> bool:
        """Has a task before ``t`` in the wait order yet to respond?  (The heap's smallest
        place of such a task, stale entries dropped on the way.)"""
        places = self._places
        while places:
            place, _, u = places[0]
            p = self._pending.get(u)
            if p is not None and p[2] == place:
                return place < self.order[t]
            heapq.heappop(places)
        return False

    def _derive(self) -> tuple[RSet, RSet, dict[int, RSet]]:
        """(in_use, the waiters' needs, per place in the wait order the needs of the
        waiters before it), made again after a status, need, holding or place changed."""
        d = self._derived
        if d is None:
            used: RSet = frozenset()
            for t in self.tasks:
                used |= self.holds[t]
            awaited: RSet = frozenset()
            for w in self.waiting():
                awaited |= self.need[w]
            before: dict[int, RSet] = {}
            acc: RSet = frozenset()
            for place in sorted({self.order[e] for e in self.tasks if self.order[e] > 0}):
                before[place] = acc
                for e in self.tasks:
                    if self.order[e] == place:
                        acc |= self.need[e]
            d = self._derived = (used, awaited, before)
        return d

    # ------------------------------------------------------------ tasks come and go
    def add_task(self, t: Task) -> None:
        """Start(t): a new task starts idle, and has seen the current update, so it
        responds from the next one."""
        if t in self.status:
            raise ArbiterError(f"task {t!r} already exists")
        if self.needs is not None and t not in self.needs:
            raise ArbiterError(f"task {t!r} is not one of the tasks of Needs")
        self.tasks.append(t)
        self.status[t] = IDLE
        self.need[t] = frozenset()
        self.holds[t] = frozenset()
        self.order[t] = 0
        self.seen_[t] = self.time_

    def remove_task(self, t: Task, how: str = "Kill") -> None:
        """End(t), Kill(t) or Fail(t) (``how``): the task is no longer live; its resources
        are released and, if it waited, those behind it in the wait order move up.  A
        task ends normally only when it responds (``End`` needs ``may_respond``); it may be
        killed, or fail, at any time."""
        if how not in REMOVALS:
            raise ArbiterError(f"`{how}` is not one of {', '.join(REMOVALS)}")
        if t not in self.status:
            raise ArbiterError(f"{how}: there is no task {t!r}")
        if how == "End":
            self._require(self.may_respond(t), f"{t} may not respond now, so may not end")
        if self.status[t] == WAITING:
            self._leave(t)
        for d in (self.status, self.need, self.holds, self.order, self.seen_):
            del d[t]
        self.tasks.remove(t)

    # ------------------------------------------------------------ helpers (spec names)
    def waiting(self) -> list[Task]:
        return [t for t in self.tasks if self.status[t] == WAITING]

    def running(self) -> list[Task]:
        return [t for t in self.tasks if self.status[t] == RUNNING]

    def in_use(self) -> RSet:
        """InUse: the union of what every task holds."""
        return self._derive()[0]

    def earlier_waiters(self, t: Task) -> list[Task]:
        return [e for e in self.tasks if 0 < self.order[e] < self.order[t]]

    def wait_order(self) -> list[Task]:
        """The waiting tasks, longest waiting first."""
        return sorted(self.waiting(), key=lambda t: self.order[t])

    def responded(self, t: Task) -> bool:
        return self.seen_[t] == self.time_

    def clash(self, a: RSet, b: RSet) -> bool:
        """Clash(A, B): a resource of one overlaps a resource of the other."""
        if a & b:
            return True
        ov = self.overlap
        return ov is not None and any(ov(x, y) for x in a for y in b)

    def can_acquire(self, t: Task, s: RSet) -> bool:
        """CanAcquire(t, S): S clashes with nothing in use, nor with the needs of any
        earlier waiter (their union)."""
        used, _, before = self._derive()
        return not self.clash(s, used) and not self.clash(
            before.get(self.order[t], frozenset()), s)

    def can_enter(self, t: Task, s: RSet) -> bool:
        """CanEnter(t, S): S clashes with nothing in use, nor with the needs of any waiter
        (their union)."""
        used, awaited, _ = self._derive()
        return not self.clash(s, used) and not self.clash(awaited, s)

    def may_respond(self, t: Task) -> bool:
        """MayRespond(t): it has yet to respond; a waiter only after every running and
        idle task and every earlier waiter has; a task that left only after every waiter
        has (the counts and the heap of the bookkeeping)."""
        if t not in self.status or self.responded(t):
            return False
        st = self.status[t]
        if st == WAITING:
            return self._first == 0 and not self._earlier_pending(t)
        if st == LEFT:
            return self._waits == 0
        return True

    # ------------------------------------------------------------ internal
    def _require(self, cond: bool, what: str) -> None:
        if not cond:
            raise ArbiterError(what)

    def _needed(self, t: Task, s: RSet) -> None:
        if not s:
            raise ArbiterError("a resource set must not be empty")
        if self.needs is not None and s not in self.needs[t]:
            raise ArbiterError(f"{sorted(map(str, s))} is not in Needs[{t}]")

    def _respond(self, t: Task) -> None:
        self.seen_[t] = self.time_

    def _join(self, t: Task) -> None:
        self.order[t] = len(self.waiting()) + 1  # computed before status changes

    def _leave(self, t: Task) -> None:
        ot = self.order[t]
        for u in self.tasks:
            if u == t:
                self.order[u] = 0
            elif self.order[u] > ot:
                self.order[u] -= 1

    def _respondable(self, t: Task, *statuses: str) -> None:
        self._require(t in self.status, f"there is no task {t!r}")
        self._require(self.status[t] in statuses,
                      f"{t} is {self.status[t]}, not {' or '.join(statuses)}")
        self._require(self.may_respond(t), f"{t} may not respond now")

    # ------------------------------------------------------------ actions
    def percept_update(self) -> None:
        """PerceptUpdate."""
        self._require(all(self.responded(t) for t in self.tasks),
                      "a percept update before every task responded to the last")
        self.time_ = 1 - self.time_

    def run_stay(self, t: Task) -> None:
        """RunStay."""
        self._respondable(t, RUNNING)
        self._respond(t)

    def run_leave(self, t: Task) -> None:
        """RunLeave: releases, and responds again after the waiters (status LEFT)."""
        self._respondable(t, RUNNING)
        self.status[t] = LEFT
        self.need[t] = frozenset()
        self.holds[t] = frozenset()

    def wait_keep(self, t: Task) -> None:
        """WaitKeep."""
        self._respondable(t, WAITING)
        self._require(not self.can_acquire(t, self.need[t]), f"{t} can acquire: it must")
        self._respond(t)

    def wait_change(self, t: Task, s: RSet) -> None:
        """WaitChange(t, S): new needs, the same place in the wait order."""
        self._respondable(t, WAITING)
        self._needed(t, s)
        self._require(s != self.need[t], "not a change")
        self._require(not self.can_acquire(t, s), f"{t} can acquire: it must")
        self.need[t] = s
        self._respond(t)

    def acquire(self, t: Task, s: RSet) -> None:
        """Acquire(t, S)."""
        self._respondable(t, WAITING)
        self._needed(t, s)
        self._require(self.can_acquire(t, s), f"{t} may not acquire {sorted(map(str, s))}")
        jump = any(self.status[e] == WAITING for e in self.earlier_waiters(t))
        self._leave(t)
        self.status[t] = RUNNING
        self.need[t] = s
        self.holds[t] = s
        self.jumped = self.jumped or jump
        self._respond(t)

    def stop_waiting(self, t: Task) -> None:
        """StopWaiting."""
        self._respondable(t, WAITING)
        self._leave(t)
        self.status[t] = IDLE
        self.need[t] = frozenset()
        self._respond(t)

    def idle_stay(self, t: Task) -> None:
        """IdleStay (an idle task, or one that left its call in this update)."""
        self._respondable(t, IDLE, LEFT)
        self.status[t] = IDLE
        self._respond(t)

    def idle_enter(self, t: Task, s: RSet) -> None:
        """IdleEnter(t, S)."""
        self._respondable(t, IDLE, LEFT)
        self._needed(t, s)
        self._require(self.can_enter(t, s), f"{t} may not enter with {sorted(map(str, s))}")
        self.status[t] = RUNNING
        self.need[t] = s
        self.holds[t] = s
        self._respond(t)

    def idle_wait(self, t: Task, s: RSet) -> None:
        """IdleWait(t, S)."""
        self._respondable(t, IDLE, LEFT)
        self._needed(t, s)
        self._require(not self.can_enter(t, s), f"{t} can enter: it must")
        self._join(t)
        self.status[t] = WAITING
        self.need[t] = s
        self._respond(t)

    # ------------------------------------------------------------ the agent's entry point
    def respond(self, t: Task, wants: RSet | None) -> Step:
        """Task ``t`` responds to the latest update.  ``wants`` is the resource set of its
        outermost task-atomic call now (``None``: it needs no atomic call).  Takes the one
        action of the spec that fits and returns it.  A running task whose ``wants``
        differ from what it holds leaves its call (``RunLeave``): it is then ``LEFT``, and
        responds again, with what it wants then, after the waiters (``response_order``
        lists it again)."""
        st = self.status[t]
        if st == RUNNING:
            if wants == self.holds[t]:
                self.run_stay(t)
                return Step("RunStay", t)
            self.run_leave(t)
            return Step("RunLeave", t)
        if st == WAITING:
            if wants is None:
                self.stop_waiting(t)
                return Step("StopWaiting", t)
            if self.can_acquire(t, wants):
                self.acquire(t, wants)
                return Step("Acquire", t, wants)
            if wants == self.need[t]:
                self.wait_keep(t)
                return Step("WaitKeep", t)
            self.wait_change(t, wants)
            return Step("WaitChange", t, wants)
        if wants is None:
            self.idle_stay(t)
            return Step("IdleStay", t)
        if self.can_enter(t, wants):
            self.idle_enter(t, wants)
            return Step("IdleEnter", t, wants)
        self.idle_wait(t, wants)
        return Step("IdleWait", t, wants)

    def response_order(self) -> list[Task]:
        """The tasks that have yet to respond to the latest update, in an order in which
        they may: running and idle tasks (in task order), then waiting tasks in wait
        order, then tasks that left their atomic call in this update.  After the running
        tasks have responded, the ones that left are listed again (at the end)."""
        pending = [t for t in self.tasks if not self.responded(t)]
        first = [t for t in pending if self.status[t] in (RUNNING, IDLE)]
        waiters = [t for t in self.wait_order() if not self.responded(t)]
        left = [t for t in pending if self.status[t] == LEFT]
        return first + waiters + left

    # ------------------------------------------------------------ checks and exploration
    def check_invariants(self) -> list[str]:
        """The spec's MutualExclusion, NoHoldAndWait, WaitOrderOK and DeadlockFree; the
        violations."""
        bad = []
        seen: dict[Resource, Task] = {}
        for t in self.tasks:
            for r in self.holds[t]:
                if r in seen:
                    bad.append(f"MutualExclusion: {r} held by {seen[r]} and {t}")
                seen[r] = t
            for u in self.tasks[self.tasks.index(t) + 1:]:
                if self.overlap is not None and not (self.holds[t] & self.holds[u]) and \
                        self.clash(self.holds[t], self.holds[u]):
                    bad.append(f"MutualExclusion: {t} and {u} hold overlapping resources")
            st = self.status[t]
            if st != RUNNING and self.holds[t]:
                bad.append(f"NoHoldAndWait: {st} task {t} holds {sorted(map(str, self.holds[t]))}")
            if st == RUNNING and (self.holds[t] != self.need[t] or not self.need[t]):
                bad.append(f"NoHoldAndWait: running task {t} holds other than it entered with")
            if st in (IDLE, LEFT) and self.need[t]:
                bad.append(f"NoHoldAndWait: {st} task {t} needs resources")
            if st == LEFT and self.responded(t):
                bad.append(f"WaitOrderOK: {t} left its call and has responded")
            if (self.order[t] == 0) != (st != WAITING):
                bad.append(f"WaitOrderOK: {t} is {st} with order {self.order[t]}")
        ranks = sorted(self.order[t] for t in self.waiting())
        if ranks != list(range(1, len(ranks) + 1)):
            bad.append(f"WaitOrderOK: ranks {ranks}")
        if ranks and not self.running() and not any(self.can_acquire(w, self.need[w])
                                                     for w in self.waiting()):
            bad.append("DeadlockFree: tasks wait, none runs, and no waiter can enter")
        return bad

    def describe(self, text: Callable[[Resource], str] = str) -> dict[str, dict[str, object]]:
        """Every task's status, held and awaited resources (as sorted texts) and place in
        the wait order: the form of the trace's ``arbiter`` events."""
        return {str(t): {"status": self.status[t],
                         "holds": sorted(text(r) for r in self.holds[t]),
                         "need": sorted(text(r) for r in self.need[t]),
                         "order": self.order[t]} for t in self.tasks}

    def freeze(self) -> Frozen:
        rows = tuple((t, self.status[t], self.need[t], self.holds[t], self.order[t],
                      self.seen_[t]) for t in self.tasks)
        return rows, self.time_, self.jumped

    def thaw(self, state: Frozen) -> None:
        rows, time_, self.jumped = state
        self.tasks = [row[0] for row in rows]
        self._fresh_tables()
        self.time_ = time_
        for t, st, nd, hd, od, sn in rows:
            self.status[t], self.need[t], self.holds[t] = st, nd, hd
            self.order[t], self.seen_[t] = od, sn

    def successors(self) -> Iterator[tuple[Step, Frozen]]:
        """Every step the API can take from the current state, and the state it leads to
        (the current state is restored afterwards): ``percept_update``; ``respond(t, W)``
        for every task that may respond and every ``W`` in ``None`` and ``Needs[t]``;
        ``add_task`` for every task of ``Needs`` that is not live; ``remove_task`` (End,
        Kill, Fail) for every live task.  Needs ``needs``."""
        if self.needs is None:
            raise ArbiterError("exploration needs the Needs table")
        start = self.freeze()

        def act(name: str, t: Task | None, do: Callable[[], None]) -> Callable[[], Step]:
            def run() -> Step:
                do()
                return Step(name, t)
            return run

        calls: list[Callable[[], Step]] = [act("PerceptUpdate", None, self.percept_update)]
        for t in list(self.needs):
            if t not in self.status:
                calls.append(act("Start", t, partial(self.add_task, t)))
                continue
            calls += [act(how, t, partial(self.remove_task, t, how)) for how in REMOVALS]
            if self.may_respond(t):
                calls += [partial(self.respond, t, w) for w in (None, *self.needs[t])]
        for call in calls:
            try:
                step = call()
            except ArbiterError:
                self.thaw(start)
                continue
            yield step, self.freeze()
            self.thaw(start)
