"""One task's evaluation: the paper's section-2 cycle over the FrdRules stack.

A task runs a root procedure call.  Each round (a BeliefStore update or a timer expiry)
re-evaluates the fired rules from the root call downward: a call whose rule fires again
with the same bindings is *continued* (nothing is re-sent, its ``++`` actions do not run
again); the first call that fires a different rule, or the same rule with different
bindings, gets a *new firing*, and the stack above it is discarded and rebuilt down to a
rule with robot actions.  The new action tuple is compared with the last to give controls.

The definition is docs/semantics.md.  A firing's *instance* is the values of the guard
variables occurring in its action, ``++`` part and while/until conditions, and of the
function calls its action evaluates.  Inhibitions: a rule fired with instance theta
continues, at its own position and before its guard is solved afresh, while ``while W``
holds with theta (rules before it still win); ahead of every rule while ``commit_while C``
holds with theta; ``until U`` is ``commit_while (G & not U)``; ``min T`` / ``min_time T``
add "or less than T seconds since it first fired".  Timed sequences step with the time
since the firing started (cycling, or staying on an untimed last step), each element's
discrete actions done when it starts; ``A wait T repeat N`` re-sends A every T seconds, N
times (``do`` / ``redo``), and then adds the belief ``error(A, wait(T, repeat(N)))``.
``++`` actions run once per firing, when the robot actions it determines are executed.

Step 7: at load time :class:`Program` finds, for each procedure, the BeliefStore
predicates its rules can read (through relation and function definitions); given an
update's change set, a call that reads none of it and has no live timer keeps its firing
without its guards being asked.  The multi-task agent drives several of these evaluators.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Mapping, Sequence

from teleor.lang import ast as A
from teleor.logic.builtins import EvalError
from teleor.logic.compile import (ArgsFn, Context, Database, Goal, Scope, SEval, SFun,
                                  args_matcher, build)
from teleor.logic.terms import Atom, Struct, Term, Var, deref, is_ground, list_items, resolve, \
    term_text, undo
from teleor.runtime import actions as qulog_actions
from teleor.runtime.controls import Control, action_key, compute_controls
from teleor.runtime.sequences import ActionThreads, complete

MAX_CALL_DEPTH = 100
"""The paper's MaxDp: more nested procedure calls than this is a call-depth-reached error."""

EPS = 1e-9
"""Seconds: a deadline (a min time, a timed-sequence step, a wait) computed as a sum of floats
may land an ulp either side of the timer round it causes; within EPS it has passed."""


class TaskError(Exception):
    """A task's evaluation failed: ``no-fireable-rule``, ``call-depth-reached`` or a
    runtime fault in a guard or action (``eval-error``), naming the call."""

    def __init__(self, code: str, message: str, call: Term | None = None) -> None:
        super().__init__(message)
        self.code = code
        self.message = message
        self.call = call


# ---------------------------------------------------------------- compiled procedures
@dataclass
class Inhib:
    cond: Goal | None
    min_time: Any | None  # template of a number


@dataclass
class RuleC:
    index: int
    nvars: int
    match: ArgsFn
    guard: Goal
    kind: str                     # "actions", "timed", "wait"
    actions: list[Any]            # templates (kind "actions" and "wait")
    steps: list[tuple[list[Any], Any | None]]  # kind "timed": (templates, time template)
    wait: Any | None
    repeat: Any | None
    aux: list[A.Action]
    while_: Inhib | None
    until: Inhib | None
    commit: Inhib | None
    theta_slots: tuple[int, ...]  # the slots of the variables of the rule's instance
    scope: Scope
    span: Any
    computed: list[Any] = field(default_factory=list)  # action templates with function calls
    keep: tuple[int, ...] = ()    # the slots of the instance and of the head's variables

    @property
    def is_goal(self) -> bool:
        """Is this rule a goal rule, ``Goal ~> ()`` (no robot action, no call)?"""
        return self.kind == "actions" and not self.actions


@dataclass
class ProcC:
    key: tuple[str, int]
    rules: list[RuleC]


@dataclass
class Firing:
    """One rule firing of one call: the rule, its bindings, when it first fired."""
    rule: int
    frame: list[Any]
    theta: tuple[Any, ...]
    started: float
    sends: int = 0
    error_added: bool = False
    aux_done: bool = False              # its ++ actions have run (once, with its actions)
    step: tuple[int, int] | None = None  # a timed sequence's (cycle, element) last sent
    values: tuple[Term, ...] = ()       # the built actions of the rule's ``computed``
    # templates (function calls, arithmetic) when it fired: part of the instance, so a
    # continued firing keeps them

    def same(self, other: "Firing") -> bool:
        return self.rule == other.rule and self.theta == other.theta


