"""The built-in relations of TeleoR 1.0's listing that look at terms, types and code
(teleor/logic/meta.py), each run and its answers asserted."""

from __future__ import annotations

from typing import Iterator

import pytest

from teleor.lang.parser import parse_text
from teleor.logic.builtins import EvalError
from teleor.logic.meta import HASH_TABLES
from teleor.logic.solve import Engine
from teleor.logic.terms import Atom

PROGRAM = """\
def colour ::= red | green | blue
def size ::= 1..3
def shape ::= box(size, colour) | ball(colour)
def thing == colour || shape
dyn painted(shape)
rel before(!nat, !nat)
before(X, Y) <= X > Y
rel same_parity(!int, !int)
same_parity(X, Y) <= X mod 2 = Y mod 2
rel up(??term, ??term)
up(X, Y) :: type(X, int) <= Y = X + 1
up(X, X)
rel only_ints(??term, ??term)
only_ints(X, Y) :: type(X, int) <= Y = X
only_ints(X, X) :: type(X, atom)
rel tally(??term, ??term, ??term)
tally(A, N, M) :: type(A, atom) & type(N, nat) <= M = N + 1
act paint(!shape)
paint(S) ~> remember([painted(S)])
"""


@pytest.fixture(scope="module")
def engine() -> Engine:
    result = parse_text(PROGRAM, "t.qlg")
    assert result.ok, [d.message for d in result.diagnostics]
    return Engine(result.program)


def answers(engine: Engine, query: str) -> list[str]:
    return [a.text() for a in engine.query(query).answers({}, {})]


def test_isa_tests_and_generates_a_finite_type(engine: Engine) -> None:
    assert answers(engine, "isa(X, colour)") == ["X = red", "X = green", "X = blue"]
    assert answers(engine, "isa(2, size)") == ["true"]
    assert answers(engine, "isa(box(2, red), shape)") == ["true"]
    assert answers(engine, "isa(box(4, red), shape)") == []
    assert answers(engine, "isa(X, size)") == ["X = 1", "X = 2", "X = 3"]
    with pytest.raises(EvalError, match="no finite list of values"):
        answers(engine, "isa(X, int)")
    with pytest.raises(EvalError, match="not a type"):
        answers(engine, "isa(X, 3)")


def test_ground_nonvar_template(engine: Engine) -> None:
    assert answers(engine, "ground(f(a, [1]))") == ["true"]
    assert answers(engine, "ground(f(a, [_]))") == []
    assert answers(engine, "nonvar(f(_))") == ["true"]
    assert answers(engine, "nonvar(_)") == []
    assert answers(engine, "template(box(1, red))") == ["true"]
    assert answers(engine, "template(red)") == [] and answers(engine, "template(_)") == []


def test_type_info_describes_a_definition(engine: Engine) -> None:
    assert answers(engine, "type_info(colour, K)") == ["K = enumT_([red, green, blue])"]
    assert answers(engine, "type_info(size, K)") == ["K = rangeT_(1, 3)"]
    assert answers(engine, "type_info(shape, K)") == \
        ["K = constrT_([box(size, colour), ball(colour)])"]
    assert answers(engine, "type_info(thing, K)") == ["K = unionT_([colour, shape])"]
    assert answers(engine, "type_info(int, K)") == []      # built in, not defined


def test_allowed_calls_check_kind_modes_and_types(engine: Engine) -> None:
    assert answers(engine, "allowed_rel_call(before(3, 2))") == ["true"]
    assert answers(engine, "allowed_rel_call(before(3, _))") == []        # `!` unbound
    assert answers(engine, "allowed_rel_call(before(a, 2))") == []        # not a nat
    assert answers(engine, "allowed_rel_call(paint(ball(red)))") == []    # an action
    assert answers(engine, "allowed_act_call(paint(ball(red)))") == ["true"]
    assert answers(engine, "allowed_dyn_call(painted(_))") == ["true"]
    assert answers(engine, "allowed_dyn_call(before(1, 2))") == []
    assert answers(engine, "allowed_rel_call(member(1, [1]))") == ["true"]  # a built-in
    assert answers(engine, "allowed_rel_call(nothing_here(1))") == []


