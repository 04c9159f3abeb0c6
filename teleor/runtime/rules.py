"""TeleoR procedures and QuLog action rules compiled for evaluation, once, at load time.

A TeleoR rule's right-hand side is one of three forms, each a class of its own:
:class:`ActionsRhs` (a tuple of actions, or a procedure call), :class:`TimedRhs` (a timed
sequence) and :class:`WaitRhs` (``A wait T repeat N``).  Code that treats the forms
differently matches on :data:`Rhs` and ends with ``assert_never``, so mypy names every such
site when a form is added.  Templates are the logic engine's (:mod:`teleor.logic.compile`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Union, assert_never

from teleor.lang import ast as A
from teleor.model.keys import head_args, key_of
from teleor.logic.builtins import LIST_RELATIONS, EvalError
from teleor.logic.compile import (ArgsFn, Context, Database, Goal, Scope, SEval, SFun,
                                  args_matcher, build)
from teleor.logic.terms import Struct, Term, deref, term_text
from teleor.runtime.controls import action_key
from teleor.runtime.rounds import EPS, Firing

Key = tuple[str, int]


@dataclass(frozen=True, slots=True)
class Inhib:
    """A compiled ``while`` / ``until`` / ``commit_while`` part."""
    cond: Goal | None
    min_time: Any | None  # template of a number


@dataclass(frozen=True, slots=True)
class ActionsRhs:
    """``~> ()``, one action or procedure call, or a tuple of robot actions."""
    actions: tuple[Any, ...]   # templates


@dataclass(frozen=True, slots=True)
class TimedStep:
    actions: tuple[Any, ...]   # templates
    time: Any | None           # template of a number; None: the untimed last step


@dataclass(frozen=True, slots=True)
class TimedRhs:
    """``A1 for T1; A2 for T2; ...``: the steps in order."""
    steps: tuple[TimedStep, ...]

    def element_at(self, started: float, frame: list[Any], ctx: Context, now: float
                   ) -> tuple[int, float | None, tuple[int, int]]:
        """The sequence fired at ``started``, at ``now``: the element that runs, when the
        next one starts (None: never of its own accord), and (cycle, element).  It cycles,
        unless its last step is untimed (then it stays there)."""
        times = [None if s.time is None else number(s.time, frame, ctx, "a step time")
                 for s in self.steps]
        elapsed = now - started
        cycle = sum(t for t in times if t is not None)
        untimed_last = times[-1] is None
        n = 0
        if not untimed_last and cycle > 0:
            n = int((elapsed + EPS) // cycle)
            elapsed -= n * cycle
            base = started + n * cycle
        else:
            base = started
        acc = 0.0
        for i, t in enumerate(times):
            if t is None or elapsed + EPS < acc + t:
                return i, (None if t is None else base + acc + t), (n, i)
            acc += t
        i = len(times) - 1
        return i, None, (n, i)


@dataclass(frozen=True, slots=True)
class WaitRhs:
    """``A wait T repeat N``."""
    actions: tuple[Any, ...]   # templates
    wait: Any                  # template of a number of seconds
    repeat: Any                # template of a count

    def due(self, f: Firing, new: bool, actions: list[Term], ctx: Context, now: float,
            discrete: frozenset[Key], wakeups: list[float]) -> tuple[list[Term], list[Term]]:
        """What to send again now, and the error belief when due (the next deadline goes
        into ``wakeups``).  A new firing sends A as any firing does (its discrete actions
        done, its durative ones started); at T, 2T, ... NT after it the whole of A is sent
        again (discrete actions done, durative ones re-done); at (N+1)T the error belief
        ``error(A, wait(T, repeat(N)))`` is added."""
        t = number(self.wait, f.frame, ctx, "a wait time")
        n = int(number(self.repeat, f.frame, ctx, "a repeat count"))
        sends: list[Term] = []
        remember: list[Term] = []
        if new:
            f.sends = 1
            sends = [a for a in actions if action_key(a) in discrete]
        else:
            while f.sends <= n and now + EPS >= f.started + f.sends * t:
                f.sends += 1
                sends = list(actions)
        if f.sends > n and not f.error_added and now + EPS >= f.started + (n + 1) * t:
            f.error_added = True
            act = actions[0] if len(actions) == 1 else Struct("()", tuple(actions))
            secs: int | float = int(t) if float(t).is_integer() else t
            wait_term = Struct("wait", (secs, Struct("repeat", (n,))))
            remember.append(Struct("error", (act, wait_term)))
        if not f.error_added:
            wakeups.append(f.started + f.sends * t)
        return sends, remember


Rhs = Union[ActionsRhs, TimedRhs, WaitRhs]


def number(tmpl: Any, frame: list[Any], ctx: Context, what: str) -> float:
    """The number a template builds to in (a copy of) ``frame``: a time or a count."""
    v = deref(build(tmpl, list(frame), ctx))
    if type(v) not in (int, float):
        raise EvalError(f"{what} must be a number of seconds, not `{term_text(v)}`")
    return float(v)  # type: ignore[arg-type]


def rhs_templates(rhs: Rhs) -> tuple[Any, ...]:
    """Every action template of a right-hand side, in order."""
    match rhs:
        case ActionsRhs(actions) | WaitRhs(actions, _, _):
            return actions
        case TimedRhs(steps):
            return tuple(a for s in steps for a in s.actions)
        case _:
            assert_never(rhs)


@dataclass(slots=True)
class RuleC:
    index: int
    nvars: int
    match: ArgsFn | None          # None: the head has no arguments
    guard: Goal
    rhs: Rhs
    aux: tuple[A.Action, ...]
    while_: Inhib | None
    until: Inhib | None
    commit: Inhib | None
    theta_slots: tuple[int, ...]  # the slots of the variables of the rule's instance
    scope: Scope
    span: Any
    computed: tuple[Any, ...] = ()  # action templates with function calls
    keep: tuple[int, ...] = ()    # the slots of the instance and of the head's variables
    needs: Key | None = None      # the guard starts with a query of this dynamic relation:
    # with no facts of it, the rule cannot fire (and nothing is evaluated to find that out)
    builds: bool = True           # that first query's arguments compute something (a
    # function call): an empty, present table is then asked as usual (it may raise)
    shared: bool = False          # its guard is pure, so the tasks of one update may share
    # its answers (teleor/runtime/shared.py); set by the Program
    source: A.TRRule | None = None  # the rule as read, for traces (its text and line)
    dialect: str = "paper"        # the spelling its text is printed in (the program's)
    _text: str | None = None      # that text, printed on first use

    def text(self) -> str:
        """The rule on one line, in its program's spelling (printed once, on first use:
        traces show it where a firing is new)."""
        if self._text is None:
            if self.source is None:
                self._text = ""
            else:
                from teleor.lang.printer import Printer
                self._text = " ".join(Printer(self.dialect).tr_rule(self.source).split())
        return self._text

    @property
    def line(self) -> int | None:
        """The rule's first line in its file, counted from 1 (None: not known)."""
        return None if self.source is None else self.source.span.line + 1

    @property
    def is_goal(self) -> bool:
        """Is this rule a goal rule, ``Goal ~> ()`` (no robot action, no call)?"""
        return isinstance(self.rhs, ActionsRhs) and not self.rhs.actions

    @property
    def timed(self) -> bool:
        """Can this rule's firing change of its own accord (a min time, a timed sequence,
        a wait/repeat)?"""
        return not isinstance(self.rhs, ActionsRhs) or any(
            inh is not None and inh.min_time is not None
            for inh in (self.while_, self.until, self.commit))


