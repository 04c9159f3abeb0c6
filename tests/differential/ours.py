"""teleor's side of a differential run: a program and a run1 script on teleor's driver,
logged in the shape of run1's records, so that the two logs compare field by field.

The script is consumed as TeleoR 1.0 consumes it (run1.py and ``trSys.ql``):

* ``--task CALL`` is ``start_agent(robo, CONV) ; start_named_task(CALL, task1)``: one task
  named ``task1`` whose first round sees the initial percepts (script line 1);
* with ``--convention all`` a line is the whole percept set (:meth:`Driver.percepts`); with
  ``updates`` it is a list of ``r_(F)`` (remember), ``f_(F)`` (forget the first current
  percept that matches F), ``u_(F)`` (forget the first match of F with its arguments not
  wrapped in ``!`` made variables, remember F unwrapped) and ``fa_(F)`` (forget every
  match), worked out as ``handle_percepts_updates_`` does: every pattern is matched against
  the percepts before the message, a fact both forgotten and remembered is neither,
  repeats go, and a remembered fact already current is not remembered again.  Matches are
  taken in teleor's own percept order; the result is one :meth:`Driver.update`;
* a percept term that is not a ground declared percept (not an update term, under
  ``updates``) is dropped, as 1.0's percept filter drops it;
* time: TeleoR 1.0 runs on the wall clock, teleor on its simulated one.  A percept step
  takes :attr:`Clock.step` seconds (run1 ends a step after ``--quiet`` seconds of silence:
  0.05 s and about 10 ms of work), ``@sleep S`` takes S + :attr:`Clock.sleep_extra`
  seconds, and the timers that fall due in that time run in it (:meth:`Driver.at`: no
  round without a cause, as 1.0's evaluator wakes only for a change or a timeout).
  Generated timings are coarse (1.5 s and more) and :func:`robust` checks that a case's
  teleor log is the same under other step lengths, so that wall-clock jitter cannot decide
  a comparison.

Per step the record has what run1 records: ``current`` (each task's robot actions after the
step), ``messages`` (terms sent to the robot's name), ``beliefs`` (the percepts and
``dyn`` beliefs after the step, as a list), ``call_stacks`` (for each round that changed a
task's stack: its lines ``call - N fired|refired|continued``, ``wait_choice(C)`` when the
task waits at its atomic call C, as 1.0 logs them) and ``errors`` (a task's failure).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from teleor.lang.parser import parse_text
from teleor.logic.compile import Context
from teleor.logic.ground import parse_term, term_of
from teleor.logic.terms import Atom, Struct, Term, Var, deref, is_ground, list_items, \
    resolve, term_text, undo, unify
from teleor.runtime.beliefs import Snapshot, fact_key
from teleor.runtime.driver import Driver
from teleor.runtime.evaluator import Evaluator, Program, Round
from teleor.runtime.events import Event, RoundEvent
from teleor.runtime.messages import Message
from teleor.runtime.rules import ActionsRhs, number
from teleor.runtime.trace import ListSink
from tests.differential import terms
from tests.differential.script import CaseArgs, Step

Record = dict[str, Any]


@dataclass(frozen=True)
class Clock:
    """How long a script step takes on teleor's simulated clock (see the module's text)."""
    step: float = 0.07
    sleep_extra: float = 0.05


NOMINAL = Clock()
OTHER_CLOCKS = (Clock(0.02, 0.01), Clock(0.2, 0.15))
"""The clocks :func:`robust` also runs a case on: step lengths either side of run1's."""


class Unsupported(Exception):
    """The case asks for something this side cannot do yet (``--go`` before the entry
    actions exist)."""


@dataclass
class TeleorRun:
    records: list[Record] = field(default_factory=list)
    refused: str | None = None          # the program or start call teleor does not accept
    trace: list[dict[str, Any]] = field(default_factory=list)   # teleor's own trace events


class _Router:
    def __init__(self) -> None:
        self.sent: list[Message] = []

    def send(self, message: Term, to: Term, sender: Term | None = None) -> None:
        self.sent.append(Message(message, to, sender))


