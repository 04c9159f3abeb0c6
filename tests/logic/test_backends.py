"""The two back ends of the engine against each other: generated programs (program facts,
dynamic facts, rules over lists and integers, recursion, negation, `once`, list
comprehensions) run through the closure interpreter (``Database.load(p, generate=False)``,
the reference semantics) and through the generated code (``Database.load(p)``) give the
same answers in the same order, or stop with the same evaluation error after the same
answers.  A deliberately broken code generator (clauses tried in the wrong order) is caught.

Many generated programs recurse without end (a recursive list relation called with an
unbound list), and some of those yield answers at every level, collect them in a list
comprehension, or test a term that grows with the depth: the work before the depth limit
stops them grows as the square (or more) of the limit, tens of seconds a query at the
engine's MAX_DEPTH of 2000.  These tests therefore run both back ends under a depth limit
of DEPTH, the same for both, and Hypothesis draws the same examples on every run.  A lower
limit does not bound them all: a recursive relation with two answers for each answer of its
recursive call (`p([H, ..T]) <= p(T) & e(1, H)`) has 2^k answers at nesting k, and a query
whose every answer fails later (`p([[0, ..A], ..B])`) runs through them all before the
recursion gets deep, so each query also runs on a budget of BUDGET Python calls per back
end (counted with sys.setprofile); a query that runs out on either is not compared."""

from __future__ import annotations

import sys
from typing import Any, Iterator

import pytest
from hypothesis import HealthCheck, find, given, settings
from hypothesis import strategies as st

from teleor.lang.parser import parse, parse_query
from teleor.logic import codegen, relations
from teleor.logic.builtins import EvalError
from teleor.logic.compile import Database, FactTable
from teleor.logic.solve import Query

LIMIT = 20
VARS = ["X", "Y", "Z"]
DEPTH = 200
"""The depth limit both back ends run under here (the engine's is MAX_DEPTH, 2000)."""
BUDGET = 300_000
"""Python calls (a generator's resumption counts as one) a query may make on one back end."""
OVER_BUDGET = f"more than {BUDGET} calls"


class _OverBudget(BaseException):
    """Raised from the profile hook: not an Exception, so the engine cannot catch it."""


