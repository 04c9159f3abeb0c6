"""The multi-tasking agent (paper Figures 1-2), deterministic stepping.

N tasks, each an :class:`~teleor.runtime.evaluator.Evaluator`, share one BeliefStore and
one :class:`~teleor.runtime.arbiter.Arbiter` (spec/TaskArbiter.tla, transcribed).  Each
round (a percept batch, a message, a timer) is a percept update for the arbiter; then every
task responds in the arbiter's order: running and idle tasks first, then waiting tasks in
wait order.  A task's response is decided where its evaluation reaches its outermost
task_atomic call: with that call's resource arguments when the call's goal does not hold
(enter, or wait with its robot actions stopped), with none otherwise (any resources it held
are released) -- but a call that still has a firing on the stack (an until/commit_while
firing kept ahead of its goal) is still entered and keeps them.  After the round the run-time
monitor checks the arbiter's MutualExclusion, NoHoldAndWait and WaitOrderOK and the safety
invariant: no robot action with a resource argument runs for a task that does not hold that
resource.  Then the coordination facts ``seen_``, ``resources_`` and ``running_`` are
updated; what they change counts as changed for step 7 in the next round.

The monitor is on when the agent is made with ``monitor=True`` (``--debug``), and always
when the environment variable ``TELEOR_MONITOR`` is ``1`` (the test suite sets it).

Tasks start and end through the API (:meth:`Agent.start_task`, :meth:`Agent.kill_task`) or
the ``start_task``/``start_named_task``/``kill_task`` actions of rules; a task's failure is
reported and its resources released while the others carry on.  The coordination built-ins
``task/2``, ``running/1``, ``waiting/1``, ``get_active_resources/1`` and
``get_waiting_resources/1`` are BeliefStore facts the agent keeps up to date.

Messages (:meth:`Agent.message`) go to the program's ``handle_message(Msg, From)`` action
rule; a message that no rule of it accepts goes to ``handle_invalid_message(Msg, From)``,
and without that hook it is reported as ignored, never dropped silently.  After any round
that changes who holds or waits for which resources, the ``resources_hook()`` action rule,
if the program has one, runs; its belief updates form the next update.  The threaded
real-time mode is :class:`teleor.runtime.realtime.RealTimeAgent`.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Callable, cast

from teleor.lang.parser import parse_query
from teleor.logic.builtins import EvalError
from teleor.logic.terms import Atom, Struct, Term, deref, is_ground, make_list, term_text
from teleor.runtime.arbiter import LEFT, RUNNING, WAITING, Arbiter, Step
from teleor.runtime.beliefs import BeliefStore, ChangeSet, Snapshot, Update
from teleor.runtime.controls import Control, action_key, compute_controls
from teleor.runtime.evaluator import Entry, Evaluator, NoRuleApplies, Program, Round, TaskError, run_action
from teleor.runtime.faults import fault_round
from teleor.runtime.rules import ActionsRhs
from teleor.runtime.sequences import ActionThreads, queue_message
from teleor.runtime.shared import GuardMemo, same_terms
from teleor.runtime.twins import Before, Twins, lineage


MEMO_REST = 15
"""Updates run without the guard memo after one in which it answered nothing."""


class MonitorError(AssertionError):
    """The arbiter's safety invariants failed after a round (a bug, never a user error)."""


def monitor_forced() -> bool:
    """Is the run-time monitor on for every agent (``TELEOR_MONITOR=1``, as in the tests)?"""
    return os.environ.get("TELEOR_MONITOR", "") == "1"


@dataclass
class AgentRound:
    time: float
    rounds: dict[str, Round] = field(default_factory=dict)
    steps: dict[str, str] = field(default_factory=dict)  # the arbiter action each task took
    # every arbiter action of the round, in the order taken: (task, action, resources);
    # the spec's Start/Kill/Fail when a task starts, is killed or fails
    sequence: list[tuple[str, str, list[str] | None]] = field(default_factory=list)
    killed: dict[str, list[Control]] = field(default_factory=dict)
    hooks: list[tuple[str, Round]] = field(default_factory=list)   # hook calls that ran
    notes: list[str] = field(default_factory=list)     # hook faults, ignored messages
    # after the round, per task: the robot actions running for it, and the resources they use
    acting: dict[str, list[Term]] = field(default_factory=dict)
    uses: dict[str, frozenset[Term]] = field(default_factory=dict)


