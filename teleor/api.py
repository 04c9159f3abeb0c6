"""The Python API at its boundary: facts and calls in, actions out.

What a user hands the agent (percept facts, task calls, messages) may be program text
(``"on(1, table1)"``) or terms; each is read and checked where it is handed over, so a
fact that does not parse, is not ground, or does not fit a declared percept raises
:class:`ValueError` naming the fact and the reason -- or, for :class:`RealTimeAgent` given
an ``on_rejected`` callback, is reported to it and counted (:attr:`RealTimeAgent.rejected`)
while the rest of the batch goes on.  Nothing is dropped silently.

What the agent hands a robot are :class:`Action` objects: ``.name`` (a ``str``), ``.args``
(Python values: numbers as ``int``/``float``, atoms and strings as ``str``, lists as
``list``, tuples as ``tuple``, compound terms as :class:`Compound`), and ``str(action)`` in
program syntax (``pickup(arm1, 2, table1)``).

:class:`Agent` runs the multi-task agent on a simulated clock, stepped by the caller;
:class:`RealTimeAgent` runs it on its own thread, on the wall clock.  Both read only
properties for what they report (``time``, ``state``, ``failed``, ``tasks``, and for the
real-time agent ``errors`` and ``rejected``); everything that does something is a method.
The evaluation itself is :mod:`teleor.runtime` (the agent, the arbiter, the replay).
"""

from __future__ import annotations

from typing import Any, Callable, Iterable, Protocol, Sequence, Union

from teleor.diagnostics import DiagnosticError
from teleor.logic.builtins import EvalError
from teleor.logic.terms import CONS, NIL, TUPLE, Atom, Struct, Term, Var, deref, is_ground, \
    term_text
from teleor.runtime.beliefs import BeliefStore
from teleor.runtime.controls import Control, ControlKind
from teleor.runtime.evaluator import Program
from teleor.runtime.task_types import task_call_problem

Fact = Union[str, Term, "Compound"]
"""A fact, a call or a message as a user may give it: program text, a term, or a Compound."""


class Compound:
    """A compound term read as Python: ``name``, ``args`` (Python values), ``str()`` in
    program syntax; ``term`` is the term itself.  Equal when the terms are equal."""

    __slots__ = ("term", "name", "args")

    def __init__(self, term: Term) -> None:
        t = deref(term)
        self.term: Term = t
        if type(t) is Struct:
            self.name: str = t.name
            self.args: tuple[Any, ...] = tuple(python_value(a) for a in t.args)
        elif type(t) is Atom:
            self.name, self.args = t.name, ()
        else:
            raise TypeError(f"not a compound term or atom: {term_text(t)}")

    def __str__(self) -> str:
        return term_text(self.term)

    def __repr__(self) -> str:
        return f"{type(self).__name__}({term_text(self.term)!r})"

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Compound) and other.term == self.term

    def __hash__(self) -> int:
        return hash(self.term)


class Action(Compound):
    """A robot action, as :class:`Robot` methods receive it: ``action.name``,
    ``action.args``, ``str(action)``."""

    __slots__ = ()


def python_value(term: Term) -> Any:
    """A term as a Python value: numbers stay numbers, atoms and strings become ``str``,
    lists ``list``, tuples ``tuple``, other compound terms :class:`Compound`."""
    t = deref(term)
    if type(t) in (int, float, str):
        return t
    if type(t) is Atom:
        return "[]" if t is NIL else t.name
    if type(t) is Struct:
        if t.name == CONS and len(t.args) == 2:
            items: list[Any] = []
            cur: Term = t
            while type(cur) is Struct and cur.name == CONS and len(cur.args) == 2:
                items.append(python_value(cur.args[0]))
                cur = deref(cur.args[1])
            if deref(cur) == NIL:
                return items
            return Compound(t)              # a list with an open or odd tail
        if t.name == TUPLE:
            return tuple(python_value(a) for a in t.args)
        return Compound(t)
    if type(t) is Var:
        return term_text(t)               # unbound (only in a removal pattern): its name
    return t


