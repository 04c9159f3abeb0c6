"""The runtime's one access to the logic engine's search state.

Every question the runtime asks the engine -- a TeleoR rule's head and guard, a
``while``/``until`` condition, an action rule's head and guard, a ``forall`` action's
condition -- goes through :func:`first_answer`, :func:`holds` or :func:`all_answers`, which
hand it to the engine's own calls (:mod:`teleor.logic.context`: ``Database.first``,
``Database.holds``), which leave the context's trail and depth as they found them.  (A
suspended action sequence's own context is reset when it resumes:
:mod:`teleor.runtime.sequences`.)
"""

from __future__ import annotations

from typing import Any

from teleor.logic import context as engine
from teleor.logic.compile import ArgsFn, Context, Goal
from teleor.logic.terms import Term

NO_ARGS: tuple[Term, ...] = ()
_first = engine.first_answer


def first_answer(ctx: Context, frame: list[Any], goal: Goal | None,
                 match: ArgsFn | None = None, args: tuple[Term, ...] = NO_ARGS
                 ) -> list[Any] | None:
    """The first answer to "``match`` the head with ``args``, then ``goal``" in ``frame``
    (either may be absent), as a copy of the frame with every binding resolved; ``None``
    when there is none.  ``frame`` is worked in (its free slots get variables); the trail is
    undone and the depth restored before returning."""
    return _first(goal, frame, ctx, None, match, args, False)


def holds(ctx: Context, frame: list[Any], goal: Goal) -> bool:
    """Does ``goal`` have an answer in (a copy of) ``frame``?"""
    return engine.holds(goal, frame, ctx)


def all_answers(ctx: Context, frame: list[Any], goal: Goal) -> list[list[Any]]:
    """Every answer of ``goal`` in ``frame``, in order, each as a resolved copy of the frame;
    the trail undone and the depth restored afterwards."""
    return engine.all_answers(goal, frame, ctx)
