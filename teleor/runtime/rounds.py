"""What one task keeps between rounds (its firings) and what one round produces.

The data that crosses from the evaluator (:mod:`teleor.runtime.evaluator`) to the drivers
(``replay``, ``agent``, ``trace``): a :class:`Round` per evaluation round, the fired stack as
:class:`Entry` / :class:`Firing` records, and a :class:`TaskError` when the round failed.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Sequence

from teleor.logic.terms import Term, Var, deref, term_text
from teleor.runtime.controls import Control

if TYPE_CHECKING:
    from teleor.runtime.rules import ProcC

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


class NoRuleApplies(TaskError):
    """An action rule (a hook such as ``handle_message``) has no rule for its arguments.
    Raised where the action runner finds it (never recognised by an error message's text);
    a round that meets it fails with its code, ``eval-error``, as any fault in an action."""


@dataclass(slots=True)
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


@dataclass(slots=True)
class Entry:
    call: Term
    proc: "ProcC"
    firing: Firing
    new: bool


@dataclass(slots=True)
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
    expiring: list[tuple[Term, float]] = field(default_factory=list)
    # remember_for(Facts, Secs): each fact with the seconds after which the driver forgets it
    # ("start", Call, Name or None) and ("kill", None, Name): for the multi-task agent
    running: list[Term] = field(default_factory=list)
    # the robot actions running for the task after the round: its durative actions, and
    # the discrete actions done in it (what the safety monitor checks against the holds)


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
