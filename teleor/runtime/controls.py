"""From the last tuple of robot actions to the new one: the controls to send.

docs/semantics.md section 5: actions no longer present are *stopped*, new ones *started*; a
durative action whose name and resource arguments are unchanged but whose other arguments
changed (``move(4.5)`` to ``move(4.0)``) is *modified*; a change of a resource argument
(``pickup(arm1, b)`` to ``pickup(arm2, b)``) is another action: a *stop* and a *start*; a
discrete action is *done* once per new firing of the rule that asks for it (and when a
timed sequence's element that holds it starts).  ``A wait T repeat N`` sends a durative
``A`` again with a *redo* control.  Stops come first (an actuator is freed before it is
given new work), then modifications, starts, re-dos and discrete actions, each in tuple
order.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum
from typing import Mapping, Protocol, Sequence, assert_never

from teleor.logic.terms import Atom, Struct, Term, deref, term_text

Key = tuple[str, int]


class ControlKind(StrEnum):
    """What a control asks of the robot (each equal to its word, as traces write it)."""

    START = "start"
    STOP = "stop"
    MODIFY = "modify"
    DO = "do"
    REDO = "redo"


@dataclass(frozen=True)
class Control:
    """``start``/``stop``/``do``/``redo`` an action, or ``modify`` ``old`` into ``action``."""

    kind: ControlKind
    action: Term
    old: Term | None = None

    def text(self) -> str:
        if self.kind == "modify":
            assert self.old is not None
            return f"modify({term_text(self.old)}, {term_text(self.action)})"
        return f"{self.kind}({term_text(self.action)})"


class RobotInterface(Protocol):
    """What a robot (or the simulator) must accept."""

    def start(self, action: Term) -> None: ...

    def stop(self, action: Term) -> None: ...

    def modify(self, old: Term, new: Term) -> None: ...

    def do(self, action: Term) -> None: ...

    # optional: ``redo(action)``, a running durative action sent again (``wait``/``repeat``).
    # A robot without it gets ``stop(action)`` then ``start(action)`` (see :func:`send`).
    # optional: ``task_controls(task, controls)``, a task's controls of one round at once
    # (see :func:`send_for`).


def action_key(action: Term) -> Key:
    a = deref(action)
    if type(a) is Struct:
        return (a.name, len(a.args))
    if type(a) is Atom:
        return (a.name, 0)
    raise TypeError(f"not an action: {term_text(a)}")


def _identity(action: Term, resource_args: Mapping[Key, tuple[int, ...]]) -> tuple[object, ...]:
    """What makes two durative actions 'the same action': name, arity, resource arguments."""
    key = action_key(action)
    a = deref(action)
    positions = resource_args.get(key, ())
    args = a.args if type(a) is Struct else ()
    return (key, tuple(args[i] for i in positions))


def compute_controls(last: Sequence[Term], new: Sequence[Term], *,
                     discrete: frozenset[Key] = frozenset(),
                     resource_args: Mapping[Key, tuple[int, ...]] | None = None,
                     new_discrete: Sequence[Term] = (),
                     redo: Sequence[Term] = ()) -> list[Control]:
    """Controls that turn the durative actions ``last`` into ``new``.

    ``discrete`` names the discrete actions: they are never started, stopped or modified;
    those in ``new_discrete`` (the discrete actions of rule firings that are new in this
    round) are done once.  ``resource_args[key]`` lists the argument positions of an
    action that are resources (its identity together with its name).  The durative
    actions in ``redo`` that keep running are sent again (``redo``)."""
    old_dur = [a for a in last if action_key(a) not in discrete]
    new_dur = [a for a in new if action_key(a) not in discrete]
    if not new_discrete and not redo and old_dur == new_dur and (
            len(new_dur) < 2 or len({action_key(a) for a in new_dur}) == len(new_dur)):
        return []   # the same durative actions, no two of one name: nothing to send
    res = resource_args or {}
    old_by_id: dict[tuple[object, ...], Term] = {}
    for a in old_dur:
        old_by_id.setdefault(_identity(a, res), a)
    new_ids = {_identity(a, res) for a in new_dur}
    stops = [Control(ControlKind.STOP, a) for ident, a in old_by_id.items() if ident not in new_ids]
    modifies: list[Control] = []
    starts: list[Control] = []
    for a in new_dur:
        old = old_by_id.get(_identity(a, res))
        if old is None:
            starts.append(Control(ControlKind.START, a))
        elif old != a:
            modifies.append(Control(ControlKind.MODIFY, a, old))
    started = {_identity(c.action, res) for c in starts}
    redos = [Control(ControlKind.REDO, a) for a in redo if action_key(a) not in discrete
             and _identity(a, res) in new_ids and _identity(a, res) not in started]
    dos = [Control(ControlKind.DO, a) for a in new_discrete if action_key(a) in discrete]
    return stops + modifies + starts + redos + dos


def redo(robot: RobotInterface, action: Term) -> None:
    """Send a running durative action again (``wait ... repeat``): the robot's own
    ``redo(action)`` if it has one, else ``stop(action)`` then ``start(action)``."""
    own = getattr(robot, "redo", None)
    if callable(own):
        own(action)
    else:
        robot.stop(action)
        robot.start(action)


def send_for(robot: RobotInterface, controls: Sequence[Control], task: str | None) -> None:
    """A task's controls of one round, together: to ``robot.task_controls(task,
    controls)`` where the robot tells tasks apart (TeleoR 1.0's robot interface takes
    each task's whole action list, ``actions(Task, List)``), else one by one."""
    own = getattr(robot, "task_controls", None) if task is not None else None
    if callable(own):
        own(task, controls)
    else:
        send(robot, controls)


def send(robot: RobotInterface, controls: Sequence[Control]) -> None:
    for c in controls:
        match c.kind:
            case ControlKind.START:
                robot.start(c.action)
            case ControlKind.STOP:
                robot.stop(c.action)
            case ControlKind.MODIFY:
                assert c.old is not None
                robot.modify(c.old, c.action)
            case ControlKind.DO:
                robot.do(c.action)
            case ControlKind.REDO:
                redo(robot, c.action)
            case _:
                assert_never(c.kind)
