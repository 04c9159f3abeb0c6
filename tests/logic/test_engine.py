"""Every condition form, commit, negation, functions, arithmetic, recursion, answer order."""

from __future__ import annotations

import pytest

from teleor.lang.parser import parse
from teleor.logic.builtins import EvalError
from teleor.logic.solve import Engine
from teleor.logic.terms import Atom, Struct, make_list
from tests.logic.helpers import ask, facts

A = Atom
FAMILY = """
parent(tom, bob)
parent(tom, liz)
parent(bob, ann)
parent(bob, pat)
parent(pat, jim)
grand(X, Z) <= parent(X, Y) & parent(Y, Z)
anc(X, Y) <= parent(X, Y)
anc(X, Y) <= parent(X, Z) & anc(Z, Y)
childless(X) <= parent(_, X) & not parent(X, _)
"""


def test_answers_come_in_prolog_order() -> None:
    assert ask(FAMILY, "parent(tom, X)", limit=None) == ["X = bob", "X = liz"]
    assert ask(FAMILY, "grand(tom, X)") == ["X = ann", "X = pat"]
    assert ask(FAMILY, "anc(tom, X)") == ["X = bob", "X = liz", "X = ann", "X = pat", "X = jim"]
    assert ask(FAMILY, "anc(X, jim)") == ["X = pat", "X = tom", "X = bob"]
    assert ask(FAMILY, "parent(X, Y) & X = bob", limit=1) == ["X = bob, Y = ann"]


def test_negation_as_failure() -> None:
    assert ask(FAMILY, "childless(X)") == ["X = liz", "X = ann", "X = jim"]
    assert ask(FAMILY, "not parent(jim, _)") == ["true"]
    assert ask(FAMILY, "not parent(tom, _)") == []
    assert ask(FAMILY, "not exists Y (parent(ann, Y))") == ["true"]
    # a variable unbound at the negation stays unbound afterwards
    assert ask(FAMILY, "not not parent(tom, X)") == ["true"]


def test_once_forall_and_membership() -> None:
    assert ask(FAMILY, "once parent(tom, X)") == ["X = bob"]
    assert ask(FAMILY, "forall X (parent(tom, X) => parent(X, _))") == []
    assert ask(FAMILY, "forall X (parent(bob, X) => anc(tom, X))") == ["true"]
    assert ask("", "X in [a, b, c]") == ["X = a", "X = b", "X = c"]
    assert ask("", "b in [a, b, c]") == ["true"]


def test_equality_and_comparisons() -> None:
    assert ask("", "X = f(Y) & Y = 1") == ["X = f(1), Y = 1"]
    assert ask("", "f(X) \\= g(X)") == ["true"]
    assert ask("", "a \\= a") == []
    assert ask("", "X == X") == ["true"]
    assert ask("", "X == Y") == []
    assert ask("", "f(a) \\== f(b)") == ["true"]
    assert ask("", "1 < 2 & 2 =< 2 & 3 > 2 & 3 >= 3") == ["true"]
    assert ask("", "2 < 1") == []
    assert ask("", "1 < 1.5") == ["true"]
    assert ask("", "abc < abd") == ["true"]


def test_type_checks_and_enumerates_finite_types() -> None:
    src = "block ::= 1..3\narm ::= arm1 | arm2\ntab ::= t1 | t2\nloc ::= tab | block\n"
    assert ask(src, "type(2, block)") == ["true"]
    assert ask(src, "type(4, block)") == []
    assert ask(src, "type(X, arm)") == ["X = arm1", "X = arm2"]
    assert ask(src, "type(X, loc)") == ["X = t1", "X = t2", "X = 1", "X = 2", "X = 3"]
    assert ask(src, "type(t1, loc) & type([1, 2], list(block))") == ["true"]
    assert ask(src, "type(-1, nat)") == [] and ask(src, "type(-1, int)") == ["true"]
    with pytest.raises(EvalError, match="needs its first argument bound"):
        ask(src, "type(X, int)")
    # a scalar against a name (the fast path) answers as the general one does
    assert ask(src, "type(arm1, loc)") == [] and ask(src, "type(t2, loc)") == ["true"]
    assert ask(src, "T = arm & type(arm2, T)") == ["T = arm"]
    assert ask(src, "type(2.0, block)") == [] and ask(src, "type(2, num)") == ["true"]
    for bad in ("type(1, nosuch)", "type(a, nosuch)", "T = nosuch & type(1, T)"):
        with pytest.raises(EvalError, match="`nosuch` is not a declared type"):
            ask(src, bad)
    with pytest.raises(EvalError, match="is not a type"):
        ask(src, "type(1, 3)")


