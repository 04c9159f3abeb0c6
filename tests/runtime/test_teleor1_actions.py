"""The built-in actions of TeleoR 1.0's listing added to the runtime (teleor/runtime/actions.py,
streams.py, action_runner.py): each run, its effect asserted, and its faults readable."""

from __future__ import annotations

from pathlib import Path
from typing import cast

import pytest

from teleor.lang import ast as A
from teleor.lang.parser import parse_query, parse_text
from teleor.logic.ground import term_of
from teleor.logic.terms import Atom, Term, term_text
from teleor.runtime.actions import remote_answers
from teleor.runtime.beliefs import BeliefStore, Snapshot
from teleor.runtime.evaluator import Evaluator, Program, TaskError, run_action
from teleor.runtime.sequences import ActionThreads

PROGRAM = """\
def colour ::= red | green
dyn painted(colour)
painted(red)
painted(green)
act paint(!colour)
paint(C) ~> remember([painted(C)])
act shout(!string)
shout(S) ~> write_list([S, nl_])
"""


@pytest.fixture(scope="module")
def program() -> Program:
    result = parse_text(PROGRAM, "a.qlg")
    assert result.ok, [d.message for d in result.diagnostics]
    return Program(result.program)


def t(p: Program, text: str) -> Term:
    return term_of(cast(A.Expr, parse_query(text)), p.db)


def facts(p: Program) -> Snapshot:
    return BeliefStore(p.ast, *p.db.initial_facts()).snapshot()


def test_do_runs_an_action_term(program: Program) -> None:
    out = run_action(program, t(program, "do(shout(\"hi\"))"), {}, {})
    assert out.output == ["hi\n"]
    with pytest.raises(TaskError, match="not an action this agent can do"):
        run_action(program, t(program, "do(nothing_here(1))"), {}, {})


def test_set_default_message_thread_is_kept(program: Program) -> None:
    threads = ActionThreads()
    run_action(program, t(program, "set_default_message_thread(robots)"), {}, {},
               threads=threads)
    assert threads.default_thread == "robots"
    with pytest.raises(TaskError, match="thread name"):
        run_action(program, t(program, 'set_default_message_thread("x")'), {}, {})


def test_remote_query_answers(program: Program) -> None:
    ev = Evaluator(program, Atom("x"))
    ctx = ev._ctx(facts(program), {})
    got = [term_text(a) for a in remote_answers(ev, "C :: painted(C)", ctx)]
    assert got == ['"[red]"', '"[green]"', "no_more_solutions"]
    assert [term_text(a) for a in remote_answers(ev, "1 of C :: painted(C)", ctx)] == \
        ['"[red]"', "no_more_solutions"]
    assert [term_text(a) for a in remote_answers(ev, "painted(red)", ctx)] == \
        ['"[]"', "no_more_solutions"]
    assert [term_text(a) for a in remote_answers(ev, "painted(blue)", ctx)] == \
        ["no_more_solutions"]
    bad = term_text(remote_answers(ev, "painted(C", ctx)[0])
    assert bad.startswith("remote_query_ontology_mismatch(")
    missing = term_text(remote_answers(ev, "D :: painted(C)", ctx)[0])
    assert "has no variable D" in missing
    failed = term_text(remote_answers(ev, "C :: painted(C) & C > 1", ctx)[-1])
    assert failed.startswith("remote_query_exception(")


def test_respond_remote_query_sends_ans_messages(program: Program) -> None:
    out = run_action(program, t(program, 'respond_remote_query("C :: painted(C)", q:me@h)'),
                     facts(program), {})
    assert [(term_text(m), term_text(to)) for m, to in out.messages] == [
        ('ans("[red]")', "q:me@h"), ('ans("[green]")', "q:me@h"),
        ("ans(no_more_solutions)", "q:me@h")]


