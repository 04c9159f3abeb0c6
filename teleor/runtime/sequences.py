"""Action sequences that outlive their round: suspension, the ``receive`` mailbox, and the
beliefs a sequence sees.

TeleoR 1.0 runs a QuLog action sequence in a thread, and an action that has to wait --
``wait(C)`` while C does not hold, ``receive`` (or ``Msg from Addr``) with no matching
message, ``thread_sleep(T)``, ``wait_case`` -- suspends that thread (refman 4.10.4, 6.3.2,
7.7).  Here an action sequence is a generator (:mod:`teleor.runtime.actions`): a blocking
action *yields* a :class:`Block`, and :class:`ActionThreads`, one per agent, keeps the
suspended generator -- its continuation -- with its own :class:`~teleor.logic.compile.Context`
and its own output round.  The agent goes on with its rounds; in each later round the
suspended sequences are resumed once, against that round's beliefs, globals, time and
mailbox: the blocking action tests its condition again and either goes on (to the end of
the sequence or to the next blocking action) or yields again.  Nothing here waits: a
suspended sequence never holds the round loop, and at most :data:`MAX_SUSPENDED` are kept.

What a resumed sequence does (belief updates, messages, task requests, text) goes into the
round that resumed it and takes effect as that round's ``++`` actions do.  A sequence's
``thread_sleep``/``timeout`` deadline becomes the round's ``wakeup``, so every driver
(``teleor trace``, the multi-task agent, the real-time agent) runs a round when it falls.

The mailbox (:attr:`ActionThreads.mailbox`) holds the messages that reached the agent and
that no ``handle_message`` rule accepted, oldest first, at most :data:`MAX_MAILBOX`
(:func:`post`).

Belief updates inside a sequence (refman 7.7: "each such action atomically modifies the
collection of dynamic facts"): the sequence itself sees each ``remember``/``forget`` at once
-- its later conditions are asked against :class:`Overlay`, the round's beliefs with the
sequence's own updates applied in order -- while the tasks and the other sequences see them
from the next round, when the store applies them as one update (docs/semantics.md).
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass
from typing import Any, Callable, Generator, Iterator, Mapping, Sequence

from teleor.logic.builtins import EvalError
from teleor.logic.compile import Context, FactTable
from teleor.logic.terms import Term, Var, deref, resolve, term_text, undo, unify
from teleor.runtime.rounds import Round
from teleor.runtime.subscriptions import Subscriptions

MAX_SUSPENDED = 64
"""Suspended action sequences one agent keeps at most; one more is a ``too-many-suspended``
error of the sequence that would be the next."""

MAX_MAILBOX = 1000
"""Messages waiting for a ``receive``, at most; past it the oldest is dropped, with a note."""

EPS = 1e-9


@dataclass
class Block:
    """What a suspended action waits for: ``what`` names it (for errors and notes);
    ``deadline`` is when a ``thread_sleep`` or ``timeout`` ends it (None: no time limit)."""
    what: str
    deadline: float | None = None


Seq = Generator[Block, None, Any]
"""A running action sequence (or action): yields a Block whenever it has to wait."""


# ---------------------------------------------------------------- the sequence's beliefs
Key = tuple[str, int]


def _key(fact: Term) -> Key | None:
    from teleor.logic.terms import Atom, Struct
    f = deref(fact)
    if type(f) is Atom:
        return (f.name, 0)
    if type(f) is Struct:
        return (f.name, len(f.args))
    return None


def _row(fact: Term) -> tuple[Term, ...]:
    from teleor.logic.terms import Struct
    f = deref(fact)
    return tuple(resolve(a) for a in f.args) if type(f) is Struct else ()


def _matches(pattern: tuple[Term, ...], row: tuple[Term, ...]) -> bool:
    trail: list[Var] = []
    ok = len(pattern) == len(row) and all(unify(p, v, trail) for p, v in zip(pattern, row))
    undo(trail, 0)
    return ok


class Overlay(Mapping[Key, FactTable]):
    """A fact source: ``base`` with a sequence's own updates applied in the order made
    (``remember`` adds a fact not there yet, at the end; ``forget`` removes every fact
    matching the pattern, as the BeliefStore does)."""

    def __init__(self, base: Mapping[Key, FactTable]) -> None:
        self.base = base
        self.tables: dict[Key, FactTable | None] = {}   # the changed predicates

    def _rows(self, key: Key) -> list[tuple[Term, ...]]:
        if key in self.tables:
            t = self.tables[key]
            return [] if t is None else list(t.rows)
        t = self.base.get(key)
        return [] if t is None else list(t.rows)

    def remember(self, fact: Term) -> None:
        key = _key(fact)
        if key is None:
            return
        rows, row = self._rows(key), _row(fact)
        if row not in rows:
            rows.append(row)
        self.tables[key] = FactTable(rows)

    def forget(self, pattern: Term) -> None:
        key = _key(pattern)
        if key is None:
            return
        pat = _row(pattern)
        rows = [r for r in self._rows(key) if not _matches(pat, r)]
        self.tables[key] = FactTable(rows) if rows else None

    def __getitem__(self, key: Key) -> FactTable:
        if key in self.tables:
            t = self.tables[key]
            if t is None:
                raise KeyError(key)
            return t
        return self.base[key]

    def get(self, key: Key, default: FactTable | None = None) -> FactTable | None:  # type: ignore[override]
        if key in self.tables:
            t = self.tables[key]
            return default if t is None else t
        return self.base.get(key, default)

    def __iter__(self) -> Iterator[Key]:
        seen = set()
        for k in self.base:
            if self.get(k) is not None:
                seen.add(k)
                yield k
        for k, t in self.tables.items():
            if t is not None and k not in seen:
                yield k

    def __len__(self) -> int:
        return sum(1 for _ in self)

    @property
    def globals(self) -> Any:       # a Snapshot's globals, for code that reads them
        return getattr(self.base, "globals", {})


def updated(ctx: Context, out: Any, remember: list[Term], forget: list[Term]) -> None:
    """A sequence remembered / forgot facts (forgets first, as ``forget_remember``): from
    now on its conditions see them.  A forget also cancels the sequence's own pending
    remembers it matches, so that the update the store applies after the round (forgets
    before remembers) leaves what the sequence saw."""
    old = ctx.facts
    facts = Overlay(old.base if isinstance(old, Overlay) else old)
    if isinstance(old, Overlay):      # a new view each time: a `try` can go back to one
        facts.tables = dict(old.tables)
    ctx.facts = facts
    pending = getattr(out, "remember", None)   # (what was handed on already is applied)
    for f in forget:
        facts.forget(f)
        if pending is not None and _key(f) is not None:
            pat = _row(f)
            pending[:] = [r for r in pending
                          if not (_key(r) == _key(f) and _matches(pat, _row(r)))]
    for f in remember:
        facts.remember(f)


# ---------------------------------------------------------------- suspended sequences
@dataclass
class Suspended:
    """One suspended action sequence: its continuation and the state it runs in."""
    gen: Seq
    ctx: Context
    out: Any                          # its own Round (see :func:`new_out`)
    globals_: dict[str, int | float]
    origin: str                       # what started it: "++ of Call", "handle_message(...)"
    owner: object | None              # the Evaluator whose ++ started it, or None (a hook)
    block: Block


FIELDS = ("remember", "forget", "messages", "tasks", "output", "expiring")


class SeqRound(Round):
    """A sequence's own output round (see :func:`new_out`)."""
    __slots__ = ("now", "suspendable", "taken", "slices")
    now: float
    suspendable: bool
    taken: dict[str, int]
    slices: int


