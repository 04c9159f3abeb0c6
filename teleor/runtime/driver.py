"""The one driver of the agent: one task or many (a single task is an agent with one task).

A :class:`Driver` owns an :class:`~teleor.runtime.agent.Agent`, a clock and a trace sink.
Its inputs are terms, never text: :meth:`Driver.percepts` (a full percept batch),
:meth:`Driver.update` (additions and removals), :meth:`Driver.message`,
:meth:`Driver.remember` (beliefs told from outside the program), :meth:`Driver.advance`
(time passes), :meth:`Driver.start_task` and :meth:`Driver.kill_task`.  Each input first
runs the timers that fall due before its time (``min`` times, timed steps, ``wait``), then
is one atomic BeliefStore update after which every task responds in the arbiter's order;
the belief updates a round makes (``++ remember/forget``, the hooks') form the next update,
at the same time, up to :data:`MAX_CHAINED` times.  Controls go to the robot interface,
messages to the router, events to the sink (typed, :mod:`teleor.runtime.events`).

Everything that runs a program drives it through this class: ``teleor trace`` (through
:meth:`Driver.feed`, one script line at a time), the API's :class:`teleor.api.Agent`, the
real-time agent's thread, the network agent and the simulator.

A run of one task of a program without ``task_atomic`` procedures writes no ``arbiter``
events and no ``task_name`` on its rounds (there is nothing to arbitrate) until a second
task starts; otherwise the two are the same run.
"""

from __future__ import annotations

from collections import deque
from typing import Iterable, Sequence

from teleor.logic.terms import Atom, Struct, Term, deref, term_text
from teleor.runtime.agent import COORDINATION, Agent, AgentRound, percept_batch, ignored_hooks
from teleor.runtime.beliefs import ChangeSet, Snapshot, Update, fact_key
from teleor.runtime.controls import Control, RobotInterface, send_for
from teleor.runtime.evaluator import Program, Round
from teleor.runtime.events import (ArbiterEvent, BeliefsEvent, Event, HookEvent, MessageEvent,
                                   NoteEvent, PerceptsEvent, RejectedFact, RoundEvent,
                                   StoreEvent, TaskEvent, WarningEvent, emit)
from teleor.runtime.messages import InProcessRouter, Router
from teleor.runtime.sequences import add_updates
from teleor.runtime.timers import SimClock, Timers
from teleor.runtime.trace import NullSink, TraceSink

MAX_CHAINED = 20
"""Rounds whose own belief updates trigger another round, at one instant, at most."""

MAX_TIMER_ROUNDS = 10_000
"""Timer rounds in one stretch without input (up to the next input, or to ``until``), at
most: a periodic timer and a far-off time (``--until 1e9``) would otherwise run, and
trace, without end.  Past it a ``warning`` event says so."""

ROUND_WINDOW = 1000
"""The most recent task rounds a driver keeps (``round_count`` counts them all)."""


def _fact(key: tuple[str, int], row: tuple[Term, ...]) -> Term:
    """A stored fact as a term: a relation of no arguments as ``p()``, the way programs
    declare and perceive it (the store keeps ``p`` and ``p()`` as one fact)."""
    return Struct(key[0], row)


DEFAULT_PROCESS_NAME = "agent"
"""The name ``this_process_name`` gives an agent made without an address (TeleoR 1.0's
default agent name, and the oracle's)."""


def process_name(me: Term | None) -> str:
    """The process name of an agent address ``name@host`` (the name part; a thread name
    before ``:`` dropped), or :data:`DEFAULT_PROCESS_NAME`."""
    if me is None:
        return DEFAULT_PROCESS_NAME
    text = term_text(deref(me)).strip("'")
    text = text.split("@", 1)[0]
    return text.rsplit(":", 1)[-1] or DEFAULT_PROCESS_NAME


def _pred(fact: Term) -> tuple[str, int]:
    f = deref(fact)
    return (f.name, len(f.args)) if isinstance(f, Struct) else (term_text(f), 0)


