"""Whole rounds shared by the tasks of one update that are in the same state.

A task's round is a function of its state -- its call, its stack (each entry's call and
firing: rule, bindings, instance, computed values, start time, and the fields a round
changes: sends, error added, ``++`` done, timed step), its running robot actions, its
step-7 switch and resource arguments -- and of what every task of the update shares: the
snapshot, the globals, the time, the change set; and of the one answer the arbiter gives
it (go on into its atomic call, or wait) for the resources it asks for.  Tasks running the
same call often are in the same state: all but one of those contending for the same
resources wait at the same atomic call, round after round.

So the agent keeps, per update, the rounds its tasks computed in full (:class:`Twins`):
the state before the round (:class:`Before`), the resources asked for, and per arbiter
answer the state after and the round (:class:`After`).  A later task whose state is the
same (terms compared types included, :func:`teleor.runtime.shared.same_terms`) asks the
arbiter for those resources; if its answer is one already seen (or no resources were
asked: the answer is not used), it takes that round over -- its own copies of the new
firings, its own continued firings updated as the round updated them -- exactly what its
own evaluation would give.  If the answer is new, it is evaluated, with that answer.  A
task still in the state such a round left it in (:func:`lineage`) is known to be in the
state of every other task of that lineage, without comparing them, next update.

Only plain rounds are shared: in full (not step 7's whole-stack keep), of procedures whose
rules are all pure (:func:`teleor.runtime.shared.pure`: nothing of the clock, random
numbers or a call through a term, so the round is a function of the state and the
update), without a fault, no ``++`` part on the stack (it runs actions of its own), no
suspended action sequence in the agent, nothing remembered, forgotten, sent, written or
started.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from teleor.logic.terms import Term
from teleor.runtime.rounds import Entry, Firing, Round
from teleor.runtime.shared import same_terms

if TYPE_CHECKING:
    from teleor.runtime.evaluator import Evaluator

MAX_STATES = 8
"""Distinct states remembered per task call and update."""

Marks = tuple[int, bool, bool, "tuple[int, int] | None"]


def marks(f: Firing) -> Marks:
    """The fields of a firing that a round changes in place."""
    return (f.sends, f.error_added, f.aux_done, f.step)


class Before:
    """A task's state before its round (stacks and action lists are replaced by a round,
    never changed in place; of a firing only :func:`marks` change, so they are copied)."""

    __slots__ = ("kind", "root", "stack", "marks", "last", "step7", "resource_args")

    def __init__(self, ev: "Evaluator") -> None:
        self.kind = type(ev)
        self.root = ev.root
        self.stack = ev.stack
        self.marks = [marks(e.firing) for e in ev.stack]
        self.last = ev.last_actions
        self.step7 = ev.step7
        self.resource_args = ev.resource_args

    def same(self, ev: "Evaluator") -> bool:
        """Is ``ev``'s state this one?"""
        stack = ev.stack
        if len(stack) != len(self.stack) or ev.step7 != self.step7 or type(ev) is not self.kind \
                or not same_terms(ev.last_actions, self.last) \
                or not same_terms((ev.root,), (self.root,)) \
                or (ev.resource_args is not self.resource_args
                    and ev.resource_args != self.resource_args):
            return False
        for depth, (e, mine, m) in enumerate(zip(stack, self.stack, self.marks)):
            f, g = e.firing, mine.firing
            if e.proc is not mine.proc or f.rule != g.rule or f.started != g.started \
                    or marks(f) != m or not same_terms(f.theta, g.theta) \
                    or not same_terms(f.values, g.values) \
                    or not same_terms(f.frame, g.frame):
                return False
            if depth and e.call is not mine.call and not same_terms((e.call,), (mine.call,)):
                return False
        return True