@dataclass(slots=True)
class ProcC:
    key: Key
    rules: list[RuleC]
    while_timer: bool = field(default=False)
    # some rule's `while ... min T`: every firing of the procedure may be inhibited by it
    steady_reads: frozenset[Key] | None = None
    # what its rules can read, when step 7 may keep its firing whole (no `while ... min`
    # timer, not task-atomic, not reading "anything"); set by the Program
    pure: bool = False
    # its rules are shared (RuleC.shared): their answers are a function of the beliefs and
    # globals alone; set by the Program


@dataclass(frozen=True, slots=True)
class ActRuleC:
    """A QuLog action rule ``Head :: Guard ~> Actions``, compiled once."""
    match: ArgsFn
    guard: Goal | None
    scope: Scope
    actions: tuple[A.Action, ...]
    outputs: tuple[Any, ...]  # the head's arguments again, read back after the actions
    # (the values of its `?` arguments; a `_` there is a slot of its own)


def _vars_in(node: Any, out: set[str]) -> None:
    out.update(v.name for v in A.variables(node) if v.name != "_")


def _computes(tmpl: Any) -> bool:
    """Does an action template evaluate something when built (a function call,
    arithmetic, a global)?"""
    stack = [tmpl]
    while stack:
        t = stack.pop()
        if type(t) is SEval:
            return True
        if type(t) is SFun:
            stack.extend(t.args)
    return False


