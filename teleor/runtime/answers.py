"""The runtime's one access to the logic engine's search state.

Every question the runtime asks the engine -- a TeleoR rule's head and guard, a
``while``/``until`` condition, an action rule's head and guard, a ``forall`` action's
condition -- goes through :func:`first_answer` or :func:`all_answers`: they alone touch the
context's trail and depth, and leave both as they found them.  (Lane logic's engine offers a
"first answer" call of its own; :func:`first_answer`'s body is the one place to swap for it.)
"""

from __future__ import annotations

from typing import Any

from teleor.logic.compile import ArgsFn, Context, Goal
from teleor.logic.terms import Term, resolve, undo

NO_ARGS: tuple[Term, ...] = ()


def first_answer(ctx: Context, frame: list[Any], goal: Goal | None,
                 match: ArgsFn | None = None, args: tuple[Term, ...] = NO_ARGS
                 ) -> list[Any] | None:
    """The first answer to "``match`` the head with ``args``, then ``goal``" in ``frame``
    (either may be absent), as a copy of the frame with every binding resolved; ``None``
    when there is none.  ``frame`` is worked in (its free slots get variables); the trail is
    undone and the depth restored before returning."""
    trail = ctx.trail
    mark = len(trail)
    depth = ctx.depth
    try:
        if match is not None and not match(args, frame, trail, ctx):
            return None
        if goal is not None:
            for _ in goal(frame, ctx):
                break
            else:
                return None
        return [None if v is None else resolve(v) for v in frame]
    finally:
        if len(trail) > mark:
            undo(trail, mark)
        ctx.depth = depth


def holds(ctx: Context, frame: list[Any], goal: Goal) -> bool:
    """Does ``goal`` have an answer in (a copy of) ``frame``?"""
    return first_answer(ctx, list(frame), goal) is not None


def all_answers(ctx: Context, frame: list[Any], goal: Goal) -> list[list[Any]]:
    """Every answer of ``goal`` in ``frame``, in order, each as a resolved copy of the frame;
    the trail undone and the depth restored afterwards."""
    trail = ctx.trail
    mark = len(trail)
    depth = ctx.depth
    try:
        return [[None if v is None else resolve(v) for v in frame] for _ in goal(frame, ctx)]
    finally:
        undo(trail, mark)
        ctx.depth = depth
