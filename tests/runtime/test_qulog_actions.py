"""The QuLog action language at run time: receive from the mailbox, blocking actions as
errors, exceptions, and query_at without a transport."""

from __future__ import annotations

import pytest

from teleor.lang import parser
from teleor.logic.builtins import EvalError
from teleor.logic.solve import Engine
from teleor.logic.terms import Atom, Struct, Term, term_text
from teleor.runtime.evaluator import Program, Round, TaskError, run_action

PROG = """
act take()
take() ~>
    receive {
      job(N) from A :: N > 1 ~> write_list(["job ", N, " from ", A, nl_])
      stop() from _ ~> write_list(["stop", nl_])
    } ;
    M from _ ;
    reply(M) to boss@h
act block()
block() ~> wait(ready())
act fail_case()
fail_case() ~> case { false ~> {} }
act guarded()
guarded() ~> try fail_case() except { action_failure(Why) ~> write_list(["caught: ", Why]) }
act rethrow()
rethrow() ~> try raise(bad(1)) except { other(_) ~> {} }
"""


def run(call: Struct, mailbox: list[tuple[Term, Term]] | None = None) -> Round:
    prog = Program(parser.parse(PROG))
    return run_action(prog, call, {}, {}, mailbox)


def test_receive_takes_the_first_matching_message_and_leaves_the_rest() -> None:
    box = [(Struct("job", (1,)), Atom("a@h")), (Struct("job", (2,)), Atom("b@h")),
           (Atom("hello"), Atom("c@h"))]
    out = run(Struct("take", ()), box)
    assert "".join(out.output) == "job 2 from b@h\n"
    # the action's `M from _` took the next message; job(1) (it failed the test) stays
    assert [(term_text(m), term_text(t)) for m, t in out.messages] == [
        ("reply(job(1))", "boss@h")]
    assert [term_text(m) for m, _ in box] == ["hello"]


def test_receive_with_nothing_waiting_is_a_would_block_error() -> None:
    with pytest.raises(TaskError) as err:
        run(Struct("take", ()), [])
    assert err.value.code == "would-block"


def test_wait_for_a_condition_that_does_not_hold_is_a_would_block_error() -> None:
    with pytest.raises(TaskError) as err:
        run(Struct("block", ()))
    assert err.value.code == "would-block" and "wait" in err.value.message


def test_a_failed_case_is_an_action_failure_that_try_catches() -> None:
    out = run(Struct("guarded", ()))
    assert "".join(out.output).startswith("caught: ")


def test_an_exception_no_handler_matches_goes_on_up() -> None:
    with pytest.raises(TaskError) as err:
        run(Struct("rethrow", ()))
    assert "bad(1)" in err.value.message


def test_query_at_an_agent_no_one_here_serves_is_a_clear_error() -> None:
    engine = Engine(parser.parse("rel far(?int)\nfar(X) <= here(X) query_at base@lab\n"))
    with pytest.raises(EvalError) as err:
        list(engine.query("far(X)").answers({}))
    assert "query_at base@lab" in err.value.message
    assert "carries messages, not queries" in err.value.message


def test_query_at_is_answered_by_an_agent_of_this_process() -> None:
    from teleor.logic import qulog
    from teleor.runtime.beliefs import BeliefStore
    server = parser.parse("dyn stock(atom, int)\nrel have(?atom)\nhave(I) <= stock(I, N) & N > 0\n")
    store = BeliefStore(server)
    store.remember([Struct("stock", (Atom("cup"), 2)), Struct("stock", (Atom("pen"), 0)),
                    Struct("stock", (Atom("jar"), 5))])
    qulog.serve_queries("shop@lab", Engine(server).db, store.snapshot)
    try:
        client = Engine(parser.parse(
            "rel ask(?atom)\nask(I) <= have(I) query_at shop@lab\n"
            "rel first(?atom)\nfirst(I) <= (1 of I: atom :: have(I)) query_at shop@lab\n"))
        assert [a.text() for a in client.query("ask(I)").answers({})] == ["I = cup", "I = jar"]
        assert [a.text() for a in client.query("first(I)").answers({})] == ["I = cup"]
    finally:
        qulog.stop_serving("shop@lab")


def test_an_action_rule_s_output_argument_reaches_the_caller() -> None:
    prog = Program(parser.parse("act pick_one(?int)\npick_one(X) ~> ?(X = 3)\n"
                                "act show(!int)\nshow(X) ~> write_list([X, nl_])\n"
                                "act go()\ngo() ~> pick_one(Y) ; show(Y)\n"))
    out = run_action(prog, Struct("go", ()), {}, {})
    assert "".join(out.output) == "3\n"