class Robot(Protocol):
    """What a robot must accept: the controls of the agent, each with :class:`Action`s."""

    def start(self, action: Action) -> None: ...

    def stop(self, action: Action) -> None: ...

    def modify(self, old: Action, new: Action) -> None: ...

    def do(self, action: Action) -> None: ...


class Command:
    """One control sent to the robot: ``kind`` (``start``, ``stop``, ``modify``, ``do``,
    ``redo``),
    ``action`` (for ``modify`` the new action) and ``old`` (for ``modify``, else None);
    ``str()`` as the trace writes it (``modify(move(0.8), move(0.4))``)."""

    __slots__ = ("kind", "action", "old")

    def __init__(self, control: Control) -> None:
        self.kind: str = control.kind
        self.action = Action(control.action)
        self.old = None if control.old is None else Action(control.old)

    def __str__(self) -> str:
        if self.old is not None:
            return f"{self.kind}({self.old}, {self.action})"
        return f"{self.kind}({self.action})"

    def __repr__(self) -> str:
        return f"Command({str(self)!r})"

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Command) and str(other) == str(self)

    def __hash__(self) -> int:
        return hash(str(self))


class Reader:
    """Reads facts, calls and messages given as text or terms against one program."""

    CACHE = 4096
    """Texts of ground terms remembered (a sensor sends the same facts again and again)."""

    def __init__(self, program: Program) -> None:
        self.program = program
        self.store = BeliefStore(program.ast)   # only its declarations are used: checking
        self._read: dict[str, Term] = {}

    def term(self, given: Fact, what: str) -> Term:
        """``given`` as a term; ValueError naming it if it does not parse or evaluate."""
        if isinstance(given, Compound):
            return given.term
        if isinstance(given, str):
            known = self._read.get(given)
            if known is not None:
                return known
            from teleor.logic.ground import parse_term, term_of
            try:
                term = term_of(parse_term(given, "<" + what + ">"), self.program.db)
            except DiagnosticError as err:
                raise ValueError(f"{what} `{given}` does not parse: "
                                 f"{err.diagnostics[0].message}") from None
            except EvalError as err:
                raise ValueError(f"{what} `{given}` cannot be evaluated: {err.message}") from None
            if is_ground(term):                  # a ground term is never bound: share it
                if len(self._read) >= self.CACHE:
                    self._read.clear()
                self._read[given] = term
            return term
        if isinstance(given, (Atom, Struct, Var, int, float)) and not isinstance(given, bool):
            return given
        raise ValueError(f"{what} {given!r} is neither program text nor a term "
                         f"(a {type(given).__name__})")

    def percept(self, given: Fact) -> Term:
        """A percept fact: parsed, ground, and fitting a declared percept's types."""
        fact = self.term(given, "percept")
        why = self.store.check_percept(fact)
        if why is not None:
            raise ValueError(f"percept `{_text(given)}` refused: {why}")
        return fact

    def pattern(self, given: Fact) -> Term:
        """A percept to remove: may have variables (every matching fact goes)."""
        fact = self.term(given, "percept")
        t = deref(fact)
        key = (t.name, len(t.args)) if type(t) is Struct else (
            (t.name, 0) if type(t) is Atom else None)
        if key is None:
            raise ValueError(f"percept `{_text(given)}` refused: a percept must be an atom "
                             "or a compound term")
        decls = self.store.percept_decls
        if decls and key not in decls:
            names = ", ".join(sorted(f"{k[0]}/{k[1]}" for k in decls))
            raise ValueError(f"percept `{_text(given)}` refused: {key[0]}/{key[1]} is not a "
                             f"declared percept (declared: {names})")
        return fact

    def call(self, given: Fact) -> Term:
        """A task's start call: a ground call of one of the program's procedures."""
        call = self.term(given, "task call")
        if not is_ground(call) or not self.program.is_procedure_call(call):
            raise ValueError(f"task call `{_text(given)}` refused: it is not a ground call of "
                             "a procedure of the program")
        why = task_call_problem(self.program, call)
        if why is not None:
            raise ValueError(f"task call refused: {why}")
        return call

    def message(self, given: Fact, what: str = "message") -> Term:
        msg = self.term(given, what)
        if not is_ground(msg):
            raise ValueError(f"{what} `{_text(given)}` refused: it is not ground")
        return msg

    def batch(self, facts: Iterable[Fact],
              on_rejected: Callable[[str, str], None] | None = None,
              pattern: bool = False) -> tuple[list[Term], int]:
        """Every fact of a batch read; the first bad one raises ValueError, or, with
        ``on_rejected``, each bad one is reported as ``on_rejected(fact, reason)`` and
        left out.  Returns the facts and how many were rejected."""
        if isinstance(facts, (str, Compound, Atom, Struct)):
            raise ValueError(f"percepts come as a list of facts, not one fact "
                             f"(`{_text(facts)}`): write [{_text(facts)!r}]")
        try:
            items = list(facts)
        except TypeError:
            raise ValueError(f"percepts come as a list of facts, not {facts!r}") from None
        out: list[Term] = []
        rejected = 0
        for f in items:
            try:
                out.append(self.pattern(f) if pattern else self.percept(f))
            except ValueError as err:
                if on_rejected is None:
                    raise
                rejected += 1
                on_rejected(_text(f), str(err))
        return out, rejected