@pytest.fixture(autouse=True, scope="module")
def _shallow_depth_limit() -> Iterator[None]:
    """The closure interpreter reads ``relations.MAX_DEPTH`` at each call; the generated code
    gets ``codegen.MAX_DEPTH`` when the program is loaded (``Database.load``)."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(relations, "MAX_DEPTH", DEPTH)
        mp.setattr(codegen, "MAX_DEPTH", DEPTH)
        yield


def _term(draw: st.DrawFn, depth: int, vars_: list[str]) -> str:
    choice = draw(st.integers(0, 6 if depth > 0 else 2))
    if choice == 0:
        return draw(st.sampled_from(vars_ + ["_"]))
    if choice == 1:
        return str(draw(st.integers(0, 3)))
    if choice == 2:
        return draw(st.sampled_from(vars_ + ["[]"]))
    if choice == 3:
        return f"[{_term(draw, depth - 1, vars_)}, ..{draw(st.sampled_from(vars_))}]"
    if choice == 4:
        items = [_term(draw, depth - 1, vars_) for _ in range(draw(st.integers(1, 2)))]
        return "[" + ", ".join(items) + "]"
    if choice == 5:
        return f"f({_term(draw, depth - 1, vars_)})"
    return draw(st.sampled_from(vars_))


@st.composite
def programs(draw: st.DrawFn) -> tuple[str, list[str], dict[tuple[str, int], FactTable]]:
    lines: list[str] = []
    for n in sorted(draw(st.sets(st.integers(0, 4), min_size=1, max_size=4))):
        lines.append(f"num({n})")
    for items in draw(st.lists(st.lists(st.integers(0, 3), max_size=3), min_size=1, max_size=3)):
        lines.append(f"lst([{', '.join(map(str, items))}])")
    edges = draw(st.lists(st.tuples(st.integers(0, 3), st.integers(0, 3)), max_size=5))
    given_facts = {("e", 2): FactTable([(a, b) for a, b in edges])}
    callable_: list[tuple[str, int]] = [("num", 1), ("lst", 1), ("e", 2)]
    for i in range(draw(st.integers(1, 3))):
        name = f"p{i}"
        arity = draw(st.integers(1, 2))
        lower = list(callable_)
        if draw(st.booleans()):
            # a recursive list relation: a base case and a step on the list's tail
            rest = ", ".join(VARS[1:arity]) if arity > 1 else ""
            base_rest = ", ".join(_term(draw, 1, VARS) for _ in range(arity - 1))
            lines.append(f"{name}([]{', ' + base_rest if base_rest else ''})")
            body = [f"{name}(T{', ' + rest if rest else ''})"]
            body += [_goal(draw, lower, ["H", "T"] + VARS[1:arity])
                     for _ in range(draw(st.integers(0, 2)))]
            if draw(st.booleans()):
                body.reverse()
            lines.append(f"{name}([H, ..T]{', ' + rest if rest else ''}) <= {' & '.join(body)}")
        for _ in range(draw(st.integers(1, 3))):
            head = ", ".join(_term(draw, 1, VARS) for _ in range(arity))
            goals = [_goal(draw, lower, VARS) for _ in range(draw(st.integers(0, 3)))]
            lines.append(f"{name}({head})" + (f" <= {' & '.join(goals)}" if goals else ""))
        callable_.append((name, arity))
    queries = []
    for name, arity in callable_[3:]:
        for _ in range(2):
            args = ", ".join(_term(draw, 2, ["A", "B"]) for _ in range(arity))
            queries.append(f"{name}({args})")
    return "\n".join(lines) + "\n", queries, given_facts


def _goal(draw: st.DrawFn, callable_: list[tuple[str, int]], vars_: list[str]) -> str:
    kind = draw(st.integers(0, 9))
    name, arity = draw(st.sampled_from(callable_))
    call = f"{name}({', '.join(_term(draw, 1, vars_) for _ in range(arity))})"
    if kind <= 3:
        return call
    if kind == 4:
        return f"not {call}"
    if kind == 5:
        return f"once {call}" if draw(st.booleans()) else f"once({call})"
    if kind == 6:
        return f"{draw(st.sampled_from(vars_))} = {_term(draw, 2, vars_)}"
    if kind == 7:
        v, w = draw(st.sampled_from(vars_)), draw(st.sampled_from(vars_))
        return f"num({v}) & {w} = {v} + 1"
    if kind == 8:
        v = draw(st.sampled_from(vars_))
        return f"{v} = [W :: {name}({', '.join(['W'] + ['_'] * (arity - 1))})]"
    return f"num({draw(st.sampled_from(vars_))}) & {draw(st.sampled_from(vars_))} < 3"


def outcome(db: Database, text: str, given: dict[tuple[str, int], FactTable]
            ) -> tuple[list[str], str | None]:
    """The first LIMIT answers, in order, and the evaluation error that ended the search."""
    got: list[str] = []
    calls = 0

    def count(frame: Any, event: str, arg: Any) -> None:
        nonlocal calls
        if event == "call":
            calls += 1
            if calls > BUDGET:
                # not in a generator closed by its deallocation (no caller leads here):
                # the exception would be ignored there, and the hook removed
                f = frame
                while f is not None and f is not here:
                    f = f.f_back
                if f is here:
                    raise _OverBudget
    here = sys._getframe()
    query = Query(db, parse_query(text))
    previous = sys.getprofile()
    sys.setprofile(count)
    try:
        for answer in query.answers(given, limit=LIMIT):
            got.append(answer.text())
    except EvalError as err:
        return got, err.message
    except _OverBudget:
        return got, OVER_BUDGET
    finally:
        sys.setprofile(previous)
    return got, None


def disagreement(case: tuple[str, list[str], dict[tuple[str, int], FactTable]],
                 generated: Database | None = None) -> str | None:
    src, queries, given = case
    prog = parse(src)
    ref = Database.load(prog, generate=False)
    fast = generated if generated is not None else Database.load(prog)
    assert not fast.codegen_fallbacks, fast.codegen_fallbacks
    for q in queries:
        a, a_err = outcome(fast, q, given)
        b, b_err = outcome(ref, q, given)
        if OVER_BUDGET in (a_err, b_err):
            continue
        if a_err is not None and b_err is not None and "nested" in a_err + b_err:
            # runaway recursion: the depth at which each back end stops may differ
            short, long_ = (a, b) if len(a) <= len(b) else (b, a)
            if long_[:len(short)] != short:
                return f"{q}: {a} / {b}"
        elif (a, a_err) != (b, b_err):
            return f"{q}: generated {a} {a_err} / closures {b} {b_err}"
    return None


@settings(max_examples=120, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(programs())
def test_generated_code_and_closures_give_the_same_answers_in_the_same_order(case: Any) -> None:
    assert disagreement(case) is None, case[0]


def _reverse_clause_order(db: Database) -> Database:
    """A broken code generator: every generated relation tries its clauses bottom up."""
    for pred in db.preds.values():
        if pred.generated:
            env = pred.solve.__globals__
            env["IDX_ALL"].reverse()
            for v in env["IDX_BY"].values():
                v.reverse()
            env["IDX_VAR"].reverse()
    return db


def test_the_comparison_catches_a_code_generator_that_breaks_clause_order() -> None:
    def broken(case: Any) -> bool:
        return disagreement(case, _reverse_clause_order(Database.load(parse(case[0])))) is not None
    found = find(programs(), broken, settings=settings(max_examples=500, deadline=None,
                                                       database=None, derandomize=True))
    assert found is not None


def test_both_back_ends_run_under_the_tests_depth_limit() -> None:
    """The limit above reaches both back ends (if it did not, the random programs would run
    to the engine's own limit, as slowly as the module docstring says)."""
    src = "p([]) <= p(_)\np([_, ..T]) <= p(T)\n"
    for generate in (False, True):
        db = Database.load(parse(src), generate=generate)
        assert outcome(db, "p(A)", {}) == ([], f"calls nested deeper than {DEPTH} (in p/1): "
                                               "runaway recursion?"), generate


def test_a_query_that_runs_out_of_budget_is_not_compared() -> None:
    """The exponential search the module docstring describes (found by a random run): it
    runs out of the budget on both back ends, quickly, and the case counts as agreeing."""
    src = ("p([])\np([H, ..T]) <= p(T) & not e(H, T) & e(1, H)\np([Z, ..X])\n"
           "p([[]]) <= X = Z & X = [W :: e(W, _)] & Z = _\n")
    given = {("e", 2): FactTable([(1, 0), (1, 1)])}
    for generate in (False, True):
        got, err = outcome(Database.load(parse(src), generate=generate), "p([[0, ..A], ..B])",
                           given)
        assert (got, err) == ([], OVER_BUDGET), generate
    assert disagreement((src, ["p([[0, ..A], ..B])", "p(f(1))"], given)) is None


def test_the_generated_code_runs_for_every_generated_relation() -> None:
    src = "app([], L, L)\napp([H, ..T], L, [H, ..R]) <= app(T, L, R)\nq(X) <= not app(X, _, [])\n"
    db = Database.load(parse(src))
    assert all(p.generated for p in db.preds.values()) and not db.codegen_fallbacks
    got, err = outcome(db, "app(A, B, [1, 2])", {})
    assert (got, err) == (["A = [], B = [1, 2]", "A = [1], B = [2]", "A = [1, 2], B = []"], None)


def test_a_generation_failure_is_recorded_and_the_closures_answer(monkeypatch: Any) -> None:
    from teleor.logic import codegen

    def broken_emit(em: codegen.Emitter, clause: Any, closure: Any, *_: Any) -> None:
        em.line("frame = = 1")      # a generator bug: source that does not compile
    monkeypatch.setattr(codegen, "emit_clause", broken_emit)
    db = Database.load(parse("p(1)\np(2)\nq(X) <= p(X) & not X = 1\n"))
    reasons = dict(db.codegen_fallbacks)
    assert set(reasons) == {("p", 1), ("q", 1)}
    assert all("does not compile" in r and "SyntaxError" in r for r in reasons.values())
    assert not any(p.generated for p in db.preds.values())
    assert outcome(db, "q(X)", {}) == (["X = 2"], None)


def test_a_deterministic_entry_that_fails_to_generate_is_recorded_apart(monkeypatch: Any
                                                                       ) -> None:
    from teleor.logic import database
    from teleor.logic.codegen import CodegenError

    def broken_det(*_: Any) -> Any:
        raise CodegenError("generated code for a test does not compile")
    monkeypatch.setattr(database, "generate_det", broken_det)
    db = Database.load(parse("app([], L, L)\napp([H, ..T], L, [H, ..R]) <= app(T, L, R)\n"))
    # the generator was generated and runs: not a codegen fallback; the entry is missing
    assert not db.codegen_fallbacks and db.preds[("app", 3)].generated
    assert db.det_fallbacks == [(("app", 3), "generated code for a test does not compile")]
    assert db.preds[("app", 3)].det.__name__ == "never_det"
    assert outcome(db, "app([1], [2], R)", {}) == (["R = [1, 2]"], None)


def test_the_emitter_says_why_source_does_not_compile() -> None:
    from teleor.logic.codegen import CodegenError, Emitter
    em = Emitter()
    with em.block("def f(x):"):
        em.line("return x +")
    try:
        em.define("f", "a test")
    except CodegenError as err:
        assert "a test" in err.reason and "def f(x):\n    return x +" in err.source
    else:
        raise AssertionError("no CodegenError")