class _Driver(Driver):
    """The driver, keeping each round it runs (typed) for the step's record."""

    def __init__(self, program: Program, tasks: list[tuple[str, Term]], sink: ListSink,
                 router: _Router) -> None:
        self.seen: list[RoundEvent] = []
        self.updates: list[Snapshot] = []    # the BeliefStore each update's rounds saw
        super().__init__(program, tasks, sink, router=router, monitor=True)

    def _emit(self, ev: Event) -> None:
        if isinstance(ev, RoundEvent):
            if not self.seen or self.seen[-1].update != ev.update:
                self.updates.append(self.agent.store.snapshot())   # what the round saw
            self.seen.append(ev)
        super()._emit(ev)


def load(program_text: str) -> Program | str:
    """The program, or why teleor cannot load it."""
    result = parse_text(program_text, "program.qlg")
    if not result.ok:
        return "; ".join(f"{d.span.line + 1}:{d.span.column + 1}: {d.message}"
                         for d in result.diagnostics if d.is_error)
    return Program(result.program)


@dataclass(frozen=True)
class Emulate:
    """TeleoR 1.0's way of doing a thing that teleor does otherwise, done by the harness
    around teleor (never inside it): how :mod:`tests.differential.known` shows that a
    difference is an instance of a listed one (the difference goes away with it)."""
    percept_order: bool = False
    """Give teleor each percept batch in the order TeleoR 1.0 stores percepts (a new
    percept in front of its relation's facts, the last new one first; a percept already
    there keeps its place), as one whole batch."""
    task_requests_at_once: bool = False
    """After a step in which a rule started or killed a task, one more round at the same
    instant (1.0's start_task/kill_task change the BeliefStore, so every task is evaluated
    again at once)."""

    def on(self) -> list[str]:
        return [k for k, v in self.__dict__.items() if v]


PLAIN = Emulate()


def run(program_text: str, steps: list[Step], args: CaseArgs, clock: Clock = NOMINAL,
        program: Program | None = None, emulate: Emulate = PLAIN) -> TeleorRun:
    """Run the program on the script's steps as TeleoR 1.0 would be run (module text)."""
    if args.go is not None:
        raise Unsupported("--go needs the entry actions (`teleor run --do`) of lane go")
    if program is None:
        loaded = load(program_text)
        if isinstance(loaded, str):
            return TeleorRun(refused=loaded)
        program = loaded
    assert args.task is not None
    try:
        call = term_of(parse_term(args.task, "<task>"), program.db)
    except Exception as err:   # a start call teleor cannot read: the run is refused
        return TeleorRun(refused=f"the task call `{args.task}`: {err}")
    if not is_ground(call) or not program.is_procedure_call(call):
        return TeleorRun(refused=f"`{args.task}` is not a ground procedure call")
    return _Run(program, args, clock, emulate).go(call, steps)