def _text(given: object) -> str:
    if isinstance(given, str):
        return given
    if isinstance(given, Compound):
        return str(given)
    try:
        return term_text(given)  # type: ignore[arg-type]
    except Exception:  # not a term at all: say what it is
        return repr(given)


class _ActionRobot:
    """The runtime's robot interface (terms) in front of a user's :class:`Robot`."""

    def __init__(self, robot: Robot, sent: list[Command] | None = None) -> None:
        self.robot = robot
        self.sent = sent

    def _note(self, kind: str, action: Term, old: Term | None = None) -> None:
        if self.sent is not None:
            self.sent.append(Command(Control(ControlKind(kind), action, old)))

    def start(self, action: Term) -> None:
        self._note("start", action)
        self.robot.start(Action(action))

    def stop(self, action: Term) -> None:
        self._note("stop", action)
        self.robot.stop(Action(action))

    def modify(self, old: Term, new: Term) -> None:
        self._note("modify", new, old)
        self.robot.modify(Action(old), Action(new))

    def do(self, action: Term) -> None:
        self._note("do", action)
        self.robot.do(Action(action))

    def redo(self, action: Term) -> None:
        """A running action sent again (``wait ... repeat``): the robot's own ``redo`` if
        it has one, else ``stop`` then ``start``."""
        self._note("redo", action)
        own = getattr(self.robot, "redo", None)
        if callable(own):
            own(Action(action))
        else:
            self.robot.stop(Action(action))
            self.robot.start(Action(action))


class _NoRobot:
    def start(self, action: Action) -> None:
        return None

    def stop(self, action: Action) -> None:
        return None

    def modify(self, old: Action, new: Action) -> None:
        return None

    def do(self, action: Action) -> None:
        return None


def _tasks(reader: Reader, tasks: Iterable[tuple[str, Fact]]) -> list[tuple[str, Term]]:
    return [(name, reader.call(call)) for name, call in tasks]


