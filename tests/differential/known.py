"""The differences between teleor and TeleoR 1.0 that are known, each with a name (the one
docs/semantics.md's "Where teleor differs from TeleoR 1.0" uses), why, the fixed case that
shows it, and how the harness recognises it.

* **kept** differences: TeleoR 1.0's code breaks a guarantee the paper proves or
  contradicts its own manual (or is plainly broken); teleor does otherwise on purpose;
* **pending** differences: teleor is wrong and another lane is fixing it (issue 28's rules 1
  and 2 and issue 29's two rules: lane ``arbiter``; and ``waiting-includes-idle``, found
  here in the same lane's code and reported to it).  :data:`PENDING` must be empty once
  that lane is merged: ``tests/differential/test_known.py`` fails while a pending case
  agrees.

A difference is recognised in one of two ways:

* **emulated**: the harness can do TeleoR 1.0's way around teleor (``ours.Emulate``:
  give it percepts in 1.0's order; one more round at once after a task was started).  A
  difference is an instance when teleor, run so, agrees with 1.0 at that step; the
  comparison then goes on from there with the emulation on, so that a case can show
  several listed differences, and an unlisted one after a listed one still fails;
* **recognised** at the first differing step by a classifier that looks at both logs
  (``Context``): the two runs have diverged for a listed reason, and the comparison stops
  there.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from teleor.lang.parser import parse_query
from teleor.logic.compile import Context as EngineContext, Scope
from teleor.logic.context import holds
from teleor.logic.terms import Atom, Struct, Term, deref
from teleor.runtime.evaluator import Program
from tests.differential import terms
from tests.differential.compare import Diff, Obs


@dataclass
class Context:
    """What a classifier sees: the program, both observations at every step, and where
    they first differ."""
    program: Program
    oracle: list[Obs]
    ours: list[Obs]
    diff: Diff

    @property
    def k(self) -> int:
        return self.diff.step

    def before(self, side: list[Obs]) -> Obs | None:
        i = self.k - 1
        return side[i] if i >= 0 else None

    # -- calls on stacks
    def call_term(self, text: str) -> Term | None:
        try:
            return terms.read(text)
        except terms.TermSyntaxError:
            return None

    def is_atomic(self, call_text: str) -> bool:
        t = self.call_term(call_text)
        if t is None:
            return False
        t = deref(t)
        key = (t.name, len(t.args)) if type(t) is Struct else (
            (t.name, 0) if type(t) is Atom else None)
        return key in self.program.atomic

    def resources(self, call_text: str) -> frozenset[str]:
        t = self.call_term(call_text)
        if t is None:
            return frozenset()
        return frozenset(terms.show(r) for r in self.program.resources_of(t))

    def status(self, ob: Obs | None, task: str) -> tuple[str, str | None]:
        """A task's arbiter status in an observation: ("waiting", C), ("running", C) with
        C its outermost atomic call, ("idle", None), or ("absent", None)."""
        if ob is None or task not in ob.stack:
            return "absent", None
        stack = ob.stack[task]
        if stack and stack[-1].startswith("wait_choice("):
            return "waiting", stack[-1][len("wait_choice("):-1]
        for line in stack:
            call = line.rsplit(" - ", 1)[0]
            if self.is_atomic(call):
                return "running", call
        return "idle", None

    def tasks(self) -> list[str]:
        o, t = self.diff.oracle, self.diff.ours
        return sorted(set(o.stack) | set(t.stack) | set(o.current) | set(t.current))

    def overlap(self, a: frozenset[str], b: frozenset[str]) -> bool:
        """The program's ``overlapping_resources(A, B)`` (resource lists in text order)."""
        if ("overlapping_resources", 2) not in self.program.model.rel_rules:
            return False
        text = (f"overlapping_resources([{', '.join(sorted(a))}], "
                f"[{', '.join(sorted(b))}])")
        try:
            scope = Scope()
            goal = self.program.db.goal(parse_query(text), scope)
            return holds(goal, [None] * scope.size, EngineContext({}, {}))
        except Exception:
            return False


Recognise = Callable[[Context], bool]