class _Run:
    def __init__(self, program: Program, args: CaseArgs, clock: Clock, emulate: Emulate
                 ) -> None:
        self.program = program
        self.emulate = emulate
        self.order: dict[tuple[str, int], list[Term]] = {}   # 1.0's percept order
        self.args = args
        self.clock = clock
        self.router = _Router()
        self.sink = ListSink()
        self.percept_keys = _keys(program, "percept")
        self.belief_keys = self.percept_keys | _keys(program, "dyn")
        self.robot = args.robot
        self.current: dict[str, list[str]] = {}    # each task's robot actions
        self.prev: dict[str, list[tuple[str, int]]] = {}   # each task's last (call, rule)s
        self.waiting: dict[str, bool] = {}
        self.ended: dict[str, int] = {}    # task name -> the update after which it ended
        self.mark_updates = 0
        self.mark_events = 0

    def go(self, call: Term, steps: list[Step]) -> TeleorRun:
        driver = self.driver = _Driver(self.program, [(self.args.task_name, call)], self.sink,
                                       self.router)
        out = TeleorRun(trace=self.sink.events)
        now = 0.0
        for i, step in enumerate(steps):
            mark_sent, mark_rounds = len(self.router.sent), len(driver.seen)
            self.mark_updates = len(driver.updates)
            if step.kind == "sleep":
                now += step.seconds + self.clock.sleep_extra
                driver.at(now)
            else:
                if i:
                    now += self.clock.step
                self._feed(step.text, now)
            if self.emulate.task_requests_at_once:
                self._requests_at_once(mark_rounds, now)
            out.records.append(self._record(i, step, mark_sent, mark_rounds))
        return out

    # -- input
    def _feed(self, text: str, now: float) -> None:
        try:
            items = list_items(terms.read(text))
        except terms.TermSyntaxError:
            items = None
        if items is None:   # not a list: run1 sends it as a one-element list
            try:
                items = [terms.read(text)]
            except terms.TermSyntaxError:
                items = []
        items = [_zero_arity(x) for x in items]
        if self.args.convention == "all":
            facts = [f for f in items if self._ground_percept(f)]
            if self.emulate.percept_order:
                current = [f for fs in self.order.values() for f in fs]
                forgets = [f for f in current if f not in facts]
                remembers = [f for f in facts if f not in current]
                self._reorder(forgets, remembers, now)
                return
            self.driver.percepts(facts, now)
            return
        forgets, remembers = self._updates(items)
        if self.emulate.percept_order:
            self._reorder(forgets, remembers, now)
            return
        self.driver.update(remembers, forgets, now)

    def _reorder(self, forgets: list[Term], remembers: list[Term], now: float) -> None:
        """1.0's ``'$forget_remember_percepts'`` on the model of its percept store, and
        the result to teleor as one whole batch, in that order."""
        for f in forgets:
            fs = self.order.get(_key(f), [])
            if f in fs:
                fs.remove(f)
        for r in remembers:
            self.order.setdefault(_key(r), []).insert(0, r)
        self.driver.percepts([f for fs in self.order.values() for f in fs], now)

    def _requests_at_once(self, mark_rounds: int, now: float) -> None:
        """One more round at once when a round of this step started or killed a task."""
        for _ in range(20):
            asked = any(ev.round.tasks for ev in self.driver.seen[mark_rounds:])
            if not asked:
                return
            mark_rounds = len(self.driver.seen)
            self.driver.advance(now)

    def _ground_percept(self, f: Term) -> bool:
        return is_ground(f) and fact_key(f) in self.percept_keys

    def _updates(self, items: list[Term]) -> tuple[list[Term], list[Term]]:
        """``handle_percepts_updates_`` of trSys.ql on the current percepts (matched in
        teleor's order, or 1.0's when that is emulated)."""
        snap: Snapshot | _Ordered = self.driver.agent.store.snapshot()
        if self.emulate.percept_order:
            snap = _Ordered(self.order)
        forgets: list[Term] = []
        remembers: list[Term] = []
        for item in items:
            it = deref(item)
            if type(it) is not Struct or len(it.args) != 1:
                continue
            arg = _zero_arity(deref(it.args[0]))
            if it.name == "r_" and self._ground_percept(arg):
                remembers.append(arg)
            elif it.name == "u_":
                pattern, stripped = _update_pattern(arg)
                if not self._ground_percept(stripped):
                    continue
                hit = _matches(snap, pattern, first=True)
                forgets += hit
                remembers.append(stripped)
            elif it.name == "f_" and fact_key(arg) in self.percept_keys:
                forgets += _matches(snap, arg, first=True)
            elif it.name == "fa_" and fact_key(arg) in self.percept_keys:
                forgets += _matches(snap, arg, first=False)
        f2 = [f for f in forgets if f not in remembers]
        r2 = [r for r in remembers if r not in forgets]
        f3 = _dedupe(f2)
        r3 = _dedupe(r2)
        current = {(fact_key(f), f) for k in self.percept_keys for f in snap.facts(k)}
        r4 = [r for r in r3 if (fact_key(r), r) not in current]
        return f3, r4

    # -- what a step shows
    def _record(self, i: int, step: Step, mark_sent: int, mark_rounds: int) -> Record:
        driver = self.driver
        stacks: list[Record] = []
        errors: list[str] = []
        killed: list[str] = []
        timer = False
        for ev in driver.seen[mark_rounds:]:
            timer = timer or ev.round.wakeup is not None
            name = ev.task_name or self.args.task_name
            r = ev.round
            gone = self.ended.get(name)
            if gone is not None and ev.update > gone:
                # the task of this name was killed or failed after an earlier update: this
                # is a new task under the old name, with a history of its own
                del self.ended[name]
                self.prev.pop(name, None)
                self.waiting.pop(name, None)
            for kind, _, n in r.tasks:
                if kind == "kill" and n is not None:
                    killed.append(terms.show(n))
                    self.ended[terms.show(n)] = ev.update
            if r.error is not None:
                self.ended[name] = ev.update
            lines, changed = self._lines(name, r)
            if r.error is not None:
                errors.append(f"{name}: [{r.error.code}] {r.error.message}")
                self.current[name] = []
            else:
                self.current[name] = [terms.show(a) for a in r.actions]
            if changed:
                stacks.append({"task": name, "stack": lines})
        # tasks killed (or gone) since: their actions are stopped
        for name in list(self.current):
            if name not in driver.agent.tasks:
                self.current[name] = []
        messages = [terms.show(m.message) for m in self.router.sent[mark_sent:]
                    if _to_robot(m.to, self.robot)]
        snap = driver.agent.store.snapshot()
        rec: Record = {"step": i, "percepts": step.label,
                       "current": dict(sorted(self.current.items())),
                       "messages": messages, "beliefs": self._beliefs(snap),
                       "call_stacks": stacks, "time": round(driver.clock.now(), 6)}
        # the BeliefStore at each update of the step: TeleoR 1.0 lists its beliefs when an
        # evaluation begins (and not while a timer is pending), so its last listing can be
        # of an update before the step's last
        rec["belief_updates"] = [self._beliefs(s) for s in driver.updates[self.mark_updates:]]
        if errors:
            rec["errors"] = errors
        if killed:
            rec["killed"] = killed
        if timer:
            rec["timer"] = True
        if self._outlived(snap):
            rec["min_time_outlived"] = True
        if any(e.get("event") == "warning" and "kept triggering rounds" in e.get("message", "")
               for e in self.sink.events[self.mark_events:]):
            # the program's belief updates trigger each other without end: teleor stops
            # after MAX_CHAINED rounds at one instant, 1.0 evaluates for ever
            rec["belief_loop"] = True
        self.mark_events = len(self.sink.events)
        return rec

    def _beliefs(self, snap: Snapshot) -> str:
        return "[" + ", ".join(sorted(terms.show(f) for k in self.belief_keys
                                      for f in snap.facts(k))) + "]"

    def _outlived(self, snap: Snapshot) -> bool:
        """Is a firing with a ``min_time`` still on a stack after its time ran out?  (Then
        TeleoR 1.0's evaluator wakes up without pause until the stack changes -- its
        timeout is never renewed -- and no step of run1 ends quietly: such a script
        cannot be compared.)"""
        now = self.driver.clock.now()
        ctx = Context(snap, snap.globals)
        for ev in self.driver.agent.tasks.values():
            for e in ev.stack:
                rule = e.proc.rules[e.firing.rule]
                for inh in (rule.while_, rule.until, rule.commit):
                    if inh is None or inh.min_time is None:
                        continue
                    try:
                        t = number(inh.min_time, list(e.firing.frame), ctx, "a min time")
                    except Exception:
                        continue
                    if e.firing.started + t < now - 1e-9:
                        return True
        return False

    def _lines(self, name: str, r: Round) -> tuple[list[str], bool]:
        """The round's stack as TeleoR 1.0 logs it, and whether 1.0 would log it (the stack
        or the task's waiting changed)."""
        prev = self.prev.get(name, [])
        now: list[tuple[str, int]] = []
        lines: list[str] = []
        first_new = True
        changed = False
        for depth, e in enumerate(r.stack):
            call = terms.show(e.call)
            rule = e.firing.rule + 1
            now.append((call, rule))
            if not e.new:
                lines.append(f"{call} - {rule} continued")
                continue
            changed = True
            if first_new:
                first_new = False
                same = depth < len(prev) and prev[depth] == (call, rule)
                lines.append(f"{call} - {rule} {'refired' if same else 'fired'}")
            else:
                lines.append(f"{call} - {rule} fired")
        waiting = r.waiting is not None and r.error is None
        if waiting:
            lines.append(f"wait_choice({self._awaited(name, r)})")
        if waiting != self.waiting.get(name, False) or now != prev:
            # (a stack can also shrink with nothing new: a timed sequence that moves on
            # from a procedure call to a robot action; 1.0 logs that as a change)
            changed = True
        self.waiting[name] = waiting
        self.prev[name] = now
        return lines, changed and r.error is None

    def _awaited(self, name: str, r: Round) -> str:
        """The atomic call a waiting task waits at: its stack's last firing's action."""
        if not r.stack:
            root = self.driver.agent.tasks.get(name)
            return terms.show(root.root) if root is not None else "?"
        top = r.stack[-1]
        rule = top.proc.rules[top.firing.rule]
        if not isinstance(rule.rhs, ActionsRhs) or len(rule.rhs.actions) != 1:
            return "?"
        snap = self.driver.agent.store.snapshot()
        ctx = Context(snap, snap.globals)
        built = Evaluator._action(rule, top.firing, rule.rhs.actions[0], list(top.firing.frame),
                                  ctx)
        return terms.show(built)