class Agent:
    """The multi-task agent on a simulated clock, stepped by the caller (tests, replays,
    simulators).  Each of :meth:`percepts`, :meth:`update`, :meth:`message` and
    :meth:`advance` first runs the timers that fall due before its ``time``, then handles
    its input as one round of every task, sends the controls to ``robot`` (if given) and
    returns them as :class:`Command`s."""

    def __init__(self, program: Program, robot: Robot | None = None,
                 tasks: Iterable[tuple[str, Fact]] = (), *, trace: Any = None,
                 step7: bool = True, monitor: bool = True) -> None:
        from teleor.runtime.driver import Driver
        from teleor.runtime.trace import NullSink
        self.program = program
        self._reader = Reader(program)
        self._sent: list[Command] = []
        self._replay = Driver(program, _tasks(self._reader, tasks),
                              trace if trace is not None else NullSink(), step7=step7,
                              robot=_ActionRobot(robot or _NoRobot(), self._sent),
                              monitor=monitor)

    # -- what it reports
    @property
    def time(self) -> float:
        return self._replay.clock.now()

    @property
    def state(self) -> dict[str, dict[str, object]]:
        """Per task: arbiter status, held and awaited resources, place in the wait order."""
        return self._replay.agent.state()

    @property
    def failed(self) -> dict[str, str]:
        """Tasks that failed, with the reason (their resources were released)."""
        return dict(self._replay.failed)

    @property
    def tasks(self) -> dict[str, str]:
        """The running tasks: name to start call, in program syntax."""
        return {n: term_text(ev.root) for n, ev in self._replay.agent.tasks.items()}

    @property
    def wakeup(self) -> float | None:
        """When the next timer falls due (``min`` times, timed steps, ``wait``), or None."""
        return self._replay.wakeup

    @property
    def runtime(self) -> Any:
        """The :class:`teleor.runtime.agent.Agent` behind this boundary (its arbiter, its
        BeliefStore), for tools that need the engine itself."""
        return self._replay.agent

    @property
    def store(self) -> Any:
        """The agent's BeliefStore (read its ``snapshot()``)."""
        return self._replay.agent.store

    def step(self, now: float, change: Any = None) -> Any:
        """One bare round of every task at ``now`` after a BeliefStore update made by the
        caller (``agent.store.apply(...)``): the engine's own step, returning its
        :class:`~teleor.runtime.agent.AgentRound`; no timers, no trace, nothing sent to
        the robot.  :meth:`percepts` and the other methods do all of that."""
        return self._replay.agent.step(now, change)

    # -- what it does
    def start_task(self, name: str, call: Fact) -> None:
        term = self._reader.call(call)
        if name in self._replay.agent.tasks:
            raise ValueError(f"a task named {name} exists already")
        self._replay.start_task(name, term)

    def kill_task(self, name: str) -> list[Command]:
        """End a task: its robot actions are stopped and its resources released."""
        if name not in self._replay.agent.tasks:
            raise ValueError(f"no task named {name}")
        mark = len(self._sent)
        self._replay.kill_task(name)
        return self._sent[mark:]

    def percepts(self, facts: Iterable[Fact], time: float | None = None) -> list[Command]:
        """A full percept batch: these facts replace every percept."""
        terms, _ = self._reader.batch(facts)
        return self._feed("percepts", time, facts=terms)

    def update(self, add: Iterable[Fact] = (), remove: Iterable[Fact] = (),
               time: float | None = None) -> list[Command]:
        """A percept batch of changes: ``add`` these facts, ``remove`` those (patterns)."""
        added, _ = self._reader.batch(add)
        removed, _ = self._reader.batch(remove, pattern=True)
        return self._feed("delta", time, facts=added, remove=removed)

    def message(self, msg: Fact, sender: Fact, time: float | None = None) -> list[Command]:
        """A message: the program's ``handle_message(Msg, From)`` decides what it means."""
        return self._feed("message", time, message=self._reader.message(msg),
                          sender=self._reader.message(sender, "sender"))

    def advance(self, time: float) -> list[Command]:
        """Let time pass up to ``time``: the timers that fall due run."""
        return self._feed("time", time)

    def _feed(self, kind: str, time: float | None, facts: Sequence[Term] = (),
              remove: Sequence[Term] = (), message: Term | None = None,
              sender: Term | None = None) -> list[Command]:
        t = self.time if time is None else float(time)
        if t < self.time:
            raise ValueError(f"time goes back: {t} after {self.time}")
        mark = len(self._sent)
        drv = self._replay
        if kind == "percepts":
            drv.percepts(facts, t)
        elif kind == "delta":
            drv.update(facts, remove, t)
        elif kind == "message":
            assert message is not None and sender is not None
            drv.message(message, sender, t)
        else:
            drv.advance(t)
        return self._sent[mark:]