@dataclass(frozen=True)
class Known:
    name: str
    status: str            # "kept" or "pending"
    summary: str
    case: str              # the fixed case (tests/differential/cases/NAME) that shows it
    emulate: str | None = None          # an ours.Emulate field
    recognise: Recognise | None = None
    owner: str = ""        # for pending ones: who fixes it


# ---------------------------------------------------------------- the classifiers
def _no_fireable_rule(c: Context) -> bool:
    """1.0 ends the agent when a task has no rule to fire; teleor fails that task."""
    o, t = c.diff.oracle, c.diff.ours
    if not t.no_rule:
        return False
    # run1 keeps the interpreter's output only after step 0: there the `finish` message
    # (the agent killed) is what shows it
    return o.no_rule == t.no_rule or (o.finished and not o.no_rule)


def _or_while_re_solves(c: Context) -> bool:
    """``G or_while W``: once Wθ fails, 1.0 solves G again and refires with its first
    answer; teleor continues while Gθ (the old instance) holds (refman 6.4)."""
    o, t = c.diff.oracle, c.diff.ours
    for task, news in o.news.items():
        for line in news:
            depth, _, rest = line.partition(": ")
            if not rest.endswith(" refired"):
                continue
            choice = rest.removesuffix(" refired")
            d = int(depth)
            ts = t.stack.get(task, ())
            if d < len(ts) and ts[d] == choice and not any(
                    x.startswith(f"{d}: ") for x in t.news.get(task, ())):
                call, _, rule = choice.rpartition(" - ")
                if _rule_has(c.program, call, int(rule), "or_while"):
                    return True
    return False


def _computed_args(c: Context) -> bool:
    """An action argument computed by a function or arithmetic (``move(N + 1)``): teleor
    refires when its value changes (refman 6.4: another instantiation of the rule's
    variables is a refiring); 1.0's translator makes the computed value a fresh variable
    that its rule identity leaves out, so the task keeps the stale action."""
    o, t = c.diff.oracle, c.diff.ours
    for task, news in t.news.items():
        if o.news.get(task):
            continue
        for line in news:
            depth, _, rest = line.partition(": ")
            if not rest.endswith(" refired"):
                continue
            choice = rest.removesuffix(" refired")
            d = int(depth)
            os_ = o.stack.get(task, ())
            call, _, rule = choice.rpartition(" - ")
            if d < len(os_) and os_[d] == choice and _rule_has(c.program, call, int(rule),
                                                                "computed"):
                return True
    return False


def _rule_has(program: Program, call_text: str, rule: int, form: str) -> bool:
    try:
        t = deref(terms.read(call_text))
    except terms.TermSyntaxError:
        return False
    proc = program.proc_of(t)
    if proc is None or not 0 < rule <= len(proc.rules):
        return False
    r = proc.rules[rule - 1]
    if form == "or_while":
        return r.while_ is not None
    if form == "computed":
        return bool(r.computed)
    return False


def _changed_entries(c: Context) -> list[tuple[str, tuple[str, str | None], tuple[str, str | None],
                                               tuple[str, str | None]]]:
    """Tasks whose arbiter status differs at the step: (task, before, 1.0's, teleor's)."""
    out = []
    for task in c.tasks():
        before = c.status(c.before(c.ours), task)
        so = c.status(c.diff.oracle, task)
        st = c.status(c.diff.ours, task)
        if so[0] != st[0]:
            out.append((task, before, so, st))
    return out


def _history(c: Context) -> dict[str, list[tuple[str, str | None]]]:
    """Each task's status at every step before the difference (the two logs agree there)."""
    hist: dict[str, list[tuple[str, str | None]]] = {}
    names = sorted({t for ob in c.ours[:c.k] for t in ob.stack})
    for task in names:
        hist[task] = [c.status(ob, task) for ob in c.ours[:c.k]]
    return hist


def _queue_1(c: Context) -> list[str]:
    """TeleoR 1.0's wait queue before the step: every task that is not running, in the
    order it was created or last stopped running (``__waiting__``,
    ``check_if_should_clean_up_``); ties by name (start order)."""
    since: dict[str, int] = {}
    for task, states in _history(c).items():
        if not states or states[-1][0] in ("running", "absent"):
            continue
        j = len(states) - 1      # back to where it last became a task that is not running
        while j > 0 and states[j - 1][0] not in ("running", "absent"):
            j -= 1
        since[task] = j
    return sorted(since, key=lambda t: (since[t], t))