def run_hook(program: Program, store: BeliefStore, out: AgentRound, name: str,
             args: tuple[Term, ...], threads: ActionThreads | None = None) -> bool:
    """Run the action rule ``name(args)`` if the program has one, against the store's
    current beliefs; what it did goes into ``out.hooks`` (a fault into ``out.notes``).
    False if no rule of it applies (or it does not exist)."""
    if (name, len(args)) not in program.act_rules:
        return False
    call: Term = Struct(name, args) if args else Atom(name)
    snap = store.snapshot()
    try:
        out.hooks.append((name, run_action(program, call, snap, snap.globals, threads=threads,
                                           now=out.time)))
    except NoRuleApplies:
        return False
    except (TaskError, EvalError) as err:
        out.notes.append(f"{term_text(call)} failed: {err}")
    except Exception as err:  # an unexpected fault in a hook: reported, the round goes on
        out.notes.append(f"{term_text(call)} failed: {type(err).__name__}: {err}")
    return True


def ignored_hooks(program: Program) -> list[str]:
    """A warning for each TeleoR 1.0 hook the program defines that this runtime ignores
    (the list: :data:`teleor.check.hooks.IGNORED_HOOKS`)."""
    from teleor.check.hooks import defined_ignored_hooks, hook_message
    return [hook_message(key) for key, _ in defined_ignored_hooks(program.ast)]


COORDINATION = frozenset({
    ("time_", 1), ("seen_", 2), ("running_", 1), ("resources_", 3), ("task", 2),
    ("running", 1), ("waiting", 1), ("get_active_resources", 1), ("get_waiting_resources", 1),
    ("resources", 2), ("this_process_name", 1)})


def percept_batch(program: Program, store: BeliefStore, upd: Update,
                  now: float) -> tuple[ChangeSet, AgentRound]:
    """Apply a percept batch; then, if the program defines it, TeleoR 1.0's
    ``post_process_percepts(Forgotten, Remembered)`` runs with the percepts the batch
    removed and added, and its belief updates join the same update before any task
    evaluates it (refman 7.8: "part of the atomic update of the Belief Store").  The change
    set covers both; the returned round holds the hook's run (its messages, its notes)."""
    out = AgentRound(now)
    if ("post_process_percepts", 2) not in program.act_rules:
        return store.apply(upd), out
    before = store.snapshot()
    change = store.apply(upd)
    after = store.snapshot()
    decls = store.percept_decls
    forgotten: list[Term] = []
    remembered: list[Term] = []
    for key in sorted(change.changed):
        if key in COORDINATION or key[0].startswith("$") or (decls and key not in decls):
            continue
        old, new = before.facts(key), after.facts(key)
        old_set, new_set = set(old), set(new)
        forgotten += [f for f in old if f not in new_set]
        remembered += [f for f in new if f not in old_set]
    run_hook(program, store, out, "post_process_percepts",
             (make_list(forgotten), make_list(remembered)))
    remember = [f for _, r in out.hooks for f in r.remember]
    forget = [f for _, r in out.hooks for f in r.forget]
    globals_ = {k: v for _, r in out.hooks for k, v in r.globals.items()}
    if remember or forget or globals_:
        more = store.apply(Update(remember=remember, forget=forget, globals=globals_, time=now))
        change = ChangeSet(change.update, change.time, change.changed | more.changed,
                           change.rejected + more.rejected)
    return change, out


def deliver(program: Program, store: BeliefStore, now: float, msg: Term,
            sender: Term, threads: ActionThreads | None = None) -> AgentRound:
    """A message arrives (single- and multi-task alike): ``handle_message(Msg, From)``
    decides; a message no rule of it accepts goes, in a program that uses ``receive``, to
    the agent's mailbox (``threads``, teleor/runtime/sequences.py), else to
    ``handle_invalid_message(Msg, From)``; without either it is a note, never dropped
    silently.  The hooks' belief updates,
    messages and task requests are in the returned round, for the caller to carry out."""
    out = AgentRound(now)
    if run_hook(program, store, out, "handle_message", (msg, sender), threads):
        return out
    if threads is not None and queue_message(program, threads, store.snapshot(), now, msg,
                                             sender, out):   # for `receive` (sequences.py)
        return out
    if run_hook(program, store, out, "handle_invalid_message", (msg, sender), threads):
        return out
    if ("handle_message", 2) not in program.act_rules and is_ground(msg):
        # TeleoR 1.0's default message handler: received_message(Msg, From, Time)
        fact = Struct("received_message", (msg, sender, now))
        out.hooks.append(("received_message", Round([], [], [], remember=[fact])))
        out.notes.append(f"message {term_text(msg)} from {term_text(sender)} remembered as "
                         "received_message/3: the program defines no handle_message")
        return out
    what = ("no rule of handle_message accepts it" if ("handle_message", 2)
            in program.act_rules else "the program defines no handle_message")
    out.notes.append(f"message {term_text(msg)} from {term_text(sender)} ignored: {what}")
    return out