def test_sort3_orders_by_a_relation(engine: Engine) -> None:
    assert answers(engine, "sort([3, 1, 4, 1, 5], S, before)") == ["S = [5, 4, 3, 1]"]
    assert answers(engine, "sort([c, a, b, a], S, '@<')") == ["S = [a, b, c]"]
    # a non-strict order keeps the elements neither is before (X =< X holds)
    assert answers(engine, "sort([2, 1, 2], S, '=<')") == ["S = [1, 2, 2]"]
    # a relation that is not an order on the elements: stable for what it cannot tell
    assert answers(engine, "sort([3, 2, 1], S, same_parity)") == ["S = [3, 2, 1]"]
    with pytest.raises(EvalError, match="sort needs a list"):
        answers(engine, "sort(a, S, before)")


def test_transform_subterms_is_bottom_up_and_fails_with_the_relation(engine: Engine) -> None:
    assert answers(engine, "transform_subterms(up, f(1, [2], a), T)") == \
        ["T = f(2, [3], a)"]
    assert answers(engine, "transform_subterms(only_ints, g(1, a), T)") == []  # g(..) fails
    assert answers(engine, "transform_subterms(up, X, T) & T == X") == ["true"]  # kept


def test_collect_simple_terms_folds_over_functors_then_arguments(engine: Engine) -> None:
    # f, a, g, b, '.', c, '[]' are atoms; 1 is not counted by tally
    assert answers(engine, "collect_simple_terms(tally, f(a, g(b, 1), [c]), 0, N)") == \
        ["N = 7"]
    assert answers(engine, "collect_simple_terms(tally, 5, 0, N)") == ["N = 0"]


def test_handles(engine: Engine) -> None:
    assert answers(engine, "same_agent_handle(robot, H)") == ["H = robot@localhost"]
    assert answers(engine, "same_agent_handle(log:robot@lab, H)") == ["H = robot@lab"]
    assert answers(engine, "same_agent_handle(pedro, H)") == ["H = pedro"]
    assert answers(engine, "same_thread_handle(log:robot@lab, H)") == ["H = log:robot@lab"]
    assert answers(engine, "same_thread_handle(robot, H)") == ["H = robot@localhost"]
    with pytest.raises(EvalError, match="not a handle"):
        answers(engine, "same_agent_handle(3, H)")


@pytest.fixture
def tables() -> Iterator[None]:
    saved = dict(HASH_TABLES)
    HASH_TABLES.clear()
    HASH_TABLES["stock"] = {Atom("cup"): 3, "plate": 5}
    yield
    HASH_TABLES.clear()
    HASH_TABLES.update(saved)


def test_hash_table_lookup_and_search(engine: Engine, tables: None) -> None:
    assert answers(engine, "hash_table_lookup(stock, cup, N)") == ["N = 3"]
    assert answers(engine, "hash_table_lookup(stock, fork, N)") == []
    assert answers(engine, "hash_table_lookup(nothing, cup, N)") == []
    assert answers(engine, "hash_table_search(T, K, 5)") == ['T = stock, K = "plate"']
    with pytest.raises(EvalError, match="atomic"):
        answers(engine, "hash_table_lookup(stock, f(x), N)")


def test_outside_a_task_the_task_name_fails_and_the_thread_is_thread0(engine: Engine) -> None:
    assert answers(engine, "this_task_name(T)") == []
    assert answers(engine, "this_thread_name(T)") == ["T = thread0"]
    assert answers(engine, "this_agent_name(N)") == []    # no agent: no name fact


def test_a_relation_not_provided_is_an_error_naming_why(engine: Engine) -> None:
    with pytest.raises(EvalError, match="is_thread/1` is not provided.*threads"):
        answers(engine, "is_thread(main)")
    with pytest.raises(EvalError, match="mailbox"):
        answers(engine, "peek_messages(M, A)")


def test_write_debug_writes_to_stderr_and_holds(engine: Engine,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    assert answers(engine, 'writeDebug(["x = ", 3])') == ["true"]
    assert capsys.readouterr().err == "x = 3\n"


def test_a_program_relation_of_a_builtin_name_is_the_programs() -> None:
    result = parse_text("rel ground(?int)\nground(7)\n", "g.qlg")
    engine = Engine(result.program)
    assert answers(engine, "ground(X)") == ["X = 7"]