def _queue_teleor(c: Context) -> list[str]:
    """teleor's wait order before the step: the waiting tasks by when they began to wait."""
    hist = _history(c)
    since: dict[str, int] = {}
    for task, states in hist.items():
        if not states or states[-1][0] != "waiting":
            continue
        i = len(states) - 1
        while i > 0 and states[i - 1][0] == "waiting":
            i -= 1
        since[task] = i
    return sorted(since, key=lambda t: (since[t], t))


def _wait_order(c: Context) -> bool:
    """Two waiting tasks whose resources clash: 1.0 lets in the one earlier in its queue
    (created or last stopped running first), teleor the one that has waited longest."""
    changed = _changed_entries(c)
    entered_1 = [t for t, b, so, st in changed if b[0] == "waiting" and so[0] == "running"
                 and st[0] == "waiting"]
    entered_t = [t for t, b, so, st in changed if b[0] == "waiting" and st[0] == "running"
                 and so[0] == "waiting"]
    if not entered_1 and not entered_t:
        return False
    q1, qt = _queue_1(c), _queue_teleor(c)
    waiting = [t for t in qt]
    if len(waiting) < 2:
        return False
    order_1 = [t for t in q1 if t in waiting]
    return order_1 != waiting and all(t in waiting for t in entered_1 + entered_t)


def _overlapping(c: Context) -> bool:
    """A user's ``overlapping_resources``: 1.0 lets a task in beside a running task when
    the relation says no clash for (running's, asker's), even if they share a resource;
    teleor keeps a shared resource a clash and asks the relation both ways round."""
    changed = _changed_entries(c)
    o = c.diff.oracle
    for task, before, so, st in changed:
        if so[0] != "running" or st[0] != "waiting" or so[1] is None:
            continue
        mine = c.resources(so[1])
        for other in c.tasks():
            if other == task:
                continue
            s = c.status(o, other)
            if s[0] != "running" or s[1] is None:
                continue
            theirs = c.resources(s[1])
            if mine & theirs or c.overlap(mine, theirs) or c.overlap(theirs, mine):
                return True
    return False


def _killed_before(c: Context) -> bool:
    """``kill_task`` in 1.0 clears every task's arbiter state (``process_end_tasks_aux_``
    retracts ``__running__``/``__waiting__``/``__resources__`` of an unbound Task); after a
    kill, 1.0's arbitration is not the paper's."""
    if not c.program.atomic:
        return False
    j = next((i for i, ob in enumerate(c.ours[:c.k + 1]) if ob.killed), None)
    if j is None:
        return False
    # every task there was before the kill is frozen in 1.0: its resources handler
    # evaluates only running and waiting tasks, and there are none left
    before = set(c.ours[j - 1].stack) if j else set()
    differing = {f.split(" of ", 1)[1] for f in c.diff.fields if " of " in f}
    if not differing or not differing <= before | set(c.ours[j].killed) | _new_tasks(c, j):
        return False
    return all(not c.oracle[i].news.get(task) for i in range(j + 1, c.k + 1)
               for task in before)


def _new_tasks(c: Context, j: int) -> set[str]:
    """Tasks teleor started from step ``j`` on (1.0 may never evaluate them)."""
    seen = set(c.ours[j - 1].stack) if j else set()
    return {t for ob in c.ours[j:c.k + 1] for t in ob.stack} - seen


def _atomic_timer_stops_evaluator(c: Context) -> bool:
    """1.0's evaluator thread of a program with task_atomic procedures ends after the
    first evaluation that leaves a timer (``eval_resources_handler_``'s first clause binds
    its Delay to -1 through ``log_eval_timeout_``, so ``get_delay_`` fails): from the next
    step on 1.0 evaluates nothing."""
    if not c.program.atomic:
        return False
    first = next((i for i, ob in enumerate(c.ours[:c.k + 1]) if ob.timer), None)
    if first is None:
        return False
    if not all(ob.reports == 0 and ob.sent == 0 for ob in c.oracle[first + 1:c.k + 1]):
        return False
    if first < c.k:
        return True
    # the evaluator stopped within this step, after the evaluation that set the timer:
    # what 1.0 logged in it is the start of what teleor did
    o, t = c.diff.oracle, c.diff.ours
    return all(t.news.get(task, ())[:len(news)] == news for task, news in o.news.items())