@dataclass
class Entry:
    call: Term
    proc: ProcC
    firing: Firing
    new: bool


@dataclass
class Round:
    """What one evaluation round produced."""
    actions: list[Term]
    controls: list[Control]
    stack: list[Entry]
    remember: list[Term] = field(default_factory=list)
    forget: list[Term] = field(default_factory=list)
    messages: list[tuple[Term, Term]] = field(default_factory=list)
    globals: dict[str, int | float] = field(default_factory=dict)
    wakeup: float | None = None
    error: TaskError | None = None
    waiting: frozenset[Term] | None = None  # the resources the task waits for, if it waits
    tasks: list[tuple[str, Term | None, Term | None]] = field(default_factory=list)
    output: list[str] = field(default_factory=list)   # text written by write_list etc.
    # ("start", Call, Name or None) and ("kill", None, Name): for the multi-task agent
    running: list[Term] = field(default_factory=list)
    # the robot actions running for the task after the round: its durative actions, and
    # the discrete actions done in it (what the safety monitor checks against the holds)


def _has_meta_call(node: Any) -> bool:
    """Does a condition (or the guards and inhibitions of TeleoR rules, or a tuple of
    either) use a variable as a condition, so that it may read anything?"""
    conds: list[Any] = []
    stack = [node]
    while stack:
        x = stack.pop()
        if isinstance(x, (tuple, list)):
            stack.extend(x)
        elif isinstance(x, A.TRRule):
            conds.append(x.guard)
            conds += [inh.cond for inh in (x.while_, x.until, x.commit_while)
                      if inh is not None and inh.cond is not None]
        elif x is not None:
            conds.append(x)
    if any(isinstance(a, A.Var) for c in conds for a in A.condition_atoms(c)):
        return True
    # a call through a term (`R(X)`, `f(X)(Y)`, `call(C)` of a variable) may read anything
    stack = list(conds)
    while stack:
        x = stack.pop()
        if isinstance(x, A.Apply) or (isinstance(x, A.Call) and x.name == "call"
                                      and x.args and isinstance(x.args[0], A.Var)):
            return True
        if isinstance(x, (tuple, list)):
            stack.extend(x)
        elif hasattr(x, "__dataclass_fields__"):
            stack.extend(getattr(x, f) for f in x.__dataclass_fields__ if f != "span")
    return False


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