def test_files_are_written_and_read_through_streams(program: Program, tmp_path: Path,
                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    prog = Program(parse_text("""\
def shape ::= box(nat) | ball(atom)
act go()
go() ~>
    open('t.txt', write, W) ;
    write_list(["first line", nl_], W) ;
    write_op_term(box(3), W) ;
    put_line(".", W) ;
    flush_output(W) ;
    close(W) ;
    open('t.txt', read, R) ;
    peek(C, R) ;
    get_line(L, R) ;
    read_term(T, R) ;
    read_term(E, R) ;
    close(R) ;
    write_list([C, "|", L, "|", T, "|", E, nl_])
""").program)
    out = run_action(prog, Atom("go"), {}, {})
    assert (tmp_path / "t.txt").read_text() == "first line\nbox(3).\n"
    assert out.output == ["f|first line|box(3)|end_of_file\n"]


def test_stream_faults_are_1_0s_exceptions(program: Program, tmp_path: Path,
                                          monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)

    def fault(body: str) -> TaskError:
        prog = Program(parse_text(f"act go()\ngo() ~> {body}\n").program)
        with pytest.raises(TaskError) as err:
            run_action(prog, Atom("go"), {}, {})
        return err.value

    e = fault("close(stream_(99))")
    assert "not an open stream" in e.message
    assert term_text(getattr(e, "exception")).startswith("stream_not_open(")
    (tmp_path / "r.txt").write_text("x\n")
    e = fault("open('r.txt', read, S) ; put_line(\"no\", S)")
    assert term_text(getattr(e, "exception")).startswith("stream_not_writeable(")
    e = fault("open('missing.txt', read, S)")
    assert "No such file" in e.message
    e = fault("get_line(L, stdin) ; write_list([L])")
    assert e.code == "unsupported" and "standard input" in e.message
    e = fault("get_line(L) ; write_list([L])")
    assert e.code == "unsupported"
    e = fault("open('r.txt', read, S) ; get_line(_, S) ; get_line(L, S) ; write_list([L])")
    assert e.code == "action-failure"          # the end of the file
    # a try catches a stream exception
    prog = Program(parse_text(
        "act go()\ngo() ~> try close(stream_(98)) except {stream_not_open(W) ~> "
        "write_list([\"caught \", W, nl_])}\n").program)
    out = run_action(prog, Atom("go"), {}, {})
    assert out.output == ["caught close(stream_(98))\n"]


def test_hash_tables_insert_and_remove(program: Program) -> None:
    from teleor.logic.meta import HASH_TABLES
    saved = dict(HASH_TABLES)
    try:
        run_action(program, t(program, "hash_table_insert(stock, cup, 2)"), {}, {})
        assert HASH_TABLES["stock"] == {Atom("cup"): 2}
        run_action(program, t(program, "hash_table_insert(stock, cup, 3)"), {}, {})
        run_action(program, t(program, "hash_table_remove(stock, fork)"), {}, {})
        assert HASH_TABLES["stock"] == {Atom("cup"): 3}
        run_action(program, t(program, "hash_table_remove(stock, cup)"), {}, {})
        assert HASH_TABLES["stock"] == {}
        with pytest.raises(TaskError, match="atomic"):
            run_action(program, t(program, "hash_table_insert(stock, f(x), 1)"), {}, {})
    finally:
        HASH_TABLES.clear()
        HASH_TABLES.update(saved)


def test_an_action_not_provided_says_why(program: Program) -> None:
    with pytest.raises(TaskError) as err:
        run_action(program, t(program, "exit_thread(worker)"), {}, {})
    assert err.value.code == "unsupported" and "threads" in err.value.message
    with pytest.raises(TaskError) as err:
        run_action(program, t(program, "connect_to_pedro()"), {}, {})
    assert "teleor agent --broker" in err.value.message


def test_start_embedded_agent_is_a_request_for_the_entry_runner(program: Program) -> None:
    out = run_action(program, t(program, "start_embedded_agent(0.25)"), {}, {})
    assert [(k, v) for k, _, v in out.tasks] == [("embedded_agent", 0.25)]
    with pytest.raises(TaskError, match="seconds between"):
        run_action(program, t(program, "start_embedded_agent(0)"), {}, {})