def _key(f: Term) -> tuple[str, int]:
    key = fact_key(f)
    assert key is not None   # (a percept that passed the percept check)
    return key


class _Ordered:
    """The model of 1.0's percept store, asked as a snapshot is (``facts(key)``)."""

    def __init__(self, order: dict[tuple[str, int], list[Term]]) -> None:
        self.order = order

    def facts(self, key: tuple[str, int]) -> list[Term]:
        return list(self.order.get(key, []))


def _keys(program: Program, kind: str) -> frozenset[tuple[str, int]]:
    from teleor.lang import ast as A
    return frozenset((it.name, len(it.params)) for it in program.ast.items
                     if isinstance(it, A.Decl) and it.kind == kind and it.params is not None)


def _zero_arity(t: Term) -> Term:
    """1.0 reads a percept written as an atom ``p`` as ``p()``."""
    t = deref(t)
    return Struct(t.name, ()) if type(t) is Atom and t.name != "[]" else t


def _update_pattern(t: Term) -> tuple[Term, Term]:
    """``gen_percept_pattern_``: the pattern (arguments not wrapped in ``!`` made
    variables) and the fact (every wrapper taken off)."""
    t = deref(t)
    if type(t) is not Struct:
        return t, t
    pat: list[Term] = []
    fact: list[Term] = []
    for a in t.args:
        a = deref(a)
        if type(a) is Struct and a.name == "!" and len(a.args) == 1:
            pat.append(a.args[0])
            fact.append(a.args[0])
        else:
            pat.append(Var())
            fact.append(a)
    return Struct(t.name, tuple(pat)), Struct(t.name, tuple(fact))


def _matches(snap: "Snapshot | _Ordered", pattern: Term, first: bool) -> list[Term]:
    """The current percepts that match ``pattern``, in the store's order."""
    key = fact_key(pattern)
    if key is None:
        return []
    out: list[Term] = []
    for fact in snap.facts(key):
        trail: list[Var] = []
        if unify(pattern, fact, trail):
            out.append(resolve(fact))
            undo(trail, 0)
            if first:
                break
        else:
            undo(trail, 0)
    return out


def _dedupe(xs: list[Term]) -> list[Term]:
    out: list[Term] = []
    for x in xs:
        if x not in out:
            out.append(x)
    return out


def _to_robot(to: Term, robot: str) -> bool:
    t = deref(to)
    text = term_text(t)
    return text == robot or text.startswith(robot + "@")