# the one ``(name, arity)`` of a head, and its arguments: the semantic model's
head_key = key_of


def _first_query(db: Database, guard: A.Cond, head: tuple[Any, ...]
                 ) -> tuple[Key | None, bool]:
    """The dynamic relation (percept or belief) the guard's first conjunct queries, when its
    head matcher evaluates nothing; and whether that query's arguments compute something."""
    if any(_computes(t) for t in head):
        return None, True
    first = guard
    while isinstance(first, A.Conj) and first.items:
        first = first.items[0]
    if isinstance(first, A.Atom) and first.name not in ("true", "false"):
        call: tuple[str, tuple[A.Expr, ...]] = (first.name, ())
    elif isinstance(first, A.Call):
        call = (first.name, first.args)
    else:
        return None, True
    key = (call[0], len(call[1]))
    # the engine asks the facts of a declared dynamic relation that it neither defines
    # nor has as a global, a built-in or a meta-call (Database._call)
    if key not in db.dynamic or key in db.preds or key in db.global_keys \
            or key in LIST_RELATIONS or key[0] in ("call", "not", "once", "type"):
        return None, True
    scratch = Scope()
    return key, any(_computes(db.term(a, scratch)) for a in call[1])


def _compile_rhs(db: Database, rhs: A.RHS, scope: Scope) -> Rhs:
    match rhs:
        case A.Actions():
            return ActionsRhs(tuple(db.term(a, scope) for a in rhs.items))
        case A.TimedSeq():
            return TimedRhs(tuple(
                TimedStep(tuple(db.term(a, scope) for a in s.actions),
                          db.term(s.time, scope) if s.time is not None else None)
                for s in rhs.steps))
        case A.WaitRepeat():
            return WaitRhs(tuple(db.term(a, scope) for a in rhs.actions),
                           db.term(rhs.wait, scope), db.term(rhs.repeat, scope))
        case _:
            assert_never(rhs)


def compile_procedure(db: Database, p: A.Procedure, dialect: str = "paper") -> ProcC:
    """``p`` compiled; ``dialect`` is the spelling its rules' texts are printed in."""
    hargs = head_args(p.head)
    rules = []
    for i, r in enumerate(p.rules):
        scope = Scope()
        head = tuple(db.term(a, scope) for a in hargs)
        guard = db.goal(r.guard, scope)

        def inhib(x: A.Inhibit | None) -> Inhib | None:
            if x is None:
                return None
            return Inhib(db.goal(x.cond, scope) if x.cond is not None else None,
                         db.term(x.min_time, scope) if x.min_time is not None else None)
        while_, until, commit = inhib(r.while_), inhib(r.until), inhib(r.commit_while)
        rhs = _compile_rhs(db, r.rhs, scope)
        # the instance: the guard's variables that occur in the action, the ++ part and
        # the while/until (or_while/commit_while) conditions, and the values of the
        # function calls the action evaluates
        names: set[str] = set()
        _vars_in((r.rhs, r.aux), names)
        for inh_ast in (r.while_, r.until, r.commit_while):
            if inh_ast is not None:
                _vars_in((inh_ast.cond, inh_ast.min_time), names)
        for n in names:
            scope.slot(n)
        theta = tuple(sorted(scope.slots[n] for n in names))
        head_names: set[str] = set()
        _vars_in(tuple(hargs), head_names)
        keep = tuple(sorted(set(theta) | {scope.slots[n] for n in head_names
                                          if n in scope.slots}))
        computed = tuple(a for a in rhs_templates(rhs) if _computes(a))
        needs, builds = _first_query(db, r.guard, head)
        rules.append(RuleC(i, 0, args_matcher(head) if head else None, guard, rhs, tuple(r.aux), while_, until,
                           commit, theta, scope, r.span, computed, keep, needs, builds,
                           source=r, dialect=dialect))
    for rc in rules:
        rc.nvars = rc.scope.size
    return ProcC(head_key(p.head), rules,
                 any(r.while_ is not None and r.while_.min_time is not None for r in rules))


def compile_action_rule(db: Database, r: A.ActRule) -> ActRuleC:
    scope = Scope()
    head = tuple(db.term(a, scope) for a in head_args(r.head))
    guard = db.goal(r.guard, scope) if r.guard is not None else None
    outputs = tuple(db.term(a, scope) for a in head_args(r.head))
    return ActRuleC(args_matcher(head), guard, scope, tuple(r.actions), outputs)