def _uncaught_throw(c: Context) -> bool:
    """An action that throws (start_named_task with a name in use, kill_task of no task)
    ends 1.0's evaluator thread ("Uncaught throw in thread: ..."): from then on it
    evaluates nothing."""
    first = next((i for i, ob in enumerate(c.oracle[:c.k + 1])
                  if any("Uncaught throw in thread" in x for x in ob.stdout)), None)
    if first is None:
        return False
    return all(ob.reports == 0 and ob.sent == 0 for ob in c.oracle[first + 1:c.k + 1]) \
        and (first < c.k or all(c.diff.ours.news.get(t, ())[:len(n)] == n
                                for t, n in c.diff.oracle.news.items()))


_WAITING = {("waiting", 1), ("get_waiting_resources", 1)}


def _waiting_includes_idle(c: Context) -> bool:
    """``waiting(T)`` and ``get_waiting_resources(L)``: in 1.0 every task that is not
    running is in its wait queue (``__waiting__``), an idle one too (with no resources);
    teleor's hold only for tasks that wait for resources.  The difference shows in a
    firing of a procedure that reads them."""
    readers = {key for key, reads in c.program.reads.items()
               if reads is not None and reads & _WAITING}
    if not readers:
        return False
    o, t = c.diff.oracle, c.diff.ours
    for task in c.tasks():
        on, tn = o.news.get(task, ()), t.news.get(task, ())
        for line in set(on) ^ set(tn):
            call = line.split(": ", 1)[1].rsplit(" - ", 1)[0]
            term = c.call_term(call)
            if term is None:
                continue
            term = deref(term)
            key = (term.name, len(term.args)) if type(term) is Struct else (
                (term.name, 0) if type(term) is Atom else None)
            if key in readers:
                return True
    return False


def _idle_after_running(c: Context) -> bool:
    """Issue 29, rule 2: an idle task asking for a resource that a running task releases
    in the same update gets it at once in 1.0 (running tasks respond first); teleor's idle
    task asked first, waits, and gets it only at a later update."""
    o = c.diff.oracle
    for task, before, so, st in _changed_entries(c):
        if before[0] not in ("idle", "absent") or so[0] != "running" or st[0] != "waiting":
            continue
        mine = c.resources(so[1] or "")
        for other in c.tasks():
            prev = c.status(c.before(c.ours), other)
            if other == task or prev[0] != "running" or prev[1] is None:
                continue
            if c.status(o, other)[0] != "running" and mine & c.resources(prev[1]):
                return True
    return False


def _atomic_exit(c: Context) -> bool:
    """Issue 28, rule 1: a running task whose path to its atomic call got a new firing has
    left that call: in 1.0 it releases and queues as the newest waiter (another waiting
    task may take the resources); teleor keeps them when the new call needs the same."""
    o = c.diff.oracle
    for task, before, so, st in _changed_entries(c):
        if before[0] != "running" or so[0] != "waiting" or st[0] != "running":
            continue
        prev = c.before(c.ours)
        if prev is None:
            continue
        depth = next((i for i, line in enumerate(prev.stack.get(task, ()))
                      if c.is_atomic(line.rsplit(" - ", 1)[0])), None)
        if depth is None:
            continue
        news = o.news.get(task, ())
        if any(int(x.split(":")[0]) <= depth and not x.endswith(" wait") for x in news):
            return True
    return False