class Program:
    """A program's TeleoR procedures compiled for evaluation (relations via the engine)."""

    def __init__(self, prog: A.Program) -> None:
        self.ast = prog
        self.db = Database.load(prog)
        self.procs: dict[tuple[str, int], ProcC] = {}
        self.discrete: set[tuple[str, int]] = set()
        self.durative: set[tuple[str, int]] = set()
        self.act_rules: dict[tuple[str, int], list[A.ActRule]] = {}
        for it in prog.items:
            if isinstance(it, A.Decl) and it.params is not None:
                key = (it.name, len(it.params))
                if it.kind == "discrete":
                    self.discrete.add(key)
                elif it.kind == "durative":
                    self.durative.add(key)
            elif isinstance(it, A.ActRule):
                h = it.head
                key = (h.name, len(h.args)) if isinstance(h, A.Call) else (h.name, 0)
                self.act_rules.setdefault(key, []).append(it)
        for it in prog.items:
            if isinstance(it, A.Procedure):
                self._compile_proc(it)
        self.reads: dict[tuple[str, int], frozenset[tuple[str, int]] | None] = {}
        self._dependencies(prog)
        self._resources(prog)

    # -- multi-tasking: atomic procedures and their resource parameters
    def _resources(self, prog: A.Program) -> None:
        """``atomic[key]``: the argument positions of a task_atomic procedure that are
        resources; ``action_resources[key]``: those of a robot action (its identity with its
        name, and what the safety monitor checks).  "Is a resource" is the checker's one
        definition (:func:`teleor.check.resources.resource_positions`: the parameter's type
        lies inside the resource types).  With task_atomic procedures but no resource type,
        the whole agent is one implicit resource."""
        from teleor.check.resources import resource_positions
        from teleor.check.types import Types
        types = Types.of(prog)
        positions = resource_positions(prog, types)
        self.resource_types = frozenset(types.resource_types)
        self.atomic: dict[tuple[str, int], tuple[int, ...]] = {}
        for it in prog.items:
            if isinstance(it, A.Decl) and it.kind == "tel_atomic" and it.params is not None:
                key = (it.name, len(it.params))
                self.atomic[key] = positions.get(key, ())
        self.action_resources: dict[tuple[str, int], tuple[int, ...]] = {
            k: positions[k] for k in self.discrete | self.durative if positions.get(k)}
        self.implicit_resource = bool(self.atomic) and not self.resource_types
        self.arbitrated = bool(self.atomic) or bool(self.resource_types)

    def resources_used(self, action: Term) -> frozenset[Term]:
        """The resources a robot action uses: its resource-typed arguments (the implicit
        agent resource ``all__``, TeleoR 1.0's name for it, for every robot action when there
        is no resource type)."""
        a = deref(action)
        if self.implicit_resource:
            return frozenset({Atom("all__")})
        if type(a) is not Struct:
            return frozenset()
        pos = self.action_resources.get((a.name, len(a.args)), ())
        return frozenset(resolve(a.args[i]) for i in pos)

    def resources_of(self, call: Term) -> frozenset[Term]:
        """The resources an atomic call needs: its resource-typed arguments."""
        c = deref(call)
        if self.implicit_resource:
            return frozenset({Atom("all__")})
        if not isinstance(c, Struct):
            return frozenset()
        pos = self.atomic.get((c.name, len(c.args)), ())
        return frozenset(resolve(c.args[i]) for i in pos)

    # -- step 7: what each procedure's rules can read
    def _dependencies(self, prog: A.Program) -> None:
        """For each procedure, the BeliefStore predicates (and ``$globals``) its rules can
        read, through relation and function definitions; ``None`` means "anything" (a
        variable used as a condition)."""
        defs: dict[tuple[str, int], list[Any]] = {}
        for it in prog.items:
            if isinstance(it, (A.RelRule, A.FunRule)):
                h = it.head
                key = (h.name, len(h.args)) if isinstance(h, A.Call) else (h.name, 0)
                defs.setdefault(key, []).append(it)
        memo: dict[tuple[str, int], frozenset[tuple[str, int]] | None] = {}

        def direct(node: Any) -> tuple[set[tuple[str, int]], set[tuple[str, int]]]:
            """(facts read, definitions used) of a subtree, not following definitions."""
            reads: set[tuple[str, int]] = set()
            uses: set[tuple[str, int]] = set()
            stack = [node]
            while stack:
                x = stack.pop()
                if isinstance(x, A.Call):
                    key = (x.name, len(x.args))
                    (uses if key in defs else reads).add(key)
                    if len(x.args) == 1:
                        reads.add(("$" + x.name, 0))   # `count(C)` may read a global
                    stack.extend(x.args)
                elif isinstance(x, A.Atom):
                    reads.add((x.name, 0))
                elif isinstance(x, A.GlobalRef):
                    reads.add(("$" + x.name, 0))
                elif isinstance(x, (tuple, list)):
                    stack.extend(x)
                elif hasattr(x, "__dataclass_fields__") and not isinstance(x, A.Var):
                    for f in x.__dataclass_fields__:
                        if f != "span":
                            stack.append(getattr(x, f))
            return reads, uses

        def closure(start: Any) -> frozenset[tuple[str, int]] | None:
            reads, uses = direct(start)
            meta = _has_meta_call(start)
            seen: set[tuple[str, int]] = set()
            todo = list(uses)
            while todo:
                k = todo.pop()
                if k in seen:
                    continue
                seen.add(k)
                for d in defs.get(k, ()):
                    r2, u2 = direct((d.commit, d.body) if isinstance(d, A.RelRule)
                                    else (d.guard, d.result, d.head))
                    if isinstance(d, A.RelRule):
                        r2 |= direct(d.head)[0] - {(d.head.name, len(d.head.args))
                                                     if isinstance(d.head, A.Call)
                                                     else (d.head.name, 0)}
                    meta = meta or _has_meta_call((getattr(d, "body", None),
                                                   getattr(d, "guard", None)))
                    reads |= r2
                    todo.extend(u2)
                reads.add(k)  # a defined relation may also have told/remembered facts
            return None if meta else frozenset(reads)

        for it in prog.items:
            if isinstance(it, A.Procedure):
                head_args = it.head.args if isinstance(it.head, A.Call) else ()
                key = (it.head.name, len(head_args))
                memo[key] = closure(tuple(it.rules))
        self.reads = memo

    def _compile_proc(self, p: A.Procedure) -> None:
        head_args = p.head.args if isinstance(p.head, A.Call) else ()
        key = (p.head.name, len(head_args))
        rules = []
        for i, r in enumerate(p.rules):
            scope = Scope()
            db = self.db
            head = tuple(db.term(a, scope) for a in head_args)
            guard = db.goal(r.guard, scope)

            def inhib(x: A.Inhibit | None) -> Inhib | None:
                if x is None:
                    return None
                return Inhib(db.goal(x.cond, scope) if x.cond is not None else None,
                             db.term(x.min_time, scope) if x.min_time is not None else None)
            while_, until, commit = inhib(r.while_), inhib(r.until), inhib(r.commit_while)
            steps: list[tuple[list[Any], Any | None]] = []
            actions: list[Any] = []
            wait = repeat = None
            if isinstance(r.rhs, A.Actions):
                kind = "actions"
                actions = [db.term(a, scope) for a in r.rhs.items]
            elif isinstance(r.rhs, A.TimedSeq):
                kind = "timed"
                steps = [([db.term(a, scope) for a in s.actions],
                          db.term(s.time, scope) if s.time is not None else None)
                         for s in r.rhs.steps]
            else:
                kind = "wait"
                actions = [db.term(a, scope) for a in r.rhs.actions]
                wait = db.term(r.rhs.wait, scope)
                repeat = db.term(r.rhs.repeat, scope)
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
            every = actions + [a for acts, _ in steps for a in acts]
            head_names: set[str] = set()
            _vars_in(tuple(head_args), head_names)
            keep = tuple(sorted(set(theta) | {scope.slots[n] for n in head_names
                                              if n in scope.slots}))
            rules.append(RuleC(i, 0, args_matcher(head), guard, kind, actions, steps, wait,
                               repeat, list(r.aux), while_, until, commit, theta, scope, r.span,
                               [a for a in every if _computes(a)], keep))
        for rc in rules:
            rc.nvars = rc.scope.size
        self.procs[key] = ProcC(key, rules)

    def is_procedure_call(self, t: Term) -> bool:
        t = deref(t)
        if type(t) is Struct:
            return (t.name, len(t.args)) in self.procs
        if type(t) is Atom:
            return (t.name, 0) in self.procs
        return False


