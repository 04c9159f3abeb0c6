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

from dataclasses import dataclass
from typing import Callable, Hashable, Iterable, Iterator, Mapping

Task = Hashable
Resource = Hashable
RSet = frozenset[Resource]

IDLE, WAITING, RUNNING = "idle", "waiting", "running"

Frozen = tuple[tuple[tuple[Task, str, RSet, RSet, int, int], ...], int, bool]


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
    ``t`` may ask for (the spec's ``Needs``); without it any non-empty set is allowed."""

    def __init__(self, tasks: Iterable[Task], resources: Iterable[Resource] = (),
                 needs: Mapping[Task, Iterable[RSet]] | None = None) -> None:
        self.tasks: list[Task] = list(tasks)
        self.resources = frozenset(resources)
        self.needs = ({t: [frozenset(s) for s in needs[t]] for t in self.tasks}
                      if needs is not None else None)
        # Init
        self.status: dict[Task, str] = {t: IDLE for t in self.tasks}
        self.need: dict[Task, RSet] = {t: frozenset() for t in self.tasks}
        self.holds: dict[Task, RSet] = {t: frozenset() for t in self.tasks}
        self.order: dict[Task, int] = {t: 0 for t in self.tasks}
        self.time_ = 0
        self.seen_: dict[Task, int] = {t: 0 for t in self.tasks}
        self.jumped = False

    # ------------------------------------------------------------ tasks come and go
    def add_task(self, t: Task) -> None:
        """A new task (the spec's task set is fixed; a new one starts idle, and has seen
        the current update, so it responds from the next one)."""
        if t in self.status:
            raise ArbiterError(f"task {t!r} already exists")
        self.tasks.append(t)
        self.status[t] = IDLE
        self.need[t] = frozenset()
        self.holds[t] = frozenset()
        self.order[t] = 0
        self.seen_[t] = self.time_

    def remove_task(self, t: Task) -> None:
        """A task ends or is killed: its resources are released and its place freed."""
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
        out: RSet = frozenset()
        for t in self.tasks:
            out |= self.holds[t]
        return out

    def earlier_waiters(self, t: Task) -> list[Task]:
        return [e for e in self.tasks if 0 < self.order[e] < self.order[t]]

    def wait_order(self) -> list[Task]:
        """The waiting tasks, longest waiting first."""
        return sorted(self.waiting(), key=lambda t: self.order[t])

    def responded(self, t: Task) -> bool:
        return self.seen_[t] == self.time_

    def can_acquire(self, t: Task, s: RSet) -> bool:
        return not (s & self.in_use()) and all(not (self.need[e] & s)
                                               for e in self.earlier_waiters(t))

    def can_enter(self, t: Task, s: RSet) -> bool:
        return not (s & self.in_use()) and all(not (self.need[w] & s) for w in self.waiting())

    def may_respond(self, t: Task) -> bool:
        if self.responded(t):
            return False
        if self.status[t] == WAITING:
            return (all(self.responded(r) for r in self.running())
                    and all(self.responded(e) for e in self.earlier_waiters(t)))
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

    def _respondable(self, t: Task, status: str) -> None:
        self._require(self.status[t] == status, f"{t} is {self.status[t]}, not {status}")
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
        """RunLeave."""
        self._respondable(t, RUNNING)
        self.status[t] = IDLE
        self.need[t] = frozenset()
        self.holds[t] = frozenset()
        self._respond(t)

    def run_leave_and_wait(self, t: Task, s: RSet) -> None:
        """RunLeaveAndWait(t, S)."""
        self._respondable(t, RUNNING)
        self._needed(t, s)
        self._join(t)
        self.status[t] = WAITING
        self.need[t] = s
        self.holds[t] = frozenset()
        self._respond(t)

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
        """IdleStay."""
        self._respondable(t, IDLE)
        self._respond(t)

    def idle_enter(self, t: Task, s: RSet) -> None:
        """IdleEnter(t, S)."""
        self._respondable(t, IDLE)
        self._needed(t, s)
        self._require(self.can_enter(t, s), f"{t} may not enter with {sorted(map(str, s))}")
        self.status[t] = RUNNING
        self.need[t] = s
        self.holds[t] = s
        self._respond(t)

    def idle_wait(self, t: Task, s: RSet) -> None:
        """IdleWait(t, S)."""
        self._respondable(t, IDLE)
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
        action of the spec that fits and returns it."""
        st = self.status[t]
        if st == RUNNING:
            if wants is None:
                self.run_leave(t)
                return Step("RunLeave", t)
            if wants == self.holds[t]:
                self.run_stay(t)
                return Step("RunStay", t)
            self.run_leave_and_wait(t, wants)
            return Step("RunLeaveAndWait", t, wants)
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
        """An order in which the tasks may respond to the latest update: running and idle
        tasks first (in task order), then the waiting tasks in wait order."""
        first = [t for t in self.tasks if self.status[t] != WAITING]
        return first + self.wait_order()

    # ------------------------------------------------------------ checks and exploration
    def check_invariants(self) -> list[str]:
        """The spec's MutualExclusion, NoHoldAndWait and WaitOrderOK; the violations."""
        bad = []
        seen: dict[Resource, Task] = {}
        for t in self.tasks:
            for r in self.holds[t]:
                if r in seen:
                    bad.append(f"MutualExclusion: {r} held by {seen[r]} and {t}")
                seen[r] = t
            st = self.status[t]
            if st != RUNNING and self.holds[t]:
                bad.append(f"NoHoldAndWait: {st} task {t} holds {sorted(map(str, self.holds[t]))}")
            if st == RUNNING and (self.holds[t] != self.need[t] or not self.need[t]):
                bad.append(f"NoHoldAndWait: running task {t} holds other than it entered with")
            if st == IDLE and self.need[t]:
                bad.append(f"NoHoldAndWait: idle task {t} needs resources")
            if (self.order[t] == 0) != (st != WAITING):
                bad.append(f"WaitOrderOK: {t} is {st} with order {self.order[t]}")
        ranks = sorted(self.order[t] for t in self.waiting())
        if ranks != list(range(1, len(ranks) + 1)):
            bad.append(f"WaitOrderOK: ranks {ranks}")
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
        rows, self.time_, self.jumped = state
        for t, st, nd, hd, od, sn in rows:
            self.status[t], self.need[t], self.holds[t] = st, nd, hd
            self.order[t], self.seen_[t] = od, sn

    def successors(self) -> Iterator[tuple[Step, Frozen]]:
        """Every enabled action from the current state and the state it leads to (the
        current state is restored afterwards).  Needs ``needs``."""
        assert self.needs is not None, "exploration needs the Needs table"
        start = self.freeze()
        moves: list[tuple[str, Task | None, RSet | None]] = [("percept_update", None, None)]
        for t in self.tasks:
            moves += [("run_stay", t, None), ("run_leave", t, None), ("wait_keep", t, None),
                      ("stop_waiting", t, None), ("idle_stay", t, None)]
            for need in self.needs[t]:
                moves += [(m, t, need) for m in ("run_leave_and_wait", "wait_change", "acquire",
                                                 "idle_enter", "idle_wait")]
        for name, t, s in moves:
            method = getattr(self, name)
            try:
                if t is None:
                    method()
                elif s is None:
                    method(t)
                else:
                    method(t, s)
            except ArbiterError:
                self.thaw(start)
                continue
            yield Step(name, t, s), self.freeze()
            self.thaw(start)