def new_out(now: float, suspendable: bool) -> Any:
    """A sequence's own output round: what it did since it last handed its output on
    (``taken`` counts what it handed on already, so that a ``try`` can still undo what
    came after), the time (``now``), whether it may suspend, and how many times it was
    resumed (``slices``)."""
    out = SeqRound([], [], [])
    out.now = now
    out.suspendable = suspendable
    out.taken = {}
    out.slices = 0
    return out


def add_updates(remember: list[Term], forget: list[Term], more_remember: Sequence[Term],
                more_forget: Sequence[Term]) -> None:
    """Add the belief updates of an action sequence to those of the sequences that ran
    before it in the same update (``remember``/``forget``, changed in place), so that the
    store, which applies an update's forgets before its remembers, ends where running them
    one after the other would leave it (as TeleoR 1.0 runs a round's ``++`` parts): a
    forget cancels the earlier sequences' remembers it matches."""
    for f in more_forget:
        key = _key(f)
        if key is None:
            continue
        pat = _row(f)
        remember[:] = [r for r in remember if not (_key(r) == key and _matches(pat, _row(r)))]
    forget.extend(more_forget)
    remember.extend(more_remember)


def hand_on(src: Any, into: Any) -> None:
    """Move what a sequence did from its own round ``src`` into the round ``into`` (its
    belief updates after those already there: :func:`add_updates`)."""
    taken: dict[str, int] = src.taken
    add_updates(into.remember, into.forget, src.remember, src.forget)
    for name in FIELDS:
        items = getattr(src, name)
        if items:
            if name not in ("remember", "forget"):
                getattr(into, name).extend(items)
            taken[name] = taken.get(name, 0) + len(items)
            items.clear()
    if src.globals:
        into.globals.update(src.globals)
        src.globals.clear()