def test_commit_is_a_cut_after_the_test() -> None:
    src = """
    sign(X, S) :: X < 0 <= S = neg
    sign(X, S) :: X = 0 <= S = zero
    sign(_, pos)
    first(X) :: member(X, [a, b, c])
    """
    assert ask(src, "sign(-5, S)") == ["S = neg"]
    assert ask(src, "sign(0, S)") == ["S = zero"]
    assert ask(src, "sign(3, S)") == ["S = pos"]
    assert ask(src, "first(X)") == ["X = a"]


def test_functions() -> None:
    src = """
    fun fact(nat) -> nat
    fact(0) -> 1
    fact(N) :: N > 0 -> N * fact(N - 1)
    fun home(atom) -> atom
    home(arm1) -> table1
    home(arm2) -> table2
    op_dir(left) -> right
    op_dir(right) -> left
    """
    assert ask(src, "X = fact(20)") == [f"X = {2432902008176640000}"]
    assert ask(src, "X = fact(30)") == [f"X = {265252859812191058636308480000000}"]
    assert ask(src, "T = home(arm2)") == ["T = table2"]
    assert ask(src, "D = left & D \\= op_dir(D)") == ["D = left"]
    with pytest.raises(EvalError, match=r"no rule of function home/1 matches `home\(arm3\)`"):
        ask(src, "T = home(arm3)")
    with pytest.raises(EvalError, match="called with an unbound argument"):
        ask(src, "T = home(A)")


def test_arithmetic_edge_cases() -> None:
    assert ask("", "X = 7 / 2") == ["X = 3.5"]
    assert ask("", "X = 6 / 3") == ["X = 2"]
    assert ask("", "X = 7 mod 3 & Y = -7 mod 3") == ["X = 1, Y = 2"]
    assert ask("", "X = 2 * 3 + 4 * 5 - 1") == ["X = 25"]
    assert ask("", "X = 99999999999999999999 * 99999999999999999999") == [
        "X = 9999999999999999999800000000000000000001"]
    assert ask("", "X = 0.1 + 0.2") == ["X = 0.30000000000000004"]
    assert ask("", "X = abs(-3) + max(1, 2) + min(4, 5) + round(2.5)") == ["X = 12"]
    assert ask("", 'S = "ab" ++ "cd"') == ['S = "abcd"']
    assert ask("", "L = [1, 2] <> [3]") == ["L = [1, 2, 3]"]
    assert ask("", "X = -(3 - 5)") == ["X = 2"]
    for bad, words in [("X = 1 / 0", "division by zero"), ("X = 3 mod 0", "division by zero"),
                       ("X = a + 1", "not a number"), ("X = Y + 1", "unbound"),
                       ("X = 1.5 mod 2", "needs two integers"), ("X = sqrt(-1)", "sqrt"),
                       ('X = "a" ++ 1', "joins two strings"), ("X < 1", "unbound")]:
        with pytest.raises(EvalError, match=words):
            ask("", bad)


def test_eval_errors_carry_the_position() -> None:
    with pytest.raises(EvalError) as exc:
        ask("", "X = 1 & Y = X / 0")
    assert exc.value.span is not None and (exc.value.span.line, exc.value.span.column) == (0, 12)


