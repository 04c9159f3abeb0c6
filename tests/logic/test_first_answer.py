"""The engine's "first answer" calls (``Database.first`` / ``Database.holds``): the first
answer's resolved frame (or None), with the trail undone and the depth put back, whatever
the goal did, and nothing of the caller's own bindings lost."""

from __future__ import annotations

from typing import Any

import pytest

from teleor.lang.parser import parse, parse_query
from teleor.logic.builtins import EvalError
from teleor.logic.compile import Context, Database, Scope
from teleor.logic.terms import Atom, Var, make_list, term_text

SRC = """
app([], L, L)
app([H, ..T], L, [H, ..R]) <= app(T, L, R)
loop(X) <= loop(X)
"""


@pytest.fixture(params=[True, False], ids=["generated", "closures"])
def db(request: Any) -> Database:
    return Database.load(parse(SRC), generate=request.param)


def test_first_gives_the_first_answer_resolved_and_undoes_the_trail(db: Database) -> None:
    scope = Scope()
    goal = db.goal(parse_query("app(A, B, [1, 2]) & B = [_, .._]"), scope)
    ctx = Context({})
    mine = Var("Mine")
    ctx.trail.append(mine)          # a binding of the caller's, below the mark
    mine.ref = Atom("kept")
    ctx.depth = 3
    found = db.first(goal, [], ctx, scope.size)
    assert found is not None and len(found) == scope.size
    assert term_text(found[scope.slots["A"]]) == "[]"
    assert term_text(found[scope.slots["B"]]) == "[1, 2]"
    assert ctx.trail == [mine] and mine.ref is Atom("kept") and ctx.depth == 3


def test_first_leaves_the_callers_frame_alone_and_says_none(db: Database) -> None:
    scope = Scope()
    goal = db.goal(parse_query("app(A, [9], B) & A = [1]"), scope)
    frame: list[Any] = [None] * scope.size
    frame[scope.slots["B"]] = make_list([1, 2])     # B = [1, 2]: no answer
    ctx = Context({})
    assert db.first(goal, frame, ctx) is None
    assert frame[scope.slots["A"]] is None and ctx.trail == [] and ctx.depth == 0
    frame[scope.slots["B"]] = make_list([1, 9])
    found = db.first(goal, frame, ctx)
    assert found is not None and term_text(found[scope.slots["A"]]) == "[1]"
    assert frame[scope.slots["A"]] is None and ctx.trail == []


def test_holds_and_an_error_both_put_trail_and_depth_back(db: Database) -> None:
    scope = Scope()
    ctx = Context({})
    assert db.holds(db.goal(parse_query("app(X, Y, [1])"), scope), [None] * scope.size, ctx)
    assert ctx.trail == [] and ctx.depth == 0
    scope = Scope()
    assert not db.holds(db.goal(parse_query("app([1], [], [])"), scope), [None] * scope.size, ctx)
    scope = Scope()
    with pytest.raises((EvalError, RecursionError)):
        db.first(db.goal(parse_query("X = 1 & loop(X)"), scope), [None] * scope.size, ctx)
    assert ctx.trail == [] and ctx.depth == 0


def test_first_matches_a_head_then_runs_the_goal_in_the_callers_frame(db: Database) -> None:
    from teleor.logic.compile import args_matcher
    scope = Scope()
    head = (db.term(parse_query("f(A, B)").args[0], scope),  # type: ignore[attr-defined]
            db.term(parse_query("f(A, B)").args[1], scope))  # type: ignore[attr-defined]
    goal = db.goal(parse_query("app(A, [2], B)"), scope)
    match = args_matcher(head)
    ctx = Context({})
    frame: list[Any] = [None] * scope.size
    found = db.first(goal, frame, ctx, match=match, args=(make_list([1]), Var()), copy=False)
    assert found is not None and term_text(found[scope.slots["B"]]) == "[1, 2]"
    assert ctx.trail == [] and ctx.depth == 0
    assert db.first(goal, [None] * scope.size, ctx, match=match, args=(1, 2)) is None
