"""One inference's state (:class:`Context`), the goal protocol, and the depth limits.

A compiled goal is ``goal(frame, ctx) -> iterable``: each iteration is one answer, its
bindings on ``ctx.trail``; a goal undoes its own bindings when it is exhausted.  Whoever
abandons a goal early (negation, ``once``, a commit, :func:`first_answer`) undoes the trail
to its mark and restores ``ctx.depth``.
"""

from __future__ import annotations

import time
from types import MappingProxyType
from typing import TYPE_CHECKING, Any, Callable, Iterable, Mapping

from teleor.logic.builtins import EvalError
from teleor.logic.terms import Term, Var, resolve, undo

if TYPE_CHECKING:
    from teleor.logic.facttable import FactTable

ArgsFn = Callable[[tuple[Term, ...], list[Any], list[Var], "Context"], bool]

Goal = Callable[[list[Any], "Context"], Iterable[None]]
Key = tuple[str, int]
FactSource = Mapping[Key, "FactTable"]

MAX_DEPTH = 2000
"""Relation calls nested deeper than this raise ``EvalError`` (runaway recursion).  Search
nests one Python generator per call level (a conjunction adds none), so the interpreter's
recursion limit is raised to RECURSION_LIMIT; that limit is kept low enough that Python
raises RecursionError (reported by callers as :func:`too_deep`) before the C stack of an
8 MiB thread could overflow."""
RECURSION_LIMIT = 18_000

NO_GLOBALS: Mapping[str, int | float] = MappingProxyType({})
"""The globals of a context given none (read only: a context never writes them)."""

ONE = (None,)
NONE: tuple[()] = ()


def too_deep() -> EvalError:
    return EvalError("calls nested too deeply for the interpreter's stack: runaway recursion?")


class Context:
    """One inference: the trail, the facts to query, the global numbers."""

    __slots__ = ("facts", "globals", "trail", "depth", "clock", "start", "task")

    def __init__(self, facts: FactSource, globals: Mapping[str, int | float] | None = None,
                 clock: Callable[[], float] | None = None) -> None:
        self.facts = facts
        self.globals = globals if globals is not None else NO_GLOBALS
        self.trail: list[Var] = []
        self.depth = 0
        self.clock = clock          # the agent's clock for now(); wall time when not given
        self.start = 0.0
        self.task: str | None = None  # the task whose evaluation this is (this_task_name)

    def now(self) -> float:
        return self.clock() if self.clock is not None else time.time()


def first_answer(goal: Goal | None, frame: list[Any], ctx: Context, size: int | None = None,
                 match: ArgsFn | None = None, args: tuple[Term, ...] = (),
                 copy: bool = True) -> list[Any] | None:
    """The first answer to "``match`` the head with ``args``, then ``goal``" (either may be
    absent) in ``frame`` -- a copy of it unless ``copy=False``, extended with unset slots to
    ``size``: that frame with every slot's value resolved (unset slots stay ``None``), or
    ``None`` when there is no answer.  Either way the trail is undone to where it was and
    ``ctx.depth`` restored, so the caller's bindings and depth are as before the call."""
    work = list(frame) if copy else frame
    if size is not None and size > len(work):
        work.extend([None] * (size - len(work)))
    trail = ctx.trail
    mark = len(trail)
    depth = ctx.depth
    try:
        if match is not None and not match(args, work, trail, ctx):
            return None
        if goal is not None:
            for _ in goal(work, ctx):
                break
            else:
                return None
        return [resolve(v) if v is not None else None for v in work]
    finally:
        if len(trail) > mark:
            undo(trail, mark)
        ctx.depth = depth


def holds(goal: Goal, frame: list[Any], ctx: Context) -> bool:
    """Has ``goal`` (run on a copy of ``frame``) an answer?  Trail and depth restored."""
    work = list(frame)
    trail = ctx.trail
    mark = len(trail)
    depth = ctx.depth
    try:
        for _ in goal(work, ctx):
            return True
        return False
    finally:
        undo(trail, mark)
        ctx.depth = depth


def all_answers(goal: Goal, frame: list[Any], ctx: Context) -> list[list[Any]]:
    """Every answer of ``goal`` worked in ``frame``, in order, each a resolved copy of the
    frame; the trail undone and ``ctx.depth`` restored afterwards."""
    trail = ctx.trail
    mark = len(trail)
    depth = ctx.depth
    try:
        return [[None if v is None else resolve(v) for v in frame] for _ in goal(frame, ctx)]
    finally:
        undo(trail, mark)
        ctx.depth = depth
