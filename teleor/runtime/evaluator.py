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

Modules: :mod:`teleor.runtime.program` (the compiled :class:`Program`),
:mod:`teleor.runtime.rules` (compiled rules, one class per right-hand-side form),
:mod:`teleor.runtime.reads` (step-7 read sets), :mod:`teleor.runtime.action_runner` (QuLog
actions and action rules), :mod:`teleor.runtime.answers` (the one access to the engine's
trail and depth), :mod:`teleor.runtime.rounds` (firings, rounds, task errors).  This
module is the round itself: :class:`Evaluator`.

Step 7: at load time :class:`Program` finds, for each procedure, the BeliefStore
predicates its rules can read (through relation and function definitions); given an
update's change set, a call that reads none of it and has no live timer keeps its firing
without its guards being asked.  The multi-task agent drives several of these evaluators.
"""

from __future__ import annotations

from typing import Any, Callable, Mapping, Sequence, assert_never

from teleor.lang import ast as A
from teleor.logic.builtins import EvalError
from teleor.logic.compile import Context, Goal, Scope, build
from teleor.logic.terms import Atom, Struct, Term, deref, is_ground, resolve, term_text
from teleor.runtime.action_runner import call_action, do_actions, run_action
from teleor.runtime.answers import first_answer, holds
from teleor.runtime.controls import Control, action_key, compute_controls
from teleor.runtime.sequences import ActionThreads, complete
from teleor.runtime.shared import MISSING, Answer, GuardMemo, same_terms
from teleor.runtime.program import Program
from teleor.runtime.rounds import (EPS, MAX_CALL_DEPTH, Entry, Firing, NoRuleApplies, Round,
                                   TaskError, describe_stack)
from teleor.runtime.rules import (ActionsRhs, Inhib, ProcC, Rhs, RuleC, TimedRhs, WaitRhs,
                                  number)

__all__ = ["EPS", "MAX_CALL_DEPTH", "Control", "Entry", "Evaluator", "Firing", "Inhib",
           "NoRuleApplies", "ProcC", "Program", "Rhs", "Round", "RuleC", "TaskError",
           "describe_stack", "run_action"]


# ---------------------------------------------------------------- one task
class _Steady:
    """A task whose next round step 7 may keep whole: its stack and last actions as the
    round left them, the actions it asked for, and what its calls can read."""

    __slots__ = ("stack", "last", "actions", "reads", "fresh")

    def __init__(self, stack: list[Entry], last: list[Term], actions: list[Term],
                 reads: frozenset[tuple[str, int]]) -> None:
        self.stack = stack
        self.last = list(last)    # a copy: a driver that changes the task's (stopping its
        # actions from outside) makes the next round a full one
        self.actions = actions
        self.reads = reads
        self.fresh = any(e.new for e in stack)

    @staticmethod
    def of(stack: list[Entry], last: list[Term], actions: list[Term]) -> "_Steady | None":
        """The steady state after a round, or None if a call on the stack may change of its
        own accord (a timer), reads anything, or is task-atomic (the arbiter decides it)."""
        reads: frozenset[tuple[str, int]] = frozenset()
        for e in stack:
            r = e.proc.steady_reads
            if r is None or e.proc.rules[e.firing.rule].timed:
                return None
            reads = r if not reads else reads | r
        return _Steady(stack, last, actions, reads)


class Evaluator:
    """The evaluation of one task call; :meth:`step` runs one round."""

    def __init__(self, program: Program, call: Term,
                 resource_args: Mapping[tuple[str, int], tuple[int, ...]] | None = None,
                 step7: bool = True, name: str | None = None) -> None:
        self.program = program
        self.root = call
        self.name = name          # the task's name (this_task_name), if it is a task
        # every call a round evaluates below the root is ground (checked before it is
        # entered): the guard memo need not check it again (teleor/runtime/shared.py)
        self._root_ground = is_ground(call)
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
        self._steady: _Steady | None = None
        self._tables: Mapping[tuple[str, int], Any] = {}   # the round's fact tables
        # the update's guard answers shared with the other tasks (the agent's; used only
        # against the snapshot it was made for): teleor/runtime/shared.py
        self.memo: GuardMemo | None = None
        self._answers: GuardMemo | None = None
        # the last round evaluated only procedures whose rules are pure (RuleC.shared):
        # it is a function of the task's state and the update (teleor/runtime/twins.py)
        self.pure_round = False
        # (the shared round whose state after it this task is in, its stack and running
        # actions then): teleor/runtime/twins.py
        self.lineage: tuple[Any, list[Entry], list[Term]] | None = None

    # -- rule testing
    def _ctx(self, facts: Mapping[Any, Any], globals_: Mapping[str, int | float]) -> Context:
        ctx = Context(facts, globals_)
        ctx.task = self.name
        return ctx


    def _number(self, tmpl: Any, frame: list[Any], ctx: Context, what: str) -> float:
        return number(tmpl, frame, ctx, what)

    def _try_rule(self, rule: RuleC, args: tuple[Term, ...], ctx: Context,
                  now: float, memo: GuardMemo | None = None) -> Firing | None:
        """The rule's firing for the call's arguments, or None; with ``memo`` (the
        arguments are its canonical ones) the answer is shared with the update's other
        tasks when the rule's guard is pure.  (The caller has asked :meth:`_no_facts`.)"""
        if memo is None or not rule.shared:
            answer = self._solve(rule, args, ctx)
        else:   # asked once per update for all the tasks (teleor/runtime/shared.py)
            answers = memo.answers
            k = (id(rule), args)
            answer = answers.get(k, MISSING)
            if answer is MISSING:
                answer = answers[k] = self._solve(rule, args, ctx)
            else:
                memo.hits += 1
        if answer is None:
            return None
        frame, theta, values = answer
        return Firing(rule.index, list(frame), theta, now, values=values)

    def _no_facts(self, rule: RuleC) -> bool:
        """Does the rule's guard start with a query of a percept or belief that has no
        facts (so it has no answer, and nothing need be evaluated to find that out)?"""
        key = rule.needs
        if key is None:
            return False
        table = self._tables.get(key)
        return table is None or (not rule.builds and not table.rows)

    @staticmethod
    def _solve(rule: RuleC, args: tuple[Term, ...], ctx: Context) -> Answer:
        """The rule's first answer for the call's arguments: (frame, instance, computed
        values), or None."""
        snap = first_answer(ctx, [None] * rule.nvars, rule.guard, rule.match, args)
        if snap is None:
            return None
        theta = tuple(snap[i] for i in rule.theta_slots)
        values: tuple[Term, ...] = ()
        if rule.computed:  # function values in the action are part of the instance
            values = tuple(resolve(build(t, list(snap), ctx)) for t in rule.computed)
            theta += values
        return tuple(snap), theta, values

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
                     rule: RuleC | None = None, memo: GuardMemo | None = None) -> bool:
        """Does a while/commit_while part keep ``prev`` going: its min time has not run out,
        or its condition holds with the firing's instance?"""
        if inh.min_time is not None:
            if now + EPS < prev.started + self._number(inh.min_time, prev.frame, ctx,
                                                       "a min time"):
                return True
        frame = prev.frame if rule is None else self._instance_frame(rule, prev)
        return inh.cond is not None and self._holds(ctx, frame, inh.cond, rule, memo)

    @staticmethod
    def _holds(ctx: Context, frame: list[Any], goal: Goal, rule: RuleC | None,
               memo: GuardMemo | None) -> bool:
        """Does ``goal`` hold in ``frame``?  Shared with the update's other tasks (``memo``)
        when the rule's conditions are pure."""
        if memo is None or rule is None or not rule.shared:
            return holds(ctx, frame, goal)
        key = (id(goal), tuple(frame))
        conds = memo.conds
        hit = conds.get(key)
        if hit is None:
            out = holds(ctx, frame, goal)
            conds[key] = (key[1], out)
            return out
        if not same_terms(hit[0], key[1]):   # equal, of other number types
            return holds(ctx, frame, goal)
        return hit[1]

    def _choose(self, proc: ProcC, call: Term, prev: Firing | None, ctx: Context,
                now: float) -> Firing:
        args = tuple(deref(call).args) if type(deref(call)) is Struct else ()  # type: ignore[union-attr]
        memo = self._answers
        if memo is not None:
            canon = memo.canon(args, call is not self.root or self._root_ground)
            if canon is None:
                memo = None
            else:
                args = canon
        if prev is not None:
            pr = proc.rules[prev.rule]
            if pr.commit is not None and self._inhib_holds(pr.commit, prev, ctx, now, pr, memo):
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
                if self._holds(ctx, frame, pr.guard, pr, memo) and (
                        u.cond is None or not self._holds(ctx, frame, u.cond, pr, memo)):
                    return prev
        try_rule = self._try_rule
        tables = self._tables
        # the rule of `prev` when it has a while part (-1: none)
        held = prev.rule if prev is not None and proc.rules[prev.rule].while_ is not None \
            else -1
        for rule in proc.rules:
            # while / or_while W: at the rule's own position, before its guard is solved
            # afresh, the old instance continues while its min time runs, or W or the guard
            # holds with the old instance (refman 6.4: "continued if either Guard or Or
            # remains true (with the same instantiation of variables)"); earlier rules still
            # win: they were tried first
            if rule.index == held:
                assert prev is not None and rule.while_ is not None
                if self._inhib_holds(rule.while_, prev, ctx, now, rule, memo) \
                        or self._holds(ctx, self._instance_frame(rule, prev), rule.guard,
                                       rule, memo):
                    return prev
            key = rule.needs
            if key is not None:   # as in _no_facts, without the call
                table = tables.get(key)
                if table is None or (not rule.builds and not table.rows):
                    continue
            f = try_rule(rule, args, ctx, now, memo)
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
        rhs = rule.rhs
        match rhs:
            case ActionsRhs(actions) | WaitRhs(actions, _, _):
                memo = self._answers
                if memo is None or not rule.shared:
                    return [self._action(rule, f, a, frame, ctx) for a in actions], None, None
                # shared with the update's other tasks: equal firings, the same (identical)
                # terms, so that the calls they make are compared by identity
                key = (id(rule), tuple(frame), f.values)
                hit = memo.actions.get(key)
                if hit is not None and same_terms(hit[0], key[1] + key[2]):
                    return list(hit[1]), None, None
                built = [self._action(rule, f, a, frame, ctx) for a in actions]
                if hit is None:
                    memo.actions[key] = (key[1] + key[2], built)
                return list(built), None, None
            case TimedRhs(steps):
                i, nxt, step_id = rhs.element_at(f.started, frame, ctx, now)
                return ([self._action(rule, f, a, frame, ctx) for a in steps[i].actions],
                        nxt, step_id)
            case _:
                assert_never(rhs)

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
        steady = self._steady
        if steady is not None and self.keeps_whole(changed):
            return self._keep(steady, gate)
        self._steady = None
        self._tables = getattr(facts, "tables", facts)
        memo = self.memo
        self._answers = memo if memo is not None and memo.valid(facts, globals_) else None
        g = dict(globals_ if globals_ is not None else getattr(facts, "globals", {}) or {})
        ctx = self._ctx(facts, g)
        self.pure_round = True
        # the robot actions running before this round: a round that faults is never sent,
        # so these (not the ones it had chosen) are what its failure stops
        before = self.last_actions
        try:
            r = self._step(ctx, now, g, changed if self.step7 else None, gate)
            self.threads.resume(self, facts, g, now, r)  # sequences waiting since earlier rounds
            return r
        except TaskError as err:
            self.last_actions = before
            return self._fail(err)
        except EvalError as err:
            self.last_actions = before
            return self._fail(TaskError("eval-error", err.message, None))
        except RecursionError:
            self.last_actions = before
            return self._fail(TaskError("eval-error", "inference nested too deeply", None))
        except Exception:
            self.last_actions = before   # the caller's fault_round stops these
            raise
        finally:
            self._answers = None   # valid for this round's snapshot only

    def keeps_whole(self, changed: frozenset[tuple[str, int]] | None) -> bool:
        """Will the next round, given the update's change set, be step 7's keep of the
        whole stack (:meth:`_keep`), without anything evaluated?"""
        steady = self._steady
        return steady is not None and changed is not None and self.step7 \
            and steady.stack is self.stack and self.last_actions == steady.last \
            and steady.reads.isdisjoint(changed) \
            and not self.threads.suspended   # (a suspended sequence must be resumed)

    @property
    def steady(self) -> "_Steady | None":
        """What step 7 may keep whole next round (set by a round that left no timer)."""
        return self._steady

    def settle(self, facts: Mapping[Any, Any], stack: list[Entry], last: list[Term],
               actions: list[Term], steady: bool) -> None:
        """Take the state another task's round (in this task's state, against the same
        ``facts``) left (teleor/runtime/twins.py): the stack, the running actions, and,
        if that round left a steady state, this task's own."""
        self._tables = getattr(facts, "tables", facts)
        self.stack = stack
        self.last_actions = last
        self._steady = _Steady.of(stack, last, actions) if steady else None

    def _keep(self, steady: "_Steady", gate: Callable[[frozenset[Term] | None], bool] | None
              ) -> Round:
        """Step 7 for the whole stack: nothing any call on it can read changed and none has
        a timer, so every firing is kept and the robot actions stay as they are -- the round
        the full evaluation would give, without asking anything."""
        stack = self.stack
        if steady.fresh:   # last round's new firings are continued ones now
            stack = self.stack = steady.stack = [Entry(e.call, e.proc, e.firing, False)
                                                 for e in stack]
            steady.fresh = False
        self.skipped += len(stack)
        if gate is not None:
            gate(None)
        return Round(list(steady.actions), [], stack, running=list(self.last_actions))

    def _fail(self, err: TaskError) -> Round:
        controls = compute_controls(self.last_actions, [], discrete=self.program.discrete_keys,
                                    resource_args=self.resource_args)
        self.last_actions = []
        self.failed = err
        return Round([], controls, self.stack, error=err)

    def _unaffected(self, proc: ProcC, f: Firing, changed: frozenset[tuple[str, int]]) -> bool:
        """Step 7: can nothing that changed alter this call's firing, and has it no timer?"""
        reads = self.program.reads.get(proc.key)
        if reads is None or not reads.isdisjoint(changed):
            return False
        return not (proc.while_timer or proc.rules[f.rule].timed)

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
            memo = self._answers
            canon = (memo.canon(args, call is not self.root or self._root_ground)
                     if memo is not None else None)
            goal = rules[0].is_goal and not self._no_facts(rules[0]) and self._try_rule(
                rules[0], args if canon is None else canon, ctx, now,
                memo if canon is not None else None) is not None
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
            if not proc.pure:
                self.pure_round = False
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
            fired = proc.rules[firing.rule]
            if fired.while_ is not None or fired.until is not None or fired.commit is not None:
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
        discrete = prog.discrete_keys
        new_discrete: list[Term] = []
        redo: list[Term] = []
        remember: list[Term] = []
        rhs = rule.rhs
        match rhs:
            case WaitRhs():
                resend, remember = rhs.due(top.firing, top.new, actions, ctx, now, discrete,
                                           wakeups)
                new_discrete = [a for a in resend if action_key(a) in discrete]
                redo = [a for a in resend if action_key(a) not in discrete]
            case TimedRhs():
                if top.new or top.firing.step != step_id:
                    # a new firing, or the sequence's next element: its discrete actions
                    new_discrete = [a for a in actions if action_key(a) in discrete]
            case ActionsRhs():
                if top.new:
                    new_discrete = [a for a in actions if action_key(a) in discrete]
            case _:
                assert_never(rhs)
        steady = not wakeups and not redo and not remember
        top.firing.step = step_id
        controls = compute_controls(self.last_actions, actions, discrete=discrete,
                                    resource_args=self.resource_args,
                                    new_discrete=new_discrete, redo=redo)
        self.last_actions = [a for a in actions if action_key(a) not in discrete]
        self.stack = new_stack
        out = Round(actions, controls, new_stack, remember=remember,
                    wakeup=min((w for w in wakeups if w > now + EPS), default=None)
                    if wakeups else None,
                    running=self.last_actions + new_discrete)
        # ++ actions run once per firing, when the robot actions that firing (eventually)
        # determines are executed: now, for every firing on the stack whose ++ has not run
        # (a firing above an atomic call that had to wait runs its ++ only now)
        for e in new_stack:
            if not e.firing.aux_done:
                e.firing.aux_done = True
                if e.proc.rules[e.firing.rule].aux:
                    self._run_aux(e, ctx, out, globals_, now)
        if steady:
            self._steady = _Steady.of(new_stack, self.last_actions, actions)
        return out

    def _wait(self, stack: list[Entry], wants: frozenset[Term], now: float,
              wakeups: list[float]) -> Round:
        """The task may not enter its atomic call: it waits, its robot actions stopped.
        The firings above the call keep their ++ actions for when they act."""
        controls = compute_controls(self.last_actions, [], discrete=self.program.discrete_keys,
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


    # -- ++ actions
    def _run_aux(self, e: Entry, ctx: Context, out: Round, globals_: dict[str, int | float],
                 now: float = 0.0) -> None:
        rule = e.proc.rules[e.firing.rule]
        frame = list(e.firing.frame)
        self.threads.run(lambda c, o: do_actions(self, rule.aux, rule.scope,
                                                 frame, c, o, globals_, 0),
                         ctx, globals_, now, out, f"++ of {term_text(e.call)}", self)

    def _do_actions(self, acts: Sequence[A.Action], scope: Scope, frame: list[Any],
                    ctx: Context, out: Round, globals_: dict[str, int | float],
                    depth: int) -> None:
        """Run actions in this task's round to their end now (one that would wait is a
        would-block error; see :func:`action_runner.do_actions`)."""
        complete(do_actions(self, acts, scope, frame, ctx, out, globals_, depth))

    def _call_action(self, term: Term, ctx: Context, out: Round,
                     globals_: dict[str, int | float], depth: int) -> tuple[Term, ...] | None:
        """Do one action in this task's round now (see :func:`action_runner.call_action`)."""
        result: tuple[Term, ...] | None = complete(
            call_action(self, term, ctx, out, globals_, depth))
        return result