class ActionThreads:
    """The agent's suspended action sequences, its ``receive`` mailbox and its Pedro
    subscriptions (:mod:`teleor.runtime.subscriptions`)."""

    def __init__(self) -> None:
        self.mailbox: list[tuple[Term, Term]] = []
        self.subscriptions = Subscriptions()   # subscribe/2's, which transports follow
        self.suspended: list[Suspended] = []
        self.notes: list[str] = []      # faults of sequences no task owns, for the driver
        # set_default_message_thread(Name): the thread messages without one are for (the
        # agent has one inbox, which every message reaches)
        self.default_thread = "messages"
        self._round_key: tuple[float, object] | None = None
        self._done: dict[int, Any] = {}   # this round's resumed output, per owner

    # -- starting
    def run(self, make: Callable[[Context, Any], Seq], ctx: Context,
            globals_: dict[str, int | float], now: float, into: Any, origin: str,
            owner: object | None) -> None:
        """Run a new sequence, ``make(its context, its output round)``, until it ends or
        has to wait (then keep it).  Its faults propagate (TaskError, EvalError), as an
        action's did before it could suspend."""
        own = Context(ctx.facts, globals_, ctx.clock)
        own.task = ctx.task
        out = new_out(now, True)
        gen = make(own, out)
        seq = Suspended(gen, own, out, globals_, origin, owner, Block(""))
        try:
            blk = next(gen)
        except StopIteration:
            hand_on(out, into)
            return
        except BaseException:
            hand_on(out, into)
            raise
        hand_on(out, into)
        if len(self.suspended) >= MAX_SUSPENDED:
            gen.close()
            from teleor.runtime.actions import _error
            raise _error("too-many-suspended",
                         f"{blk.what}: {MAX_SUSPENDED} action sequences are suspended "
                         "already; this one cannot wait too")
        seq.block = blk
        self.suspended.append(seq)
        self._wake(seq, into)

    @staticmethod
    def _wake(seq: Suspended, into: Any) -> None:
        d = seq.block.deadline
        if d is not None and (into.wakeup is None or d < into.wakeup):
            into.wakeup = d

    # -- resuming
    def resume(self, owner: object, facts: Mapping[Any, Any], globals_: Mapping[str, int | float],
               now: float, into: Any) -> None:
        """Resume, against this round's beliefs, the sequences ``owner`` started and (once
        per round, by the first task to step) those no task owns; what they do goes into
        ``into``.  A task stepped twice in one round (the agent's same-update re-entry)
        gets the first step's resumed output again rather than resuming twice.  A fault of
        an owned sequence is raised (it fails the task, as a fault in its ``++`` does);
        one of an unowned sequence is a note."""
        key = (now, facts)          # (the facts themselves: an id could be reused)
        if self._round_key is None or self._round_key[0] != now \
                or self._round_key[1] is not facts:
            self._round_key = key
            self._done = {}
            unowned = True
        else:
            unowned = False
        got = self._done.get(id(owner))
        if got is None:
            if not self.suspended:
                return
            from teleor.runtime.evaluator import Round
            got = Round([], [], [])
            for seq in list(self.suspended):
                if seq.owner is owner or (unowned and seq.owner is None):
                    self._step(seq, facts, globals_, now, got, raise_=seq.owner is not None)
            self._done[id(owner)] = got
        add_updates(into.remember, into.forget, got.remember, got.forget)
        for name in FIELDS:
            if name not in ("remember", "forget"):
                getattr(into, name).extend(getattr(got, name))
        into.globals.update(got.globals)
        if got.wakeup is not None and (into.wakeup is None or got.wakeup < into.wakeup):
            into.wakeup = got.wakeup

    def resume_all(self, facts: Mapping[Any, Any], globals_: Mapping[str, int | float],
                   now: float, into: Any) -> None:
        """Resume every suspended sequence (a message has come): faults become notes."""
        for seq in list(self.suspended):
            self._step(seq, facts, globals_, now, into, raise_=False)

    def _step(self, seq: Suspended, facts: Mapping[Any, Any],
              globals_: Mapping[str, int | float], now: float, into: Any,
              raise_: bool = True) -> None:
        from teleor.runtime.evaluator import TaskError
        if seq not in self.suspended:
            return
        seq.ctx.facts = facts
        seq.ctx.trail.clear()
        seq.ctx.depth = 0
        seq.globals_.clear()
        seq.globals_.update(globals_)
        seq.out.now = now
        seq.out.slices += 1
        try:
            blk = seq.gen.send(None)
        except StopIteration:
            self.suspended.remove(seq)
            hand_on(seq.out, into)
            return
        except (TaskError, EvalError, RecursionError) as err:
            self.suspended.remove(seq)
            hand_on(seq.out, into)
            if isinstance(err, RecursionError):
                err = TaskError("eval-error", "inference nested too deeply")
            if raise_ and seq.owner is not None:
                raise err
            code = getattr(err, "code", "eval-error")
            self.notes.append(f"{seq.origin}, resumed after {seq.block.what}, failed: "
                              f"[{code}] {getattr(err, 'message', err)}")
            return
        hand_on(seq.out, into)
        seq.block = blk
        self._wake(seq, into)

    def drop(self, owner: object) -> list[str]:
        """Forget the sequences ``owner`` started (its task ended); what they waited for."""
        gone = [s for s in self.suspended if s.owner is owner]
        for s in gone:
            self.suspended.remove(s)
            s.gen.close()
        return [f"{s.origin}: dropped while suspended on {s.block.what}" for s in gone]

    def take_notes(self) -> list[str]:
        notes, self.notes = self.notes, []
        return notes

    def deadline(self) -> float | None:
        """The earliest deadline a suspended sequence waits for."""
        ds = [s.block.deadline for s in self.suspended if s.block.deadline is not None]
        return min(ds) if ds else None

    def describe(self) -> list[str]:
        return [f"{s.origin}: waiting on {s.block.what}" for s in self.suspended]


