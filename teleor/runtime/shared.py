"""Guard answers shared by the tasks of one update.

In a multi-task agent every task of an update is evaluated against the same BeliefStore
snapshot and the same globals, so a rule's guard asked with the same (ground) call
arguments has the same first answer in every task: the agent hands its evaluators one
:class:`GuardMemo` per update, and each distinct (rule, arguments) is solved once.  Only
the rules of procedures whose guards are *pure* are shared: everything they can read
(followed through relation and function definitions, as for step 7) is known, and none of
it is a built-in whose value is not a function of the beliefs -- the clock, random
numbers, or a function applied through a term (``map``/``filter``).  A guard that raises
is not remembered (the next task asks it again and meets the same fault).
"""

from __future__ import annotations

from operator import is_
from typing import Any, Mapping, Sequence

from teleor.logic.terms import Term, is_ground, same_pairs

Key = tuple[str, int]

IMPURE: frozenset[Key] = frozenset({
    ("now", 0), ("exec_time", 0), ("start_time", 0), ("random_num", 0), ("random_int", 2),
    ("map", 2), ("filter", 2), ("filter_map", 3), ("sort", 3), ("transform_subterms", 3),
    ("collect_simple_terms", 4), ("this_task_name", 1), ("this_thread_name", 1),
    ("hash_table_lookup", 3), ("hash_table_search", 3), ("writeDebug", 1)})
"""Built-ins whose value is not a function of the beliefs and globals (the clock, random
numbers, the task asking, the hash tables, a write), or that call a relation or function
named by a term (what it reads is not followed)."""

MISSING: Any = object()
"""Not (yet) in a memo's table."""

Answer = tuple[tuple[Any, ...], tuple[Any, ...], tuple[Term, ...]] | None
"""A rule's first answer for some arguments: (frame, instance, computed values), or None
when the guard has no answer."""


def same_terms(a: Sequence[Any], b: Sequence[Any]) -> bool:
    """Are two tuples (or lists) of terms the same, types included (``1`` and ``1.0`` are equal as
    dict keys, but do not unify) and the sign of a zero too (``-0.0`` and ``0.0`` are
    equal numbers, but an action sent one must not be sent the other)?  Elements that are
    one object are not looked into."""
    if len(a) != len(b):
        return False
    return all(map(is_, a, b)) or same_pairs(list(zip(a, b)), signed_zero=True)


def pure(reads: frozenset[Key] | None) -> bool:
    """Are a procedure's guards a function of the beliefs and globals alone?"""
    return reads is not None and reads.isdisjoint(IMPURE)


class GuardMemo:
    """One update's shared guard answers: valid for the very snapshot (and globals
    mapping) it was made for, and only for it."""

    __slots__ = ("facts", "globals", "answers", "calls", "conds", "actions", "hits")

    def __init__(self, facts: object, globals_: Mapping[str, int | float] | None) -> None:
        self.facts = facts
        self.globals = globals_
        # (rule, canonical arguments) -> the rule's answer (the evaluator reads and writes it)
        self.answers: dict[tuple[int, tuple[Term, ...]], Answer] = {}
        self.calls: dict[tuple[Term, ...], tuple[Term, ...] | None] = {}
        # (condition, frame) -> (the frame, does it hold); (rule, frame, computed values) ->
        # (the frame and values, the actions); a hit is used only if the frame is the same
        # types included (:func:`same_terms`)
        self.conds: dict[tuple[int, tuple[Any, ...]], tuple[tuple[Any, ...], bool]] = {}
        self.actions: dict[tuple[int, tuple[Any, ...], tuple[Term, ...]],
                           tuple[tuple[Any, ...], list[Term]]] = {}
        self.hits = 0     # rule answers found here (asked by an earlier task)

    def valid(self, facts: object, globals_: Mapping[str, int | float] | None) -> bool:
        return facts is self.facts and globals_ is self.globals

    def canon(self, args: tuple[Term, ...], ground: bool = False
              ) -> tuple[Term, ...] | None:
        """The one tuple of this update equal to a call's arguments, or None when they are
        not ground (a variable in them could be bound otherwise next time: not shared).
        The tasks' calls are equal terms built apart, so each rule's lookup would compare
        them deeply; with the one tuple it compares them by identity.  ``ground``: the
        caller knows the arguments are ground."""
        calls = self.calls
        if args in calls:
            out = calls[args]
            # an equal key of other number types (1 for 1.0) is another call: not shared
            return out if out is None or out is args or same_terms(out, args) else None
        out = calls[args] = args if ground or all(is_ground(a) for a in args) else None
        return out