class Agent:
    def __init__(self, program: Program, step7: bool = True, monitor: bool = True) -> None:
        self.program = program
        self.store = BeliefStore(program.ast, *program.db.initial_facts())
        self.arbiter = Arbiter([], overlap=self._overlap_hook())
        self.tasks: dict[str, Evaluator] = {}
        self.step7 = step7
        self.monitor = monitor or monitor_forced()
        self.failed: dict[str, str] = {}
        self.threads = ActionThreads()    # suspended action sequences, the receive mailbox
        # what the last coordination update changed: changed for the next round's step 7
        self._coord_changed: frozenset[tuple[str, int]] = frozenset()
        # step 7 at the task level (:meth:`_kept`): each task's last round and the wants it
        # gave the arbiter then; ``kept`` counts the rounds kept without evaluation
        self.incremental = step7
        self._last: dict[str, Round] = {}
        self._wants: dict[str, frozenset[Term] | None] = {}
        self.kept = 0
        # the tasks of an update share their guards' answers (teleor/runtime/shared.py)
        self.shared = True
        self.memo: GuardMemo | None = None
        self.guard_hits = 0     # guard answers one task found asked by another
        # an update whose tasks shared no guard answer makes the next MEMO_REST updates
        # run without the memo (it only costs when nothing is shared); then it is tried
        # again.  ``memo_updates`` counts the updates that had it.
        self._memo_rest = 0
        self.memo_updates = 0
        # tasks in the same state take over a round computed in full this update
        # (teleor/runtime/twins.py); ``rounds_shared`` counts the rounds taken over
        self.share_rounds = True
        self.twins: Twins | None = None
        self.rounds_shared = 0
        self._roots: dict[Term, Term] = {}
        # the coordination facts' inputs last time, and the terms made for them
        self._coord_sig: object = None
        self._atoms: dict[object, Atom] = {}
        self._lists: dict[frozenset[object], Term] = {}

    def _overlap_hook(self) -> Callable[[object, object], bool] | None:
        """The arbiter's Overlap: the program's ``overlapping_resources(L1, L2)``
        relation, asked of one-element lists (either way round) against the current
        beliefs; None (only equal resources clash) when the program does not define it."""
        from teleor.lang import ast as A
        from teleor.logic.solve import Query
        defined = any(isinstance(it, A.RelRule) and isinstance(it.head, A.Call)
                      and it.head.name == "overlapping_resources" and len(it.head.args) == 2
                      for it in self.program.ast.items)
        if not defined:
            return None
        cache: dict[tuple[object, object, object], bool] = {}

        def overlap(a: object, b: object) -> bool:
            snap = self.store.snapshot()
            key = (a, b, snap.update)
            if key not in cache:
                if len(cache) > 10_000:
                    cache.clear()
                ta, tb = term_text(cast(Term, a)), term_text(cast(Term, b))
                try:
                    cache[key] = any(Query(self.program.db, parse_query(
                        f"overlapping_resources([{x}], [{y}])")).holds(snap, snap.globals)
                        for x, y in ((ta, tb), (tb, ta)))
                except (EvalError, ValueError):
                    cache[key] = True   # cannot tell: treat as clashing (safe)
            return cache[key]
        return overlap

    # -- tasks
    def start_task(self, name: str, call: Term) -> None:
        if name in self.tasks:
            raise ValueError(f"a task named {name} exists already")
        self.tasks[name] = Evaluator(self.program, self._root(call), step7=self.step7,
                                     name=name)
        self.tasks[name].threads = self.threads
        self._last.pop(name, None)
        self._wants.pop(name, None)
        self.arbiter.add_task(name)

    def _root(self, call: Term) -> Term:
        """A task's call: a ground call equal (types included) to one an earlier task was
        started with is that one term, so that tasks running the same call bind their
        variables to the same subterms and their states compare by identity
        (teleor/runtime/twins.py)."""
        if not is_ground(call):
            return call
        if len(self._roots) > 10_000:
            self._roots.clear()
        known = self._roots.setdefault(call, call)
        return known if known is call or same_terms((known,), (call,)) else call

    def _same_roots(self) -> bool:
        """Do two tasks run the one call (one term: :meth:`_root`)?"""
        seen: set[int] = set()
        for ev in self.tasks.values():
            key = id(ev.root)
            if key in seen:
                return True
            seen.add(key)
        return False

    def kill_task(self, name: str) -> list[Control]:
        """End a task: its robot actions are stopped and its resources released."""
        if name not in self.tasks:
            raise ValueError(f"no task named {name}"
                             f"{' (tasks: ' + ', '.join(self.tasks) + ')' if self.tasks else ''}")
        ev = self.tasks.pop(name)
        self.threads.notes += self.threads.drop(ev)
        self._last.pop(name, None)
        self.arbiter.remove_task(name, "Kill")
        stops = compute_controls(ev.last_actions, [], discrete=frozenset(self.program.discrete))
        ev.last_actions = []
        return stops

    # -- hooks and messages
    def _hook(self, out: AgentRound, name: str, args: tuple[Term, ...]) -> bool:
        return run_hook(self.program, self.store, out, name, args, self.threads)

    def message(self, now: float, msg: Term, sender: Term) -> AgentRound:
        """A message arrives: ``handle_message(Msg, From)`` decides what it means.  The
        returned round holds the hook's belief updates (for the caller to apply as the next
        update) and its messages."""
        out = deliver(self.program, self.store, now, msg, sender, self.threads)
        self.hook_tasks(out)
        return out

    def hook_tasks(self, out: AgentRound) -> None:
        """Carry out the start_task / kill_task requests of the hooks that ran outside a
        round (handle_message, post_process_percepts): as a task's would be."""
        self._task_requests(out, [r for _, r in out.hooks])

    def _resources(self) -> object:
        """Who holds and waits for what (compared before and after a round), or None when
        the program has no resources_hook to tell."""
        if ("resources_hook", 0) not in self.program.act_rules:
            return None
        arb = self.arbiter
        return [(t, arb.status[t], arb.holds[t], arb.need[t]) for t in arb.tasks]

    # -- a round
    def step(self, now: float, change: ChangeSet | None) -> AgentRound:
        out = AgentRound(now)
        before = self._resources()
        self.arbiter.percept_update()
        snap = self.store.snapshot()
        memo = None
        if self.shared:
            if self._memo_rest:
                self._memo_rest -= 1
            else:
                memo = GuardMemo(snap, snap.globals)
                self.memo_updates += 1
        self.memo = memo
        # rounds can be shared only by tasks started with the one call (see _root)
        twins = self.twins = Twins() if self.share_rounds and self._same_roots() else None
        changed = None if change is None else change.changed | self._coord_changed
        self._coord_changed = frozenset()
        # The arbiter's response order, then again for the tasks that left their atomic
        # call (TeleoR 1.0's same-update re-entry): a task whose wants changed while it
        # ran responds again after the waiters, evaluated afresh from where it was.
        before_step: dict[str, tuple[list[Term], list[Entry]]] = {}
        for again in (False, True):
            for name in [str(n) for n in self.arbiter.response_order()]:
                if name not in self.tasks or self.arbiter.responded(name):
                    continue
                ev = self.tasks[name]
                ev.memo = memo

                def gate(wants: frozenset[Term] | None, name: str = name) -> bool:
                    self._wants[name] = wants
                    self._record(out, name, self.arbiter.respond(name, wants))
                    return self.arbiter.status[name] == RUNNING

                if again:
                    if name not in out.rounds or out.rounds[name].waiting is None:
                        # it left, needing no atomic call: its round stands
                        self._record(out, name, self.arbiter.respond(name, None))
                        continue
                    ev.last_actions, ev.stack = before_step[name]  # evaluate it afresh
                else:
                    before_step[name] = (list(ev.last_actions), list(ev.stack))
                # step 7 at the task level: a round kept without evaluating it
                r = (self._kept(name, ev, changed, out)
                     if not again and changed is not None and self.incremental else None)
                if r is None:
                    r = self._evaluate(ev, snap, now, changed, gate,
                                       None if again else twins)
                out.rounds[name] = self._last[name] = r
                if r.error is not None:
                    self.failed[name] = f"[{r.error.code}] {r.error.message}"
                    self.threads.notes += self.threads.drop(self.tasks.pop(name))
                    self.arbiter.remove_task(name, "Fail")  # its resources are released
                    out.sequence.append((name, "Fail", None))
                    continue
                if self.arbiter.status[name] != LEFT and not self.arbiter.responded(name):
                    # the task never reached a decision point
                    self._wants[name] = None
                    self._record(out, name, self.arbiter.respond(name, None))
        for ev in self.tasks.values():
            ev.memo = None
        if memo is not None:
            self.guard_hits += memo.hits
            self._memo_rest = 0 if memo.hits else MEMO_REST
        self.memo = None
        if twins is not None:
            self.rounds_shared += twins.shared
        self.twins = None
        self._task_requests(out)
        out.notes += self.threads.take_notes()
        self._acting(out)
        if self.monitor:
            bad = self.arbiter.check_invariants() + self.unsafe(out)
            if bad:
                raise MonitorError("; ".join(bad))
        self._coordination()
        if self._resources() != before and self._hook(out, "resources_hook", ()):
            self._task_requests(out, [r for _, r in out.hooks])
        return out

    def _evaluate(self, ev: Evaluator, snap: Snapshot, now: float,
                  changed: frozenset[tuple[str, int]] | None,
                  gate: Callable[[frozenset[Term] | None], bool], twins: Twins | None) -> Round:
        """A task's round against the update's ``snap``, evaluated -- or, with ``twins``
        (this update's full rounds), taken over from a task that was in the same state and
        got the same answer from the arbiter (teleor/runtime/twins.py).  A round that
        another task may take over is remembered."""
        if twins is None or ev.threads.suspended or ev.keeps_whole(changed):
            try:
                return ev.step(snap, now, snap.globals, changed=changed, gate=gate)
            except MonitorError:
                raise                 # a broken safety check stops the agent
            except Exception as err:  # an unexpected fault fails this task only
                return fault_round(ev, err)
        line = lineage(ev)
        state = twins.find(ev, line)
        asked: list[tuple[frozenset[Term] | None, bool]] = []
        if state is None:
            before = Before(ev)

            def ask(wants: frozenset[Term] | None) -> bool:
                answer = gate(wants)
                asked.append((wants, answer))
                return answer
        else:
            # the same state asks for the same resources: the arbiter's answer for this task
            known = state
            answer = gate(known.wants)
            after = known.after.get(answer if known.wants is not None else True)
            if after is not None:
                twins.shared += 1
                try:
                    return after.adopt(ev, snap)
                except Exception as err:  # an unexpected fault fails this task only
                    return fault_round(ev, err)
            before = known.before

            def ask(wants: frozenset[Term] | None) -> bool:   # answered already
                if wants != known.wants:
                    raise MonitorError(f"a task in a shared state asked for {wants}, "
                                       f"not {known.wants}")
                asked.append((wants, answer))
                return answer
        skipped, evaluated = ev.skipped, ev.evaluated
        try:
            r = ev.step(snap, now, snap.globals, changed=changed, gate=ask)
        except MonitorError:
            raise                     # a broken safety check stops the agent
        except Exception as err:  # an unexpected fault fails this task only
            return fault_round(ev, err)
        if len(asked) == 1:
            twins.add(ev, before, line, asked[0][0], asked[0][1], r, ev.skipped - skipped,
                      ev.evaluated - evaluated, state)
        return r

    def _kept(self, name: str, ev: Evaluator, changed: frozenset[tuple[str, int]],
              out: AgentRound) -> Round | None:
        """Step 7 at the task level: the task's round when nothing its call can read
        changed, without evaluating it; None when it must be evaluated.

        Its last round did not fail, it has no timer, no message waits in its mailbox, no
        action sequence is suspended (it must be resumed: teleor/runtime/sequences.py), and
        every call on its stack is one the evaluator's own step 7 keeps
        (:meth:`Evaluator._unaffected`); a task that waited at its atomic call also needs
        that call's rules to read nothing that changed.  Then an evaluation would keep
        every firing, ask the arbiter for what it asked last time and ask for the same
        actions: the task responds with those wants, and if the arbiter's answer is the
        one it gave last time (go on; wait) the round is the kept one.  If the answer
        differs (the waiter may acquire now), the task is evaluated, with that answer."""
        if not ev.stack or not ev._unaffected(ev.stack[0].proc, ev.stack[0].firing, changed):
            return None    # (the commonest reason first: the root call reads a change)
        last = self._last.get(name)
        if last is None or last.error is not None or last.wakeup is not None \
                or ev.threads.mailbox or ev.threads.suspended or not ev.step7 \
                or name not in self._wants:
            return None
        if not all(ev._unaffected(e.proc, e.firing, changed) for e in ev.stack[1:]):
            return None
        waited = last.waiting is not None
        if waited and not self._atomic_unaffected(ev, changed):
            return None
        wants = self._wants[name]
        self._record(out, name, self.arbiter.respond(name, wants))
        running = self.arbiter.status[name] == RUNNING
        if wants is not None and running == waited:
            # the arbiter answers otherwise than last time: evaluate, with that answer
            return self._evaluate_decided(name, ev, running, out)
        self.kept += 1
        ev.skipped += len(ev.stack)
        stack = [Entry(e.call, e.proc, e.firing, False) for e in ev.stack]
        discrete = frozenset(self.program.discrete)
        actions = [] if waited else list(last.actions)
        controls = compute_controls(ev.last_actions, actions, discrete=discrete,
                                    resource_args=ev.resource_args)
        ev.last_actions = [a for a in actions if action_key(a) not in discrete]
        ev.stack = stack
        return Round(actions, controls, stack, running=list(ev.last_actions),
                     waiting=last.waiting)

    def _atomic_unaffected(self, ev: Evaluator, changed: frozenset[tuple[str, int]]) -> bool:
        """For a task that waited at its atomic call (the call its stack's last firing asks
        for): can nothing that changed alter whether the call's goal holds?"""
        top = ev.stack[-1]
        rule = top.proc.rules[top.firing.rule]
        if not isinstance(rule.rhs, ActionsRhs) or len(rule.rhs.actions) != 1:
            return False
        snap = self.store.snapshot()
        try:
            actions, _, _ = ev._current(top.proc, top.firing, ev._ctx(snap, snap.globals), 0.0)
        except Exception:   # the evaluation will meet it and report it
            return False
        c = deref(actions[0]) if len(actions) == 1 else None
        key = ((c.name, len(c.args)) if isinstance(c, Struct) else
               (c.name, 0) if isinstance(c, Atom) else None)
        if key is None or key not in self.program.atomic:
            return False
        reads = self.program.reads.get(key)
        return reads is not None and not (reads & changed)

    def _evaluate_decided(self, name: str, ev: Evaluator, running: bool,
                          out: AgentRound) -> Round:
        """Evaluate a task the arbiter has answered already this update (its gate
        returns that answer and asks nothing again)."""
        snap = self.store.snapshot()
        try:
            return ev.step(snap, out.time, snap.globals, changed=None,
                           gate=lambda wants: running)
        except MonitorError:
            raise                     # a broken safety check stops the agent
        except Exception as err:
            return fault_round(ev, err)

    def _acting(self, out: AgentRound) -> None:
        """Every task's running robot actions after the round (its durative actions and the
        discrete ones it did in this round), and the resources they use."""
        for name, ev in self.tasks.items():
            r = out.rounds.get(name)
            running = list(r.running) if r is not None and r.error is None else list(ev.last_actions)
            out.acting[name] = running
            used: frozenset[Term] = frozenset()
            for a in running:
                used |= self.program.resources_used(a)
            out.uses[name] = used

    def unsafe(self, out: AgentRound) -> list[str]:
        """The safety invariant: no robot action with a resource argument runs for a task
        that does not hold that resource.  The violations."""
        if not self.program.arbitrated:
            return []
        bad = []
        for name, used in out.uses.items():
            held = self.arbiter.holds.get(name, frozenset())
            missing = sorted(term_text(r) for r in used if r not in held)
            if missing:
                acts = ", ".join(term_text(a) for a in out.acting.get(name, [])
                                 if self.program.resources_used(a) - held)
                bad.append(f"ResourceSafety: {name} runs {acts} without holding "
                           f"{', '.join(missing)}")
        return bad

    @staticmethod
    def _record(out: AgentRound, name: str, step: Step) -> None:
        out.steps[name] = step.action
        res = None if step.resources is None else sorted(term_text(cast(Term, r))
                                                         for r in step.resources)
        out.sequence.append((name, step.action, res))

    def _coordination(self) -> None:
        """The coordination facts, and the built-in relations a program may query:
        ``task(Name, Call)``, ``running(Name)``, ``waiting(Name)``,
        ``get_active_resources(L)``, ``get_waiting_resources(L)``."""
        arb = self.arbiter
        seen = [(self._atom(t), arb.seen_[t]) for t in arb.tasks]
        sig = (tuple((t, arb.status[t], arb.holds[t], arb.need[t], arb.order[t])
                     for t in arb.tasks), tuple((n, ev.root) for n, ev in self.tasks.items()))
        if sig == self._coord_sig:
            # who runs, waits and holds what is as it was: only seen_ can have changed
            self._coord_changed = self.store.apply(
                Update(coordination={("seen_", 2): seen})).changed
            return
        self._coord_sig = sig
        sorted_list = self._sorted_list

        def res(t: object) -> Term:
            return sorted_list(arb.need[t])
        running = [t for t in arb.tasks if arb.status[t] == RUNNING]
        waiting = [t for t in arb.tasks if arb.status[t] == WAITING]
        atom = self._atom
        # TeleoR 1.0's shapes (its type resource_info_ ::= res_(atom, list(resource))):
        # [res_(Task, [Resource, ...]), ...], running tasks in task order, waiting tasks in
        # wait order; without declared resources the one resource is all__
        active = make_list([Struct("res_", (atom(t), sorted_list(arb.holds[t])))
                            for t in running])
        awaited = make_list([Struct("res_", (atom(t), sorted_list(arb.need[t])))
                             for t in arb.wait_order()])
        upd = Update(coordination={
            ("seen_", 2): seen,
            ("running_", 1): [(atom(t),) for t in running],
            ("resources_", 3): [(atom(t), Atom(arb.status[t]), res(t))
                                for t in running + waiting],
            ("task", 2): [(atom(n), ev.root) for n, ev in self.tasks.items()],
            ("running", 1): [(atom(t),) for t in running],
            ("waiting", 1): [(atom(t),) for t in arb.wait_order()],
            ("get_active_resources", 1): [(active,)],
            ("get_waiting_resources", 1): [(awaited,)],
            # 1.0's resources(Task, Resources): each running task and what it holds
            ("resources", 2): [(atom(t), sorted_list(arb.holds[t])) for t in running],
        })
        self._coord_changed = self.store.apply(upd).changed

    def _atom(self, t: object) -> Atom:
        """The atom of a task's name (made once per name)."""
        a = self._atoms.get(t)
        if a is None:
            a = self._atoms[t] = Atom(str(t))
        return a

    def _sorted_list(self, rs: frozenset[object]) -> Term:
        """A resource set as a list in text order (made once per set)."""
        out = self._lists.get(rs)
        if out is None:
            if len(self._lists) > 10_000:
                self._lists.clear()
            out = self._lists[rs] = make_list(sorted((cast(Term, r) for r in rs),
                                                     key=term_text))
        return out

    def _task_requests(self, out: AgentRound, rounds: list[Round] | None = None) -> None:
        """start_task / start_named_task / kill_task asked for by the round's actions."""
        for r in (list(out.rounds.values()) if rounds is None else rounds):
            for kind, call, name in r.tasks:
                if kind == "start" and call is not None:
                    n = term_text(name) if name is not None else self._fresh_name()
                    if n not in self.tasks:
                        self.start_task(n, call)
                        out.sequence.append((n, "Start", None))
                elif kind == "kill" and name is not None:
                    n = term_text(name)
                    if n in self.tasks:
                        out.killed[n] = self.kill_task(n)
                        out.sequence.append((n, "Kill", None))
                elif kind == "kill_agent":      # kill_agent(): every task ends
                    for n in list(self.tasks):
                        out.killed[n] = self.kill_task(n)
                        out.sequence.append((n, "Kill", None))

    def _fresh_name(self) -> str:
        i = len(self.tasks) + 1
        while f"task{i}" in self.tasks:
            i += 1
        return f"task{i}"

    def state(self) -> dict[str, dict[str, object]]:
        """The arbiter state, per task, for traces and tests."""
        return self.arbiter.describe(lambda r: term_text(cast(Term, r)))