class RealTimeAgent:
    """The agent on its own thread and the wall clock (:class:`teleor.runtime.realtime.
    RealTimeAgent` behind this boundary).  :meth:`percepts`, :meth:`update`,
    :meth:`message`, :meth:`start_task` and :meth:`kill_task` may be called from any
    thread; they read and check their input in the caller's thread and only queue work.

    A bad percept raises ValueError in the caller (and nothing of its batch is queued),
    unless ``on_rejected`` is given: then it is called as ``on_rejected(fact, reason)``
    for each bad fact (in the caller's thread), :attr:`rejected` counts them, and the
    batch's other facts go on.  A robot that raises is recorded in :attr:`errors`."""

    def __init__(self, program: Program, robot: Robot, tasks: Iterable[tuple[str, Fact]] = (),
                 *, on_rejected: Callable[[str, str], None] | None = None, trace: Any = None,
                 clock: Any = None, step7: bool = True, monitor: bool = False) -> None:
        from teleor.runtime.realtime import RealTimeAgent as _Core
        self.program = program
        self._reader = Reader(program)
        self.on_rejected = on_rejected
        self._rejected = 0
        self._core = _Core(program, _ActionRobot(robot), _tasks(self._reader, tasks),
                           sink=trace, clock=clock, step7=step7, monitor=monitor)

    # -- what it reports
    @property
    def state(self) -> dict[str, dict[str, object]]:
        return self._core.state()

    @property
    def failed(self) -> dict[str, str]:
        return self._core.failed

    @property
    def errors(self) -> list[str]:
        """Faults reported while running: a robot that raised, a hook that failed."""
        return list(self._core.errors)

    @property
    def rejected(self) -> int:
        """How many percept facts were refused and reported to ``on_rejected``."""
        return self._rejected

    @property
    def rounds(self) -> int:
        return self._core.rounds

    @property
    def tasks(self) -> dict[str, str]:
        return {n: term_text(ev.root) for n, ev in self._core.replay.agent.tasks.items()}

    # -- what it does
    def start(self) -> "RealTimeAgent":
        self._core.start()
        return self

    def stop(self, timeout: float = 5.0) -> None:
        self._core.stop(timeout)

    def wait_idle(self, timeout: float = 5.0) -> bool:
        """Block until everything queued so far has been handled."""
        return self._core.wait_idle(timeout)

    def _batch(self, facts: Iterable[Fact], pattern: bool = False) -> list[Term]:
        terms, bad = self._reader.batch(facts, self.on_rejected, pattern)
        self._rejected += bad
        return terms

    def percepts(self, facts: Iterable[Fact]) -> None:
        """A full percept batch: these facts replace every percept."""
        self._core.percepts(self._batch(facts))

    def update(self, add: Iterable[Fact] = (), remove: Iterable[Fact] = ()) -> None:
        """A percept batch of changes."""
        added = self._batch(add)
        self._core.update(added, self._batch(remove, pattern=True))

    def message(self, msg: Fact, sender: Fact) -> None:
        self._core.message(self._reader.message(msg), self._reader.message(sender, "sender"))

    def start_task(self, name: str, call: Fact) -> None:
        self._core.start_task(name, self._reader.call(call))

    def kill_task(self, name: str) -> None:
        self._core.kill_task(name)
