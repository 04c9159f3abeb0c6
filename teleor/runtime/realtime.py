"""The agent in real time: one thread owns the agent; percepts, messages and task commands
arrive from other threads.

:class:`RealTimeAgent` runs the same driver (:class:`teleor.runtime.driver.Driver`) as the
deterministic replay, handing it the terms it is given (one
atomic BeliefStore update per percept batch, every task responding in the arbiter's order,
the hooks), on a wall clock.  Other threads call :meth:`RealTimeAgent.percepts`,
:meth:`~RealTimeAgent.update`, :meth:`~RealTimeAgent.message`,
:meth:`~RealTimeAgent.start_task` and :meth:`~RealTimeAgent.kill_task`; these only queue
work, so a sensor thread never waits for an evaluation.  Percept batches that queue up
while a round runs are merged into one update (the latest full set, then the later
additions and removals), as the paper's percept handler does.  Timers (``min`` times, timed
sequences, ``wait``) fire on time while the queue is quiet.

A fault never stops the agent: a robot interface that raises (even ``KeyboardInterrupt`` or
``SystemExit``), a hook that fails or a bad fact is recorded in
:attr:`RealTimeAgent.errors` (and the trace), and the tasks carry on.  An unexpected
exception in a task's round fails that task alone (``task-fault``, naming the task and the
rule): its actions are stopped, its resources released, and the update completes for the
others.  ``errors`` is an :class:`~teleor.runtime.faults.ErrorLog`: the most recent
entries, with counts of all.
"""

from __future__ import annotations

import queue
import threading
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable

from teleor.logic.terms import Term, term_text
from teleor.runtime.controls import Control, RobotInterface, redo, send, send_for
from teleor.runtime.evaluator import Program
from teleor.runtime.faults import TASK_FAULT, ErrorLog
from teleor.runtime.driver import Driver
from teleor.runtime.timers import Clock, WallClock
from teleor.runtime.trace import NullSink, TraceSink


class _GuardedRobot:
    """Passes controls on; a robot that raises is an error entry, not a dead agent."""

    def __init__(self, robot: RobotInterface, errors: ErrorLog, lock: threading.RLock) -> None:
        self.robot = robot
        self.errors = errors
        self.lock = lock

    def _call(self, what: str, fn: Any, *args: Term) -> None:
        try:
            fn(*args)
        except (Exception, KeyboardInterrupt, SystemExit) as err:
            # the robot's fault, reported, and the agent goes on (a KeyboardInterrupt or
            # SystemExit out of a driver must not end the agent's thread either)
            with self.lock:
                self.errors.append(f"robot interface: {what}({', '.join(map(term_text, args))}) "
                                   f"raised {type(err).__name__}: {err}")

    def start(self, action: Term) -> None:
        self._call("start", self.robot.start, action)

    def stop(self, action: Term) -> None:
        self._call("stop", self.robot.stop, action)

    def modify(self, old: Term, new: Term) -> None:
        self._call("modify", self.robot.modify, old, new)

    def do(self, action: Term) -> None:
        self._call("do", self.robot.do, action)

    def redo(self, action: Term) -> None:
        self._call("redo", lambda a: redo(self.robot, a), action)

    def task_controls(self, task: str, controls: list[Control]) -> None:
        """A task's controls of one round (to a robot that tells tasks apart, together;
        else one by one, each guarded)."""
        if not callable(getattr(self.robot, "task_controls", None)):
            send(self, controls)
            return
        try:
            send_for(self.robot, controls, task)
        except (Exception, KeyboardInterrupt, SystemExit) as err:
            with self.lock:
                self.errors.append(f"robot interface: the controls of task {task} "
                                   f"({', '.join(c.text() for c in controls)}) raised "
                                   f"{type(err).__name__}: {err}")


@dataclass
class _Item:
    kind: str                       # percepts, delta, message, invalid, start, kill, stop
    facts: list[Term] = field(default_factory=list)
    remove: list[Term] = field(default_factory=list)
    message: Term | None = None
    sender: Term | None = None
    name: str = ""
    call: Term | None = None