# ---------------------------------------------------------------- one task
class Evaluator:
    """The evaluation of one task call; :meth:`step` runs one round."""

    def __init__(self, program: Program, call: Term,
                 resource_args: Mapping[tuple[str, int], tuple[int, ...]] | None = None,
                 step7: bool = True) -> None:
        self.program = program
        self.root = call
        self.stack: list[Entry] = []
        self.last_actions: list[Term] = []
        self.resource_args = dict(resource_args if resource_args is not None
                                  else program.action_resources)
        self.failed: TaskError | None = None
        self.step7 = step7
        self.skipped = 0     # calls kept by step 7 without evaluating their guards
        self.evaluated = 0   # calls whose guards were evaluated
        # its suspended action sequences and the `receive` mailbox (the agent's, shared)
        self.threads = ActionThreads()

    # -- rule testing
    def _ctx(self, facts: Mapping[Any, Any], globals_: Mapping[str, int | float]) -> Context:
        return Context(facts, globals_)

    def _holds(self, goal: Goal, frame: list[Any], ctx: Context) -> bool:
        work = list(frame)
        mark = len(ctx.trail)
        depth = ctx.depth
        for _ in goal(work, ctx):
            undo(ctx.trail, mark)
            ctx.depth = depth
            return True
        return False

    def _number(self, tmpl: Any, frame: list[Any], ctx: Context, what: str) -> float:
        v = deref(build(tmpl, list(frame), ctx))
        if type(v) not in (int, float):
            raise EvalError(f"{what} must be a number of seconds, not `{term_text(v)}`")
        return float(v)  # type: ignore[arg-type]

    def _try_rule(self, rule: RuleC, args: tuple[Term, ...], ctx: Context,
                  now: float) -> Firing | None:
        frame: list[Any] = [None] * rule.nvars
        trail = ctx.trail
        if not rule.match(args, frame, trail, ctx):
            undo(trail, 0)
            return None
        for _ in rule.guard(frame, ctx):
            snap = [resolve(v) if v is not None else None for v in frame]
            undo(trail, 0)
            ctx.depth = 0
            theta = tuple(snap[i] for i in rule.theta_slots)
            values: tuple[Term, ...] = ()
            if rule.computed:  # function values in the action are part of the instance
                values = tuple(resolve(build(t, list(snap), ctx)) for t in rule.computed)
                theta += values
            return Firing(rule.index, snap, theta, now, values=values)
        undo(trail, 0)
        return None

    @staticmethod
    def _instance_frame(rule: RuleC, prev: Firing) -> list[Any]:
        """The firing's bindings restricted to its instance (and the call's arguments): the
        guard's other variables (``_``, a variable used only in the guard) are free again, so
        "holds with the same instance" does not ask for their old values."""
        frame: list[Any] = [None] * len(prev.frame)
        for i in rule.keep:
            if i < len(frame):
                frame[i] = prev.frame[i]
        return frame

    def _inhib_holds(self, inh: Inhib, prev: Firing, ctx: Context, now: float,
                     rule: RuleC | None = None) -> bool:
        """Does a while/commit_while part keep ``prev`` going: its min time has not run out,
        or its condition holds with the firing's instance?"""
        if inh.min_time is not None:
            if now + EPS < prev.started + self._number(inh.min_time, prev.frame, ctx,
                                                       "a min time"):
                return True
        frame = prev.frame if rule is None else self._instance_frame(rule, prev)
        return inh.cond is not None and self._holds(inh.cond, frame, ctx)

    def _choose(self, proc: ProcC, call: Term, prev: Firing | None, ctx: Context,
                now: float) -> Firing:
        args = tuple(deref(call).args) if type(deref(call)) is Struct else ()  # type: ignore[union-attr]
        if prev is not None:
            pr = proc.rules[prev.rule]
            if pr.commit is not None and self._inhib_holds(pr.commit, prev, ctx, now, pr):
                return prev
            if pr.until is not None:
                # until U == commit_while (Guard & not U), with its min time
                u = pr.until
                if u.min_time is not None and now + EPS < prev.started + self._number(
                        u.min_time, prev.frame, ctx, "a min time"):
                    return prev
                # the guard and U with the firing's instance (not the guard's other
                # variables: `see(_, D) until U` goes on while some see(_, D) holds)
                frame = self._instance_frame(pr, prev)
                if self._holds(pr.guard, frame, ctx) and (
                        u.cond is None or not self._holds(u.cond, frame, ctx)):
                    return prev
        for rule in proc.rules:
            # while / or_while W: at the rule's own position, before its guard is solved
            # afresh, the old instance continues while its min time runs, or W or the guard
            # holds with the old instance (refman 6.4: "continued if either Guard or Or
            # remains true (with the same instantiation of variables)"); earlier rules still
            # win: they were tried first
            if prev is not None and rule.index == prev.rule and rule.while_ is not None \
                    and (self._inhib_holds(rule.while_, prev, ctx, now, rule)
                         or self._holds(rule.guard, self._instance_frame(rule, prev), ctx)):
                return prev
            f = self._try_rule(rule, args, ctx, now)
            if f is not None:
                if prev is not None and f.same(prev):
                    return prev
                return f
        raise TaskError("no-fireable-rule",
                        f"no rule of {proc.key[0]}/{proc.key[1]} can fire for "
                        f"`{term_text(call)}`", call)

    # -- what a firing asks for now
    def _current(self, proc: ProcC, f: Firing, ctx: Context, now: float
                 ) -> tuple[list[Term], float | None, tuple[int, int] | None]:
        """The (instantiated) actions the firing asks for at ``now``, when that may next
        change of its own accord (a timed step ends), and, for a timed sequence, which
        element runs: (cycle, element)."""
        rule = proc.rules[f.rule]
        frame = list(f.frame)
        if rule.kind == "timed":
            times = [None if t is None else self._number(t, frame, ctx, "a step time")
                     for _, t in rule.steps]
            elapsed = now - f.started
            cycle = sum(t for t in times if t is not None)
            untimed_last = times[-1] is None
            n = 0
            if not untimed_last and cycle > 0:
                n = int((elapsed + EPS) // cycle)
                elapsed -= n * cycle
                base = f.started + n * cycle
            else:
                base = f.started
            acc = 0.0
            for i, t in enumerate(times):
                if t is None or elapsed + EPS < acc + t:
                    nxt = None if t is None else base + acc + t
                    return ([self._action(rule, f, a, frame, ctx) for a in rule.steps[i][0]],
                            nxt, (n, i))
                acc += t
            i = len(times) - 1
            return ([self._action(rule, f, a, frame, ctx) for a in rule.steps[i][0]], None,
                    (n, i))
        return [self._action(rule, f, a, frame, ctx) for a in rule.actions], None, None

    @staticmethod
    def _action(rule: RuleC, f: Firing, tmpl: Any, frame: list[Any], ctx: Context) -> Term:
        """An action of the firing: a template that evaluates something (a function call)
        has the value it had when the rule fired (part of the instance), others are built
        from the firing's bindings."""
        for i, t in enumerate(rule.computed):
            if t is tmpl and i < len(f.values):
                return f.values[i]
        return resolve(build(tmpl, frame, ctx))

    # -- the round
    def step(self, facts: Mapping[Any, Any], now: float,
             globals_: Mapping[str, int | float] | None = None,
             changed: frozenset[tuple[str, int]] | None = None,
             gate: Callable[[frozenset[Term] | None], bool] | None = None) -> Round:
        """One evaluation round against a BeliefStore snapshot (or any fact source).
        ``changed`` is the update's change set (``None``: unknown, evaluate everything);
        with it, step 7 keeps the firing of every call whose rules cannot read what
        changed and that has no live timer.

        ``gate`` (the multi-task agent's) is asked once per round: with the resources of
        the task's outermost task_atomic call when the task needs them (see
        :meth:`_entry`: the call's goal does not hold, or the task is inside the call and
        its firing there is not the goal rule's), or with ``None`` when the task needs no
        atomic call; it answers whether the task may go on into the call.  If not, the
        task waits: the stack stops above the call and its robot actions are stopped (the
        ``++`` actions of the firings above it wait for it)."""
        g = dict(globals_ if globals_ is not None else getattr(facts, "globals", {}) or {})
        ctx = self._ctx(facts, g)
        try:
            r = self._step(ctx, now, g, changed if self.step7 else None, gate)
            self.threads.resume(self, facts, g, now, r)  # sequences waiting since earlier rounds
            return r
        except TaskError as err:
            return self._fail(err)
        except EvalError as err:
            return self._fail(TaskError("eval-error", err.message, None))
        except RecursionError:
            return self._fail(TaskError("eval-error", "inference nested too deeply", None))

    def _fail(self, err: TaskError) -> Round:
        controls = compute_controls(self.last_actions, [], discrete=frozenset(self.program.discrete),
                                    resource_args=self.resource_args)
        self.last_actions = []
        self.failed = err
        return Round([], controls, self.stack, error=err)

    def _unaffected(self, proc: ProcC, f: Firing, changed: frozenset[tuple[str, int]]) -> bool:
        """Step 7: can nothing that changed alter this call's firing, and has it no timer?"""
        rule = proc.rules[f.rule]
        if rule.kind != "actions" or any(inh is not None and inh.min_time is not None
                                         for inh in (rule.while_, rule.until, rule.commit)):
            return False
        if any(r.while_ is not None and r.while_.min_time is not None for r in proc.rules):
            return False
        reads = self.program.reads.get(proc.key)
        return reads is not None and not (reads & changed)

    def _fire(self, proc: ProcC, call: Term, prev: Firing | None, ctx: Context, now: float,
              changed_keys: frozenset[tuple[str, int]] | None) -> Firing:
        """The call's firing this round: ``prev`` kept by step 7 when nothing it can read
        changed, else chosen by re-evaluation (``prev`` itself when it continues)."""
        if prev is not None and changed_keys is not None and \
                self._unaffected(proc, prev, changed_keys):
            self.skipped += 1
            return prev
        self.evaluated += 1
        return self._choose(proc, call, prev, ctx, now)

    def _entry(self, proc: ProcC, call: Term, prev: Firing | None, ctx: Context, now: float,
               changed_keys: frozenset[tuple[str, int]] | None
               ) -> tuple[frozenset[Term] | None, Firing | None]:
        """The entry rule of the task's outermost task-atomic call: what it wants from the
        arbiter (its resources, or ``None``) and, when already decided, its firing.

        A call the task is not inside yet (no firing of it on the stack) is entered when
        its goal (first rule) does not hold.  A call the task is inside stays entered, and
        keeps its resources, for as long as its firing is not the goal rule's: an until /
        commit_while firing kept ahead of a goal that holds still acts."""
        rules = proc.rules
        if prev is None:
            args = tuple(deref(call).args) if type(deref(call)) is Struct else ()  # type: ignore[union-attr]
            goal = rules[0].is_goal and self._try_rule(rules[0], args, ctx, now) is not None
            return (None if goal else self.program.resources_of(call)), None
        firing = self._fire(proc, call, prev, ctx, now, changed_keys)
        done = firing.rule == 0 and rules[0].is_goal
        return (None if done else self.program.resources_of(call)), firing

    def _step(self, ctx: Context, now: float, globals_: dict[str, int | float],
              changed_keys: frozenset[tuple[str, int]] | None = None,
              gate: Callable[[frozenset[Term] | None], bool] | None = None) -> Round:
        prog = self.program
        new_stack: list[Entry] = []
        call = self.root
        depth = 0
        changed = False
        wakeups: list[float] = []
        asked = gate is None
        step_id: tuple[int, int] | None = None
        while True:
            if depth >= MAX_CALL_DEPTH:
                raise TaskError("call-depth-reached",
                                f"more than {MAX_CALL_DEPTH} nested procedure calls, at "
                                f"`{term_text(call)}`", call)
            c = deref(call)
            proc = None
            if isinstance(c, Struct):
                proc = prog.procs.get((c.name, len(c.args)))
            elif isinstance(c, Atom):
                proc = prog.procs.get((c.name, 0))
            if proc is None:
                raise TaskError("eval-error", f"`{term_text(call)}` is not a procedure call",
                                call)
            prev = None
            if not changed and depth < len(self.stack) and self.stack[depth].call == call:
                prev = self.stack[depth].firing
            firing: Firing | None = None
            if not asked and proc.key in prog.atomic:
                asked = True
                wants, firing = self._entry(proc, call, prev, ctx, now, changed_keys)
                assert gate is not None
                if not gate(wants) and wants is not None:
                    return self._wait(new_stack, wants, now, wakeups)
            if firing is None:
                firing = self._fire(proc, call, prev, ctx, now, changed_keys)
            is_new = firing is not prev
            if is_new:
                changed = True
            new_stack.append(Entry(call, proc, firing, is_new))
            wakeups.extend(self._deadlines(proc, firing, ctx, now))
            actions, next_change, step_id = self._current(proc, firing, ctx, now)
            if next_change is not None:
                wakeups.append(next_change)
            if len(actions) == 1 and prog.is_procedure_call(actions[0]):
                if not is_ground(actions[0]):
                    raise TaskError("eval-error", f"procedure call `{term_text(actions[0])}` is "
                                    "not ground", actions[0])
                call = actions[0]
                depth += 1
                continue
            break
        if not asked:
            assert gate is not None
            gate(None)
        for a in actions:
            if not is_ground(a):
                raise TaskError("eval-error", f"robot action `{term_text(a)}` is not ground",
                                call)
        top = new_stack[-1]
        rule = top.proc.rules[top.firing.rule]
        discrete = frozenset(prog.discrete)
        new_discrete: list[Term] = []
        redo: list[Term] = []
        remember: list[Term] = []
        if rule.kind == "wait":
            resend, remember = self._wait_repeat(top, rule, actions, ctx, now, wakeups)
            new_discrete = [a for a in resend if action_key(a) in discrete]
            redo = [a for a in resend if action_key(a) not in discrete]
        elif top.new or (rule.kind == "timed" and top.firing.step != step_id):
            # a new firing, or a timed sequence's next element: its discrete actions now
            new_discrete = [a for a in actions if action_key(a) in discrete]
        top.firing.step = step_id
        controls = compute_controls(self.last_actions, actions, discrete=discrete,
                                    resource_args=self.resource_args,
                                    new_discrete=new_discrete, redo=redo)
        self.last_actions = [a for a in actions if action_key(a) not in discrete]
        self.stack = new_stack
        out = Round(actions, controls, new_stack, remember=remember,
                    wakeup=min((w for w in wakeups if w > now + EPS), default=None),
                    running=self.last_actions + new_discrete)
        # ++ actions run once per firing, when the robot actions that firing (eventually)
        # determines are executed: now, for every firing on the stack whose ++ has not run
        # (a firing above an atomic call that had to wait runs its ++ only now)
        for e in new_stack:
            if not e.firing.aux_done:
                e.firing.aux_done = True
                if e.proc.rules[e.firing.rule].aux:
                    self._run_aux(e, ctx, out, globals_, now)
        return out

    def _wait(self, stack: list[Entry], wants: frozenset[Term], now: float,
              wakeups: list[float]) -> Round:
        """The task may not enter its atomic call: it waits, its robot actions stopped.
        The firings above the call keep their ++ actions for when they act."""
        controls = compute_controls(self.last_actions, [], discrete=frozenset(self.program.discrete),
                                    resource_args=self.resource_args)
        self.last_actions = []
        self.stack = stack
        return Round([], controls, stack, waiting=wants,
                     wakeup=min((w for w in wakeups if w > now + EPS), default=None))

    def _deadlines(self, proc: ProcC, f: Firing, ctx: Context, now: float) -> list[float]:
        rule = proc.rules[f.rule]
        out = []
        for inh in (rule.while_, rule.until, rule.commit):
            if inh is not None and inh.min_time is not None:
                out.append(f.started + self._number(inh.min_time, f.frame, ctx, "a min time"))
        return out

    def _wait_repeat(self, top: Entry, rule: RuleC, actions: list[Term], ctx: Context,
                     now: float, wakeups: list[float]) -> tuple[list[Term], list[Term]]:
        """``A wait T repeat N``: what to send again now, and the error belief when due.
        A new firing sends A as any firing does (its discrete actions done, its durative
        ones started); at T, 2T, ... NT after it the whole of A is sent again (discrete
        actions done, durative ones re-done); at (N+1)T the error belief is added."""
        f = top.firing
        t = self._number(rule.wait, f.frame, ctx, "a wait time")
        n = int(self._number(rule.repeat, f.frame, ctx, "a repeat count"))
        sends: list[Term] = []
        remember: list[Term] = []
        if top.new:
            f.sends = 1
            sends = [a for a in actions if action_key(a) in self.program.discrete]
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

    # -- ++ actions
    def _run_aux(self, e: Entry, ctx: Context, out: Round, globals_: dict[str, int | float],
                 now: float = 0.0) -> None:
        rule = e.proc.rules[e.firing.rule]
        frame = list(e.firing.frame)
        self.threads.run(lambda c, o: qulog_actions.do_actions(self, rule.aux, rule.scope,
                                                               frame, c, o, globals_, 0),
                         ctx, globals_, now, out, f"++ of {term_text(e.call)}", self)

    def _do_actions(self, acts: Sequence[A.Action], scope: Scope, frame: list[Any],
                    ctx: Context, out: Round, globals_: dict[str, int | float],
                    depth: int) -> None:
        """Run an action sequence to its end now (one that would wait is a would-block
        error); :mod:`teleor.runtime.actions` is the action language."""
        complete(qulog_actions.do_actions(self, acts, scope, frame, ctx, out, globals_, depth))

    def _call_action(self, term: Term, ctx: Context, out: Round,
                     globals_: dict[str, int | float], depth: int) -> tuple[Term, ...] | None:
        """Do the action ``term`` now; for an action rule, its head's arguments as the rule
        left them (the values of its `?` arguments), else None."""
        result: tuple[Term, ...] | None = complete(
            qulog_actions.call_action(self, term, ctx, out, globals_, depth))
        return result


class NoRuleApplies(TaskError):
    """An action rule (a hook such as ``handle_message``) has no rule for its arguments."""


def run_action(program: Program, term: Term, facts: Mapping[Any, Any],
               globals_: Mapping[str, int | float],
               mailbox: list[tuple[Term, Term]] | None = None,
               threads: ActionThreads | None = None, now: float = 0.0) -> Round:
    """Run the action rule call ``term`` (a hook: ``handle_message(M, F)``,
    ``resources_hook()``, ...) against the beliefs ``facts``; the belief updates, messages
    and task requests it makes are in the returned round.  Raises :class:`NoRuleApplies`
    when no rule of the action matches, TaskError or EvalError on a fault.

    With ``threads`` (the agent's), an action that has to wait suspends: the agent keeps
    it and resumes it in later rounds (its ``receive`` reads that mailbox); without, it is
    a ``would-block`` error, and ``receive`` reads ``mailbox``."""
    ev = Evaluator(program, term)
    if threads is not None:
        ev.threads = threads
    elif mailbox is not None:
        ev.threads.mailbox = mailbox    # messages a `receive` in the action may take
    out = Round([], [], [])
    g = dict(globals_)
    try:
        ctx = ev._ctx(facts, g)
        if threads is None:
            complete(qulog_actions.call_action(ev, term, ctx, out, g, 0))
        else:
            threads.run(lambda c, o: qulog_actions.call_action(ev, term, c, o, g, 0),
                        ctx, g, now, out, term_text(term), None)
    except TaskError as err:
        if err.message.startswith("no rule of action"):
            raise NoRuleApplies(err.code, err.message, err.call) from None
        raise
    return out


def describe_stack(stack: Sequence[Entry]) -> list[tuple[str, int, dict[str, str]]]:
    """The fired stack as (call, rule number counted from 1, bindings) for traces."""
    out = []
    for e in stack:
        rule = e.proc.rules[e.firing.rule]
        names = {i: n for n, i in rule.scope.slots.items() if not n.startswith("_")}
        bindings = {names[i]: term_text(e.firing.frame[i]) for i in sorted(names)
                    if i < len(e.firing.frame) and e.firing.frame[i] is not None
                    and type(deref(e.firing.frame[i])) is not Var}
        out.append((term_text(e.call), rule.index + 1, bindings))
    return out