class After:
    """What a plain round left: the new stack (per entry: call, procedure, new or
    continued, the new firing's fields, the marks), the running actions, the round."""

    __slots__ = ("entries", "last", "round", "steady", "skipped", "evaluated")

    def __init__(self, ev: "Evaluator", r: Round, skipped: int, evaluated: int) -> None:
        self.entries = [(e.call, e.proc, e.new, (e.firing.rule, e.firing.frame, e.firing.theta,
                                                 e.firing.started, e.firing.values)
                         if e.new else None, marks(e.firing)) for e in r.stack]
        self.last = ev.last_actions
        self.round = r
        self.steady = ev.steady is not None
        self.skipped = skipped
        self.evaluated = evaluated

    def adopt(self, ev: "Evaluator", facts: Any) -> Round:
        """Give ``ev`` (in the state before this round) the state after it, and its round."""
        old = ev.stack
        stack = []
        for depth, (call, proc, new, fields, m) in enumerate(self.entries):
            if fields is not None:
                rule, frame, theta, started, values = fields
                f = Firing(rule, list(frame), theta, started, *m, values=values)
            else:
                f = old[depth].firing
                f.sends, f.error_added, f.aux_done, f.step = m
            stack.append(Entry(ev.root if depth == 0 else call, proc, f, new))
        r = self.round
        out = Round(list(r.actions), list(r.controls), stack, wakeup=r.wakeup,
                    waiting=r.waiting, running=list(r.running))
        ev.settle(facts, stack, list(self.last), out.actions, self.steady)
        ev.skipped += self.skipped
        ev.evaluated += self.evaluated
        ev.lineage = (self, ev.stack, ev.last_actions)
        return out


class State:
    """One state of a call this update: the resources it asks the arbiter for (None: it
    needs no atomic call), and the rounds seen per answer."""

    __slots__ = ("before", "wants", "after")

    def __init__(self, before: Before, wants: frozenset[Term] | None) -> None:
        self.before = before
        self.wants = wants
        self.after: dict[bool, After] = {}


def plain(ev: "Evaluator", r: Round) -> bool:
    """May a round be taken over by a task in the same state?"""
    return ev.pure_round and r.error is None \
        and not (r.remember or r.forget or r.messages or r.globals or r.tasks or r.output) \
        and not ev.threads.suspended \
        and not any(e.proc.rules[e.firing.rule].aux for e in r.stack)


def lineage(ev: "Evaluator") -> After | None:
    """The shared round whose state after it ``ev`` is still in: the one it took over or
    gave, while its stack and running actions are the very lists that round left (every
    round replaces them; a firing's marks change only in a round)."""
    line = ev.lineage
    if line is None:
        return None
    after, stack, last = line
    return after if ev.stack is stack and ev.last_actions is last else None


class Twins:
    """One update's full rounds, by task call (valid for that update only); and, by the
    shared round of the last updates whose state after it they are in (:func:`lineage`),
    the states of tasks known to be equal without comparing them."""

    __slots__ = ("states", "lines", "shared")

    def __init__(self) -> None:
        self.states: dict[Term, list[State]] = {}
        self.lines: dict[After, State] = {}
        self.shared = 0     # rounds taken over

    def find(self, ev: "Evaluator", line: After | None) -> State | None:
        """The state of this update that is ``ev``'s (``line``: its :func:`lineage`)."""
        if line is not None:
            s = self.lines.get(line)
            if s is not None:
                return s
        for s in self.states.get(ev.root, ()):
            if s.before.same(ev):
                return s
        return None

    def add(self, ev: "Evaluator", before: Before, line: After | None,
            wants: frozenset[Term] | None, answer: bool, r: Round, skipped: int,
            evaluated: int, state: State | None = None) -> None:
        """Remember a plain full round of ``ev`` (from ``before``, whose lineage was
        ``line``; asked ``wants``, given ``answer``), in ``state`` if it is a known
        state's."""
        if not plain(ev, r):
            return
        if state is None:
            states = self.states.setdefault(ev.root, [])
            if len(states) >= MAX_STATES:
                return
            state = State(before, wants)
            states.append(state)
            if line is not None:
                self.lines[line] = state
        after = state.after[answer if wants is not None else True] = After(
            ev, r, skipped, evaluated)
        ev.lineage = (after, ev.stack, ev.last_actions)