class Driver:
    """The agent on a simulated clock, stepped by its caller (see the module's text)."""

    def __init__(self, program: Program, tasks: Sequence[tuple[str, Term]], sink: TraceSink,
                 step7: bool = True, robot: RobotInterface | None = None,
                 router: Router | None = None, monitor: bool = True,
                 me: Term | None = None) -> None:
        self.program = program
        self.agent = Agent(program, step7=step7, monitor=monitor)
        self.router: Router = router if router is not None else InProcessRouter()
        self.me = me
        self.robot = robot
        self.sink = sink
        self.clock = SimClock()
        self.wakeup: float | None = None
        self.last: dict[str, Round] = {}          # each task's latest round
        self.rounds: deque[Round] = deque(maxlen=ROUND_WINDOW)
        self.round_count = 0
        self.names: dict[str, str] = {}          # task name -> its start call's text
        self.multi = len(tasks) != 1 or bool(program.atomic)
        # remember_for(Facts, Secs): when each fact is to be forgotten (timers.py)
        self.expiry = Timers()
        self._expiring: dict[int, Term] = {}
        self._expiry_seq = 0
        self.process_name = ""
        self.name_process(process_name(me))
        for name, call in tasks:
            self.agent.start_task(name, call)
            self.names[name] = term_text(call)
        for message in ignored_hooks(program):
            self._emit(WarningEvent(0.0, None, message))
        # the store as the trace last described it (its `store` events give the changes)
        self._store_seen: Snapshot | None = None
        self._percept_keys: set[tuple[str, int]] = set(self.agent.store.percept_decls)
        if self._tracing:
            self._store_event(0.0)

    def name_process(self, name: str) -> None:
        """The agent's name, which ``this_process_name(N)`` (and ``this_agent_name``)
        answers: ``teleor agent --name NAME`` gives it; a driver made without an address
        (``me``) is named :data:`DEFAULT_PROCESS_NAME`, TeleoR 1.0's default (the
        oracle's) ``agent``.  A caller that runs several agents names each."""
        self.process_name = name
        self.agent.store.apply(Update(coordination={("this_process_name", 1):
                                                    [(Atom(name),)]}))

    @property
    def failed(self) -> dict[str, str]:
        """Tasks that failed, with the reason (their resources were released)."""
        return self.agent.failed

    @property
    def _tracing(self) -> bool:
        return type(self.sink) is not NullSink

    def _emit(self, ev: Event) -> None:
        emit(self.sink, ev)

    def _send(self, controls: list[Control], task: str | None = None) -> None:
        """A task's controls of one round (``task``: whose, for a robot that tells tasks
        apart; see controls.send_for)."""
        if self.robot is not None and controls:
            send_for(self.robot, controls, task)

    # -- inputs (terms, never text)
    def at(self, time: float | None) -> float:
        """Move the clock to ``time`` (never back), first running the timers that fall due
        before it; the time now."""
        if time is not None:
            self._timers_until(time)
            self.clock.set(max(time, self.clock.now()))
            due = self.expiry.next_deadline()
            if due is not None and due <= self.clock.now() + 1e-9:
                # remember_for facts whose time is now go before the input comes
                now = self.clock.now()
                self._round("timer", self._expire(now))
        return self.clock.now()

    def percepts(self, facts: Iterable[Term], time: float | None = None) -> None:
        """A full percept batch (convention ``all``): these facts replace every percept."""
        batch = list(facts)
        now = self.at(time)
        # the trace lists a full batch by predicate (stable: the given order within one)
        self._percepts(Update(percepts=batch, time=now, new_percepts=True),
                       sorted(batch, key=_pred) if self._tracing else batch, now)

    def update(self, add: Iterable[Term] = (), remove: Iterable[Term] = (),
               time: float | None = None) -> None:
        """A percept batch of changes (convention ``updates``): ``add`` these facts,
        ``remove`` those (patterns)."""
        added, removed = list(add), list(remove)
        now = self.at(time)
        self._percepts(Update(add=added, remove=removed, time=now, new_percepts=True), added, now)

    def _percepts(self, upd: Update, given: list[Term], now: float) -> None:
        change, hooks = percept_batch(self.program, self.agent.store, upd, now)
        self._emit(PerceptsEvent(change.update, now, given,
                                 [RejectedFact(r.fact, r.reason) for r in change.rejected]))
        if self._tracing:
            self._percept_keys.update(k for k in map(fact_key, given) if k is not None)
            self._store_event(now)
        # post_process_percepts's belief updates are in the batch's update already
        self._hook_outputs(hooks, now, [], [], {})
        self.agent.hook_tasks(hooks)
        self._hook_tasks(hooks, now)
        self._round("percepts", change)

    def message(self, msg: Term, sender: Term, time: float | None = None) -> None:
        """A message: ``handle_message(Msg, From)`` decides what it means (a message no rule
        of it accepts goes to ``handle_invalid_message``, else it is a note); the hooks'
        belief updates form the next update, after which every task responds."""
        now = self.at(time)
        self._emit(MessageEvent(now, msg, sender))
        self._after_message(self.agent.message(now, msg, sender), now)

    def invalid_message(self, msg: Term, sender: Term, time: float | None = None) -> None:
        """A message its receiver refused (not of the type of ``handle_message``'s first
        argument: TeleoR 1.0's invalid message): only ``handle_invalid_message(Msg,
        From)`` runs (without a rule that accepts it, a note says so); then every task
        responds, as after any message."""
        now = self.at(time)
        self._emit(MessageEvent(now, msg, sender))
        out = AgentRound(now)
        if not self.agent._hook(out, "handle_invalid_message", (msg, sender)):
            out.notes.append(f"message {term_text(msg)} from {term_text(sender)} refused: "
                             f"it is not of the program's message type, and no rule of "
                             f"handle_invalid_message accepts it")
        self.agent.hook_tasks(out)
        self._after_message(out, now)

    def _after_message(self, out: AgentRound, now: float) -> None:
        """The hooks' belief updates (the next update), their messages and tasks; then a
        round of every task."""
        remember: list[Term] = []
        forget: list[Term] = []
        globals_: dict[str, int | float] = {}
        self._hook_outputs(out, now, remember, forget, globals_)
        self._hook_tasks(out, now)
        change = self.agent.store.apply(Update(remember=remember, forget=forget,
                                               globals=globals_, time=now))
        self._store_event(now)
        self._round("message", change)

    def remember(self, facts: Iterable[Term], time: float | None = None,
                 forget: Iterable[Term] = ()) -> None:
        """Beliefs told from outside the program (the network runtime's ``send_failed``,
        an embedded agent's hooks: teleor/runtime/embedded.py), and beliefs forgotten
        (patterns): one update, then a round of every task."""
        told = list(facts)
        now = self.at(time)
        change = self.agent.store.apply(Update(remember=told, forget=list(forget), time=now))
        self._emit(BeliefsEvent(now, told, [RejectedFact(r.fact, r.reason)
                                            for r in change.rejected]))
        self._store_event(now)
        self._round("beliefs", change)

    def advance(self, time: float) -> None:
        """Time passes up to ``time``: the timers that fall due run, then a round at it."""
        now = self.at(time)
        change = self._expire(now)
        self._round("time", change if change is not None else
                    ChangeSet(self.agent.store.snapshot().update, now, frozenset()))

    def start_task(self, name: str, call: Term) -> None:
        """Start a task between rounds (an ``arbiter`` event says so); ValueError if a task
        of that name runs."""
        self.agent.start_task(name, call)
        self.last.pop(name, None)   # a task of that name that ended: its round is not this one's
        self.names[name] = term_text(call)
        self._more_tasks()
        self._tasks_event(self.clock.now(), [(name, "Start", None)])
        if not self.multi:
            self._emit(TaskEvent(self.clock.now(), name, self.names[name], "start"))

    def kill_task(self, name: str) -> list[Control]:
        """End a task between rounds: its robot actions are stopped (sent to the robot and
        returned) and its resources released; ValueError if no task has that name."""
        stops = self.agent.kill_task(name)
        self._send(stops, name)
        self._tasks_event(self.clock.now(), [(name, "Kill", None)])
        if not self.multi:
            self._emit(TaskEvent(self.clock.now(), name, self.names.get(name, name), "kill"))
        return stops

    def finish(self, until: float | None = None) -> None:
        """After the input: run the timers the tasks ask for up to ``until``."""
        if until is not None:
            self._timers_until(until + 1e-9)

    # -- the rounds
    def _more_tasks(self) -> None:
        if len(self.names) > 1:
            self.multi = True

    def _note_started(self, out: AgentRound) -> None:
        """Tasks that rules or hooks started: their names and calls, for the trace."""
        for name, what, _ in out.sequence:
            if what == "Start" and name not in self.names and name in self.agent.tasks:
                self.names[name] = term_text(self.agent.tasks[name].root)
        self._more_tasks()

    def _forget_started(self, out: AgentRound) -> None:
        """A task started in this update has had no round yet: the latest round of an
        ended task of the same name (its timers, such as a min time due earlier) is not
        its own."""
        for name, what, _ in out.sequence:
            if what == "Start":
                self.last.pop(name, None)

    def _tasks_event(self, now: float, sequence: list[tuple[str, str, list[str] | None]]
                     ) -> None:
        """Tasks started or killed outside a round: the spec's Start/Kill actions, so that
        a trace check knows where the spec's fixed task set changes."""
        if self.multi:
            self._emit(ArbiterEvent(self.agent.store.snapshot().update, now, self.agent.state(),
                                    {}, sequence, dict(self.agent.failed)))

    def _round(self, cause: str, change: ChangeSet | None) -> None:
        now = self.clock.now()
        for _ in range(MAX_CHAINED):
            update = self.agent.store.snapshot().update
            out = self.agent.step(now, change)
            self._note_started(out)
            remember: list[Term] = []
            forget: list[Term] = []
            globals_: dict[str, int | float] = {}
            for name, r in out.rounds.items():
                self.last[name] = r
                self.rounds.append(r)
                self.round_count += 1
                self._send(r.controls, name)
                self._emit(RoundEvent(update, now, self.names.get(name, name), cause, r,
                                      name if self.multi else None))
                add_updates(remember, forget, r.remember, r.forget)   # in task order
                globals_.update(r.globals)
                self._remember_for(r.expiring, now)
                for msg, to in r.messages:
                    self.router.send(msg, to, self.me)
            for name, stops in out.killed.items():
                self._send(stops, name)
            self._forget_started(out)
            self._hook_outputs(out, now, remember, forget, globals_)
            wakeups = [self.last[n].wakeup for n in self.agent.tasks
                       if n in self.last and self.last[n].wakeup is not None]
            self.wakeup = min(wakeups) if wakeups else None  # type: ignore[type-var]
            self._wake_for_expiry()
            if self.multi:
                self._emit(ArbiterEvent(update, now, self.agent.state(), out.steps,
                                        out.sequence, dict(self.agent.failed), out.acting,
                                        out.uses))
            if not (remember or forget or globals_):
                return
            change = self.agent.store.apply(Update(remember=remember, forget=forget,
                                                   globals=globals_, time=now))
            self._store_event(now)
            cause = "beliefs"
        self._emit(WarningEvent(now, None if self.multi else self._only_call(),
                                f"belief updates kept triggering rounds at t={now}; stopped "
                                f"after {MAX_CHAINED}"))

    def _store_event(self, now: float) -> None:
        """A ``store`` event: what changed in the BeliefStore since the last one (percept
        and remembered facts added and removed, globals set; the coordination facts left
        out), if anything did.  Only when tracing: a table that changed is a new object in
        the snapshot, so finding the changes costs a look at each table's identity."""
        if not self._tracing:
            return
        new = self.agent.store.snapshot()
        old = self._store_seen
        if new is old:
            return
        self._store_seen = new
        old_tables = old.tables if old is not None else {}
        lists: dict[bool, tuple[list[Term], list[Term]]] = {True: ([], []), False: ([], [])}
        for key in sorted(set(old_tables) | set(new.tables)):
            before, after = old_tables.get(key), new.tables.get(key)
            if before is after or key in COORDINATION:
                continue
            was = list(before.rows) if before is not None else []
            now_rows = list(after.rows) if after is not None else []
            gone, kept = set(now_rows), set(was)
            added, removed = lists[key in self._percept_keys]
            added += [_fact(key, r) for r in now_rows if r not in kept]
            removed += [_fact(key, r) for r in was if r not in gone]
        old_globals = old.globals if old is not None else {}
        changed = {k: v for k, v in new.globals.items()
                   if k not in old_globals or old_globals[k] != v
                   or type(old_globals[k]) is not type(v)}
        if any(lists[True]) or any(lists[False]) or changed:
            self._emit(StoreEvent(new.update, now, lists[True][0], lists[True][1],
                                  lists[False][0], lists[False][1], changed))

    def _only_call(self) -> str | None:
        return next(iter(self.names.values()), None)

    def _hook_outputs(self, out: AgentRound, now: float, remember: list[Term],
                      forget: list[Term], globals_: dict[str, int | float]) -> None:
        """The hooks that ran (handle_message, resources_hook, post_process_percepts):
        their events, belief updates (for the next update) and messages; the tasks they
        start or kill; notes (hook faults, ignored messages) become events."""
        for name, r in out.hooks:
            self._emit(HookEvent(now, name, r))
            add_updates(remember, forget, r.remember, r.forget)
            globals_.update(r.globals)
            self._remember_for(r.expiring, now)
            for msg, to in r.messages:
                self.router.send(msg, to, self.me)
        for note in out.notes:
            self._emit(NoteEvent(now, note))

    def _hook_tasks(self, out: AgentRound, now: float) -> None:
        """The tasks a hook (outside a round) started or killed: killed tasks' actions
        stop; an arbiter event says what changed."""
        for name, stops in out.killed.items():
            self._send(stops, name)
        if out.sequence:
            self._note_started(out)
            self._forget_started(out)
            self._tasks_event(now, out.sequence)

    # -- remember_for: beliefs forgotten after a time
    def _remember_for(self, expiring: list[tuple[Term, float]], now: float) -> None:
        """Facts remembered by ``remember_for(Facts, Secs)`` (they are remembered with the
        round's other beliefs): each is forgotten ``Secs`` seconds from now, by a timer."""
        for fact, secs in expiring:
            self._expiry_seq += 1
            self._expiring[self._expiry_seq] = fact
            self.expiry.set(self._expiry_seq, now + secs)
        if expiring:
            self._wake_for_expiry()

    def _wake_for_expiry(self) -> None:
        due = self.expiry.next_deadline()
        if due is not None and (self.wakeup is None or due < self.wakeup):
            self.wakeup = due

    def _expire(self, now: float) -> ChangeSet | None:
        """Forget the facts whose remember_for time has come (one update), if any."""
        keys = self.expiry.expired(now + 1e-9)
        if not keys:
            return None
        facts = [self._expiring.pop(k) for k in keys if k in self._expiring]
        return self.agent.store.apply(Update(forget=facts, time=now))

    def _timers_until(self, t: float) -> None:
        n = 0
        due = self.expiry.next_deadline()
        if due is not None and due < t:
            self._wake_for_expiry()
        while self.wakeup is not None and self.wakeup < t:
            n += 1
            if n > MAX_TIMER_ROUNDS:
                self._emit(WarningEvent(
                    self.clock.now(), "agent" if self.multi else self._only_call(),
                    f"timers fell due {MAX_TIMER_ROUNDS} times on the way to t={t}; stopped "
                    f"at t={round(self.clock.now(), 6)} (a periodic timer: ask for less time)"))
                return
            self.clock.set(self.wakeup)
            change = self._expire(self.wakeup)
            self._round("timer", change if change is not None else
                        ChangeSet(self.agent.store.snapshot().update, self.wakeup,
                                  frozenset()))
