"""An embedded agent: TeleoR 1.0's ``start_embedded_agent(Secs)``.

An embedded agent has no robot process: the program itself reads the sensors and drives the
devices.  Every ``Secs`` seconds the program's ``poll_sensors(Percepts)`` action gives the
percepts, a full batch (the ``all`` convention); whenever a task's robotic actions change,
the program's ``control_device(Old, New)`` action is called with the task's previous and new
action lists (TeleoR 1.0 sends each task's ``actions(Task, New)`` to its embedded thread,
which calls ``control_device`` with the list it had before).  Both are action rules the
program defines (1.0 declares them: ``poll_sensors(?list(tel_percept_term))``,
``control_device(!list(!tel_action_term), !list(tel_action_term))``).

:class:`Embedded` does this over a :class:`~teleor.runtime.driver.Driver`, on the driver's
clock: :meth:`Embedded.poll` at each period (a real-time caller calls it every ``period``
seconds; a test or a replay calls it at the times it chooses).  ``start_embedded_agent``
itself is an entry action: the action records the request (``("embedded_agent", None,
Secs)`` among the round's task requests) and the command that runs the entry makes the
:class:`Embedded` (:func:`embedded_request`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from teleor.logic.builtins import EvalError
from teleor.logic.terms import (Struct, Term, Var, deref, list_items, make_list, resolve,
                                term_text)
from teleor.runtime.action_runner import run_action_values
from teleor.runtime.rounds import NoRuleApplies, Round, TaskError

if TYPE_CHECKING:
    from teleor.runtime.driver import Driver


def embedded_request(r: Round) -> float | None:
    """The seconds between polls asked for by ``start_embedded_agent(Secs)`` in a round of
    actions (an entry action's), or None."""
    for kind, _, secs in r.tasks:
        if kind == "embedded_agent":
            value = deref(secs) if secs is not None else None
            if isinstance(value, (int, float)):
                return float(value)
    return None


class Embedded:
    """The program's own poll_sensors and control_device hooks as the agent's robot."""

    def __init__(self, driver: "Driver", period: float) -> None:
        if period <= 0:
            raise ValueError(f"the polling period must be positive, not {period}")
        self.driver = driver
        self.period = period
        self.next_poll = driver.clock.now()
        self.output: list[str] = []          # what the hooks wrote
        self.faults: list[str] = []          # hook faults, in the program's terms
        self._actions: dict[str, list[Term]] = {}

    def _hook(self, call: Term) -> tuple[Term, ...] | None:
        """Run a hook against the agent's beliefs; its updates and messages carried out;
        the values of its `?` arguments (None if it failed)."""
        d = self.driver
        snap = d.agent.store.snapshot()
        try:
            out, values = run_action_values(d.program, call, snap, dict(snap.globals))
        except (NoRuleApplies, TaskError, EvalError) as err:
            self.faults.append(f"{term_text(resolve(call))}: {err.message}")
            return None
        self.output += out.output
        for msg, to in out.messages:
            d.router.send(msg, to, d.me)
        if out.remember or out.forget:
            d.remember(out.remember, forget=out.forget)
        return values if values is not None else ()

    def poll(self, time: float | None = None) -> list[Term] | None:
        """Poll the sensors now (or at ``time``): ``poll_sensors(Ps)``'s percepts are the
        agent's new percept batch; then ``control_device`` for each task whose actions
        changed.  The percepts given, or None if the hook failed."""
        d = self.driver
        now = d.at(time)
        self.next_poll = now + self.period
        values = self._hook(Struct("poll_sensors", (Var("Percepts"),)))
        if values is None:
            return None
        given = values[0] if values else Var("Percepts")
        got = list_items(resolve(given))
        if got is None:
            self.faults.append(f"poll_sensors gave `{term_text(resolve(given))}`, not a list "
                               "of percepts")
            return None
        d.percepts(got, time=now)
        self.controls()
        return got

    def controls(self) -> None:
        """``control_device(Old, New)`` for each task whose robotic actions changed."""
        d = self.driver
        for name in sorted(d.agent.tasks):
            r = d.last.get(name)
            if r is None:
                continue
            new = [resolve(a) for a in r.actions]
            old = self._actions.get(name, [])
            if [term_text(a) for a in new] == [term_text(a) for a in old]:
                continue
            self._actions[name] = new
            self._hook(Struct("control_device", (make_list(old), make_list(new))))
        for gone in set(self._actions) - set(d.agent.tasks):
            old = self._actions.pop(gone)
            if old:
                self._hook(Struct("control_device", (make_list(old), make_list([]))))

    def due(self, now: float) -> bool:
        """Is a poll due at ``now``?"""
        return now + 1e-9 >= self.next_poll