class RealTimeAgent:
    def __init__(self, program: Program, robot: RobotInterface,
                 tasks: Iterable[tuple[str, Term]] = (), sink: TraceSink | None = None,
                 clock: Clock | None = None, step7: bool = True, monitor: bool = False) -> None:
        self.errors = ErrorLog()
        self._lock = threading.RLock()
        self.clock = clock or WallClock()
        self.replay = Driver(program, list(tasks), sink or NullSink(), step7=step7,
                             robot=_GuardedRobot(robot, self.errors, self._lock),
                             monitor=monitor)
        self._q: queue.Queue[_Item] = queue.Queue()
        self._thread: threading.Thread | None = None
        self._pending = 0
        self._cond = threading.Condition()
        self.rounds = 0

    # -- what other threads call
    def start(self) -> "RealTimeAgent":
        if self._thread is None:
            self._thread = threading.Thread(target=self._loop, name="teleor-agent", daemon=True)
            self._thread.start()
        return self

    def stop(self, timeout: float = 5.0) -> None:
        if self._thread is not None:
            self._put(_Item("stop"))
            self._thread.join(timeout)
            self._thread = None

    def percepts(self, facts: Iterable[Term]) -> None:
        """A full percept batch (convention ``all``)."""
        self._put(_Item("percepts", list(facts)))

    def update(self, add: Iterable[Term] = (), remove: Iterable[Term] = ()) -> None:
        """A percept batch of changes (convention ``updates``)."""
        self._put(_Item("delta", list(add), list(remove)))

    def message(self, msg: Term, sender: Term) -> None:
        self._put(_Item("message", message=msg, sender=sender))

    def invalid_message(self, msg: Term, sender: Term) -> None:
        """A message refused for its type: only handle_invalid_message runs (see
        Driver.invalid_message)."""
        self._put(_Item("invalid", message=msg, sender=sender))

    def start_task(self, name: str, call: Term) -> None:
        self._put(_Item("start", name=name, call=call))

    def kill_task(self, name: str) -> None:
        self._put(_Item("kill", name=name))

    def wait_idle(self, timeout: float = 5.0) -> bool:
        """Block until everything queued so far has been handled (for tests and tools)."""
        with self._cond:
            return self._cond.wait_for(lambda: self._pending == 0, timeout)

    def state(self) -> dict[str, dict[str, object]]:
        with self._lock:
            return self.replay.agent.state()

    @property
    def failed(self) -> dict[str, str]:
        with self._lock:
            return dict(self.replay.failed)

    # -- the agent's thread
    def _put(self, item: _Item) -> None:
        with self._cond:
            self._pending += 1
        self._q.put(item)

    def _done(self, n: int) -> None:
        with self._cond:
            self._pending -= n
            self._cond.notify_all()

    def _loop(self) -> None:
        while True:
            wake = self.replay.wakeup
            timeout = None if wake is None else max(0.0, wake - self.clock.now())
            try:
                first = self._q.get(timeout=timeout)
            except queue.Empty:
                self._handle([])
                continue
            items = [first]
            while True:
                try:
                    items.append(self._q.get_nowait())
                except queue.Empty:
                    break
            if any(i.kind == "stop" for i in items):
                self._handle([i for i in items if i.kind != "stop"])
                self._done(len(items))
                return
            self._handle(items)
            self._done(len(items))

    def _handle(self, items: list[_Item]) -> None:
        now = self.clock.now()
        with self._lock:
            try:
                self._handle_locked(items, now)
            except (Exception, KeyboardInterrupt, SystemExit) as err:
                # a fault in a round: reported; the agent goes on
                self.errors.append(f"at {now:.3f}s: {type(err).__name__}: {err}")
                self._recover(now)
                wake = self.replay.wakeup
                if wake is not None and wake <= now:  # not again at once, in a loop
                    self.replay.wakeup = None

    def _recover(self, now: float) -> None:
        """After a fault outside any one task's evaluation: if the arbiter was left in the
        middle of an update, every task that had not responded yet fails (its actions
        stopped, its resources released), so that the next update can start."""
        agent = self.replay.agent
        arb = agent.arbiter
        from teleor.runtime.controls import compute_controls
        for name in [str(t) for t in arb.tasks if not arb.responded(t)]:
            ev = agent.tasks.pop(name, None)
            arb.remove_task(name, "Fail")
            agent.failed[name] = f"[{TASK_FAULT}] the round at {now:.3f}s broke off " \
                                 f"before the task responded"
            self.errors.append(f"task {name} failed: {agent.failed[name]}")
            if ev is not None and self.replay.robot is not None:
                send_for(self.replay.robot, compute_controls(
                    ev.last_actions, [], discrete=frozenset(agent.program.discrete)), name)
                ev.last_actions = []

    def _handle_locked(self, items: list[_Item], now: float) -> None:
        drv = self.replay
        if not items:                       # a timer fell due
            self._run(lambda: drv.advance(now))
            return
        batch: _Item | None = None
        for item in items + [_Item("flush")]:
            if item.kind in ("percepts", "delta"):
                batch = _merge(batch, item)
                continue
            if batch is not None:
                b = batch
                if b.kind == "percepts":
                    self._run(lambda: drv.percepts(b.facts, now))
                else:
                    self._run(lambda: drv.update(b.facts, b.remove, now))
                batch = None
            if item.kind == "message" and item.message is not None and item.sender is not None:
                msg, sender = item.message, item.sender
                self._run(lambda: drv.message(msg, sender, now))
            elif item.kind == "invalid" and item.message is not None \
                    and item.sender is not None:
                msg, sender = item.message, item.sender
                self._run(lambda: drv.invalid_message(msg, sender, now))
            elif item.kind == "start" and item.call is not None:
                if item.name in drv.agent.tasks:
                    self.errors.append(f"start_task: a task named {item.name} exists already")
                else:
                    drv.start_task(item.name, item.call)
            elif item.kind == "kill":
                if item.name not in drv.agent.tasks:
                    self.errors.append(f"kill_task: no task named {item.name}")
                else:
                    drv.kill_task(item.name)

    def _run(self, input_: Callable[[], None]) -> None:
        """Hand one input to the driver; a task it failed by a fault is an error entry."""
        before = set(self.replay.failed)
        try:
            input_()
        finally:
            self.rounds += 1
            for name, why in self.replay.failed.items():
                if name not in before and why.startswith(f"[{TASK_FAULT}]"):
                    self.errors.append(f"task {name} failed: {why}")


def _merge(batch: _Item | None, item: _Item) -> _Item:
    """Two queued percept batches as one: a full set replaces what came before it."""
    if batch is None or item.kind == "percepts":
        return _Item(item.kind, list(item.facts), list(item.remove))
    if batch.kind == "percepts":
        gone = set(item.remove)
        facts = [f for f in batch.facts if f not in gone] + list(item.facts)
        return _Item("percepts", facts)
    removed = set(map(term_text, item.remove))
    added = [f for f in batch.facts if term_text(f) not in removed] + list(item.facts)
    new = set(item.facts)
    return _Item("delta", added, [f for f in batch.remove if f not in new] + item.remove)