_RECEIVES: "weakref.WeakKeyDictionary[Any, bool]" = weakref.WeakKeyDictionary()


def receives(program: Any) -> bool:
    """Does the program take messages with ``receive`` / ``Msg from Addr`` anywhere?"""
    from teleor.lang import ast as A
    got = _RECEIVES.get(program)
    if got is None:
        def walk(node: Any) -> bool:
            if isinstance(node, A.ReceiveOne) or (isinstance(node, A.Case)
                                                  and node.kind == "receive"):
                return True
            if isinstance(node, (list, tuple)):
                return any(walk(x) for x in node)
            fields: dict[str, Any] = getattr(node, "__dataclass_fields__", None) or {}
            return any(walk(getattr(node, f)) for f in fields if f != "span")
        got = walk(program.ast.items)
        _RECEIVES[program] = got
    return got


def queue_message(program: Any, threads: ActionThreads, snap: Any, now: float, msg: Term,
                  sender: Term, out: Any) -> bool:
    """A message no ``handle_message`` rule accepted, in a program that receives
    messages: it joins the mailbox (oldest first) and the suspended sequences are resumed
    at once (a ``receive`` waiting for it takes it); their output is the hook ``receive``
    of ``out`` (an AgentRound), a note says the message waits if none took it.  False
    (nothing done) for a program with no ``receive``."""
    if not receives(program):
        return False
    from teleor.runtime.evaluator import Round
    dropped = post(threads, msg, sender)
    if dropped is not None:
        out.notes.append(dropped)
    r = Round([], [], [])
    threads.resume_all(snap, snap.globals, now, r)
    if any(getattr(r, f) for f in FIELDS) or r.globals:
        out.hooks.append(("receive", r))
    if any(m is msg for m, _ in threads.mailbox):
        out.notes.append(f"message {term_text(msg)} from {term_text(sender)} waits for a "
                         f"receive ({len(threads.mailbox)} waiting)")
    out.notes.extend(threads.take_notes())
    return True


def post(threads: ActionThreads, msg: Term, sender: Term) -> str | None:
    """Queue a message for ``receive``; a note if the oldest had to be dropped."""
    threads.mailbox.append((msg, sender))
    if len(threads.mailbox) > MAX_MAILBOX:
        old, frm = threads.mailbox.pop(0)
        return (f"message {term_text(old)} from {term_text(frm)} dropped: {MAX_MAILBOX} "
                "messages were waiting for a receive")
    return None


def complete(gen: Seq) -> Any:
    """Run an action that may not suspend (no agent resumes it): its result, or a
    ``would-block`` error naming what it would wait for."""
    try:
        blk = next(gen)
    except StopIteration as stop:
        return stop.value
    gen.close()
    from teleor.runtime.actions import _error
    raise _error("would-block", f"{blk.what}: it would have to wait, and no agent runs "
                 "this action sequence between rounds (run it in an agent: a task's `++`, "
                 "or a message handler)")