KNOWN: list[Known] = [
    Known("wait-order", "kept",
          "The wait order: teleor lets in the task that has waited longest (the paper's "
          "order, which makes starvation impossible); 1.0's queue is ordered by when a "
          "task was created or last stopped running.",
          "kept-wait-order", recognise=_wait_order),
    Known("or-while-same-instance", "kept",
          "`G or_while W` continues while Wθ or Gθ holds with the same bindings (refman "
          "6.4); 1.0's code solves G again once Wθ fails and refires with its first answer.",
          "kept-or-while-same-instance", recognise=_or_while_re_solves),
    Known("computed-action-arguments", "kept",
          "An action argument computed by a function or arithmetic (`move(N + 1)`): "
          "teleor refires when its value changes (refman 6.4: the same rule with another "
          "instantiation of its variables is refired); 1.0 leaves the computed value out "
          "of the rule's identity and keeps sending the old action.",
          "kept-computed-action-arguments", recognise=_computed_args),
    Known("overlapping-resources", "kept",
          "A user's overlapping_resources: 1.0 calls it on (earlier task's, asker's) "
          "resource lists and lets it replace the shared-resource test; teleor calls it "
          "as 1.0 does but keeps a shared resource a clash and takes a clash either way "
          "round (safety: no two tasks act on one resource).",
          "kept-overlapping-resources", recognise=_overlapping),
    Known("kill-task-clears-arbiter", "kept",
          "kill_task: 1.0 clears every task's arbiter state (a retract with an unbound "
          "task name); teleor ends only the killed task and releases only its resources.",
          "kept-kill-task-clears-arbiter", recognise=_killed_before),
    Known("atomic-timer-stops-evaluator", "kept",
          "In a program with task_atomic procedures, 1.0's evaluator stops for good after "
          "the first evaluation that sets a timer (a min_time, a timed sequence): a bug "
          "in eval_resources_handler_ (its Delay bound to -1 by log_eval_timeout_); "
          "teleor goes on evaluating.",
          "kept-atomic-timer-stops-evaluator", recognise=_atomic_timer_stops_evaluator),
    Known("uncaught-throw-stops-evaluator", "kept",
          "An action that throws (start_named_task with a task name in use, kill_task of "
          "no task): 1.0 prints `Uncaught throw in thread` and its evaluator thread ends, "
          "so nothing is evaluated any more; teleor goes on.",
          "kept-uncaught-throw-stops-evaluator", recognise=_uncaught_throw),
    Known("no-fireable-rule", "kept",
          "A task with no fireable rule: 1.0 kills the whole agent; teleor fails that "
          "task (its actions stopped, its resources released) and the others go on.",
          "kept-no-fireable-rule", recognise=_no_fireable_rule),
]

PENDING: list[Known] = [
    Known("percept-order", "pending",
          "Issue 29, rule 1: 1.0 stores a new percept in front of its relation's facts "
          "(the last new one of a batch first), which decides a guard's first answer.",
          "pending-percept-order", emulate="percept_order", owner="lane-arbiter"),
    Known("start-task-at-once", "pending",
          "Issue 28, rule 2: start_task/start_named_task (and kill_task) change 1.0's "
          "BeliefStore, so every task is evaluated again at once.",
          "pending-start-task-at-once", emulate="task_requests_at_once",
          owner="lane-arbiter"),
    Known("idle-after-running", "pending",
          "Issue 29, rule 2: idle tasks respond after the running ones, so an idle task "
          "gets a resource a running task frees in the same update.",
          "pending-idle-after-running", recognise=_idle_after_running, owner="lane-arbiter"),
    Known("atomic-exit-releases", "pending",
          "Issue 28, rule 1: a new firing on the path to a running task's atomic call "
          "means the task left it: it releases and queues as the newest waiter.",
          "pending-atomic-exit-releases", recognise=_atomic_exit, owner="lane-arbiter"),
    Known("waiting-includes-idle", "pending",
          "Found by this harness, reported to lane arbiter: 1.0's waiting(T) and "
          "get_waiting_resources(L) read its wait queue, which holds every task that is "
          "not running (an idle one with no resources); teleor's hold only for tasks that "
          "wait for resources.",
          "pending-waiting-includes-idle", recognise=_waiting_includes_idle,
          owner="lane-arbiter (reported)"),
]

ALL: list[Known] = KNOWN + PENDING


def by_name(name: str) -> Known:
    for k in ALL:
        if k.name == name:
            return k
    raise KeyError(name)