def test_list_comprehension_and_list_builtins() -> None:
    src = "n(3)\nn(1)\nn(2)\n"
    assert ask(src, "L = [X :: n(X)]") == ["L = [3, 1, 2]"]
    assert ask(src, "L = [X * 10 :: n(X) & X > 1]") == ["L = [30, 20]"]
    assert ask(src, "L = [X :: n(X)] & sort(L, S) & reverse(S, R) & length(R, N) & sum(R, T)") == [
        "L = [3, 1, 2], S = [1, 2, 3], R = [3, 2, 1], N = 3, T = 6"]
    assert ask("", "append(X, [c], [a, b, c])") == ["X = [a, b]"]
    assert ask("", "append([a], [b], L)") == ["L = [a, b]"]
    assert ask("", "nth(2, [a, b, c], E)") == ["E = b"]
    assert ask("", "nth(I, [a, b, a], a)") == ["I = 1", "I = 3"]
    assert ask("", "last([a, b, c], E)") == ["E = c"]
    assert ask("", "sort([b, a, b, 1], L)") == ["L = [1, a, b]"]
    assert ask("", "[H, ..T] = [1, 2, 3]") == ["H = 1, T = [2, 3]"]
    assert ask("", "[H | T] = [1]") == ["H = 1, T = []"]


def test_percept_facts_are_indexed_and_queried_in_insertion_order() -> None:
    given = facts(*[Struct("on", (i, A("table1") if i % 2 else i - 1)) for i in range(1, 200)])
    assert ask("", "on(X, table1) & X > 190", given) == ["X = 191", "X = 193", "X = 195",
                                                       "X = 197", "X = 199"]
    assert ask("", "on(7, L)", given) == ["L = table1"]
    assert ask("", "on(X, 5)", given) == ["X = 6"]
    assert ask("", "on(1000, _)", given) == []


TOWER = """
sub_tower([B], T) <= on(B, T) & type(T, table)
sub_tower([B, Below, ..Bs], T) <= on(B, Below) & sub_tower([Below, ..Bs], T)
tower([B, ..Bs], T) <= sub_tower([B, ..Bs], T) & not on(_, B)
stack(B, [B]) <= on(B, T) & type(T, table)
stack(B, [B, ..Rest]) <= on(B, Below) & type(Below, block) & stack(Below, Rest)
"""


def tower_world(n: int) -> tuple[str, dict[tuple[str, int], object]]:
    src = f"block ::= 1..{n}\ntable ::= table1 | table2\n" + TOWER
    ons = [Struct("on", (1, A("table1")))] + [Struct("on", (i, i - 1)) for i in range(2, n + 1)]
    return src, facts(*ons)


@pytest.mark.parametrize("n", [16, 1000])
def test_recursion_over_a_tall_tower(n: int) -> None:
    src, given = tower_world(n)
    engine = Engine(parse(src))
    tower = make_list(range(n, 0, -1))
    answers = list(engine.query("tower(L, T)").answers(given, limit=1))  # type: ignore[arg-type]
    assert answers[0].bindings["L"] == tower
    assert answers[0].bindings["T"] is A("table1")
    st = engine.query(f"stack({n}, S)").first(given)  # type: ignore[arg-type]
    assert st is not None and st.bindings["S"] == tower


def test_runaway_recursion_is_an_error_not_a_crash() -> None:
    with pytest.raises(EvalError, match="nested deeper than"):
        ask("loop(X) <= loop(X)\n", "loop(1)")


def test_abandoned_searches_do_not_count_towards_the_depth_limit() -> None:
    src = """
    good(N) <= N > 0
    good(N) <= N > 1
    walk(0)
    walk(N) <= N > 0 & once good(N) & not not good(N) & M = N - 1 & walk(M)
    """
    assert ask(src, "walk(1500)") == ["true"]


def test_slots_first_bound_inside_a_comprehension_or_negation() -> None:
    src = """
    q(1)
    q(2)
    r(X) <= L = [Z :: q(Z) & Z > 5] & not q(W) & X = L
    s(X) <= L = [Z :: q(Z)] & X = Z
    """
    assert ask(src, "r(X)") == []
    assert ask(src, "s(X)") == ["true"]


def test_committed_clauses_take_the_general_path() -> None:
    src = """
    pick(X, Y) :: X > 0 <= Y = pos
    pick(_, other)
    """
    assert ask(src, "pick(3, Y)") == ["Y = pos"]
    assert ask(src, "pick(-3, Y)") == ["Y = other"]
