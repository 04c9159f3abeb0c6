"""Regression tests of issue #15's findings, one a finding, through the commands a user
runs (in process): each bad input gives a diagnostic, never exit 3; nothing wrong is quiet."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from teleor.lang.parser import parse
from teleor.logic.solve import Engine
from teleor.logic.terms import Atom, Struct, Var, make_list, resolve, term_text, unify
from teleor.runtime.beliefs import BeliefStore
from tests.fuzz.harness import ROOT, Outcome, run

EX = ROOT / "examples"
ONE_ARM = str(EX / "towers_one_arm.tr")
TWO_ARM = str(EX / "towers_two_arm.tr")


def ok_or_diagnostic(o: Outcome) -> Outcome:
    assert o.problem() is None, o.problem()
    return o


def write(tmp: Path, name: str, text: str) -> str:
    p = tmp / name
    p.write_text(text, encoding="utf-8")
    return str(p)


# ---------------------------------------------------------------- cyclic terms
@pytest.mark.parametrize("query", ["X = f(X)", "X = [a, ..X]", "f(X, Y) = f(Y, g(X))",
                                   "X = f(Y) & Y = g(X)", "p(X, X)"])
def test_a_query_that_would_build_a_cyclic_term_fails_and_terminates(
        query: str, tmp_path: Path) -> None:
    prog = write(tmp_path, "p.tr", "p(A, f(A))\n")
    o = ok_or_diagnostic(run(["query", prog, query, "--all"]))
    assert (o.code, o.out.strip()) == (1, "false")


def test_unification_has_the_occurs_check() -> None:
    x, y = Var("X"), Var("Y")
    trail: list[Var] = []
    assert not unify(x, Struct("f", (x,)), trail)
    assert not unify(Struct("g", (Struct("h", (y,)),)), y, [])
    assert unify(x, Struct("f", (y,)), trail) and term_text(resolve(x)) == "f(_G0)"


def test_a_guard_that_would_build_a_cyclic_term_does_not_hang(tmp_path: Path) -> None:
    prog = write(tmp_path, "g.tr", "percept go: ()\ndurative move: (num)\n"
                 "tel_start walk: ()\nwalk() {\n  X = f(X) ~> move(1)\n  go() ~> move(2)\n}\n")
    script = write(tmp_path, "s.jsonl", '{"t": 0, "percepts": ["go"]}\n')
    o = ok_or_diagnostic(run(["trace", prog, "--task", "walk()", "--percepts", script]))
    assert o.code == 0 and "start(move(2))" in o.out


def test_resolve_keeps_a_shared_subterm() -> None:
    shared = Struct("g", (1,))
    t = Struct("f", (shared, shared, make_list([shared])))
    assert term_text(resolve(t)) == "f(g(1), g(1), [g(1)])"


# ---------------------------------------------------------------- the compiled-relation crash
def test_the_two_arm_example_sub_tower_query_gives_every_answer() -> None:
    o = ok_or_diagnostic(run(["query", TWO_ARM, "sub_tower(L, table1)", "--facts",
                              str(EX / "towers_world.facts"), "--all"]))
    assert o.code == 0 and o.out.split("\n")[:3] == ["L = [3]", "L = [2, 3]", "L = [1, 2, 3]"]


# ---------------------------------------------------------------- times
@pytest.mark.parametrize("line,says", [
    ('{"t": Infinity}', "`Infinity` is not a JSON number"),
    ('{"t": NaN}', "`NaN` is not a JSON number"),
    ('{"t": 1e999}', "too large"),
    ('{"t": -1}', "the time must be a finite number of seconds, 0 or more"),
    ('{"t": 2}\n{"t": 1}', "time goes back: 1.0 after 2.0"),
])
def test_bad_times_in_a_percept_script_are_bad_script(line: str, says: str,
                                                      tmp_path: Path) -> None:
    script = write(tmp_path, "s.jsonl", line + "\n")
    o = ok_or_diagnostic(run(["trace", ONE_ARM, "--task", "makeTower([2, 1])",
                              "--percepts", script]))
    assert o.code == 2 and "[bad-script]" in o.err and says in o.err


@pytest.mark.parametrize("option,value", [
    ("--rate", "nan"), ("--rate", "0"), ("--latency", "-1"), ("--noise", "inf"),
    ("--max-sim-time", "nan"), ("--max-sim-time", "-5"), ("--fps", "inf")])
def test_bad_numbers_for_run_are_usage_errors(option: str, value: str) -> None:
    o = ok_or_diagnostic(run(["run", TWO_ARM, option, value, "--quiet"]))
    assert o.code == 2 and f"argument {option}: must be a finite number" in o.err


@pytest.mark.parametrize("value", ["nan", "inf", "-1"])
def test_bad_until_for_trace_is_a_usage_error(value: str) -> None:
    o = ok_or_diagnostic(run(["trace", ONE_ARM, "--task", "makeTower([2, 1])", "--percepts",
                              str(EX / "towers_percepts.jsonl"), "--until", value]))
    assert o.code == 2 and "argument --until" in o.err


# ---------------------------------------------------------------- bad input, a diagnostic
BIG = "7" * 5000


def test_an_integer_over_the_digit_limit_is_a_diagnostic_everywhere(tmp_path: Path) -> None:
    prog = write(tmp_path, "big.tr", f"p({BIG})\n")
    for argv in (["parse", prog], ["fmt", prog], ["check", "--no-z3", prog]):
        o = ok_or_diagnostic(run(argv))
        assert o.code == 1 and "too long" in o.out + o.err, argv
    o = ok_or_diagnostic(run(["query", ONE_ARM, f"X = {BIG}"]))
    assert o.code == 2 and "[syntax]" in o.err
    facts = write(tmp_path, "w.facts", f"seen({BIG})\n")
    o = ok_or_diagnostic(run(["query", ONE_ARM, "true", "--facts", facts]))
    assert o.code == 2 and "too long" in o.err
    script = write(tmp_path, "s.jsonl", json.dumps({"t": 0, "percepts": [f"on({BIG}, 1)"]}))
    o = ok_or_diagnostic(run(["trace", ONE_ARM, "--task", "makeTower([2, 1])",
                              "--percepts", script]))
    assert o.code == 2 and "[bad-script]" in o.err
    script = write(tmp_path, "s2.jsonl", '{"t": ' + BIG + "}\n")
    o = ok_or_diagnostic(run(["trace", ONE_ARM, "--task", "makeTower([2, 1])",
                              "--percepts", script]))
    assert o.code == 2 and "[bad-script]" in o.err
    layout = write(tmp_path, "l.json", '{"table1": [[' + BIG + "]]}")
    o = ok_or_diagnostic(run(["run", TWO_ARM, "--layout", layout, "--quiet"]))
    assert o.code == 2 and "[bad-layout]" in o.err


def test_a_computed_number_over_the_digit_limit_prints() -> None:
    eng = Engine(parse("sq(0, 10)\nsq(K, N) <= K > 0 & J = K - 1 & sq(J, M) & N = M * M\n"))
    answer = eng.ask("sq(13, N)")[0].text()
    assert answer == "N = 1" + "0" * 2 ** 13


@pytest.mark.parametrize("line", ["[]", "5", "null", '"x"'])
def test_json_lines_that_are_not_objects(line: str, tmp_path: Path) -> None:
    trace = write(tmp_path, "t.jsonl", line + "\n")
    o = ok_or_diagnostic(run(["conform", trace]))
    assert o.code == 2 and "[bad-trace]" in o.err
    script = write(tmp_path, "s.jsonl", line + "\n")
    o = ok_or_diagnostic(run(["trace", ONE_ARM, "--task", "makeTower([2, 1])",
                              "--percepts", script]))
    assert o.code == 2 and "[bad-script]" in o.err


def test_deeply_nested_json_in_layouts_scripts_and_traces(tmp_path: Path) -> None:
    deep = "[" * 100_000 + "]" * 100_000
    o = ok_or_diagnostic(run(["run", TWO_ARM, "--quiet", "--layout",
                              write(tmp_path, "l.json", '{"table1": ' + deep + "}")]))
    assert o.code == 2 and "nested too deeply" in o.err and "[bad-layout]" in o.err
    o = ok_or_diagnostic(run(["trace", ONE_ARM, "--task", "makeTower([2, 1])", "--percepts",
                              write(tmp_path, "s.jsonl", '{"t": 0, "add": ' + deep + "}")]))
    assert o.code == 2 and "[bad-script]" in o.err
    o = ok_or_diagnostic(run(["conform", write(tmp_path, "t.jsonl", deep)]))
    assert o.code == 2 and "[bad-trace]" in o.err


def test_duplicate_task_names(tmp_path: Path) -> None:
    o = ok_or_diagnostic(run(["trace", ONE_ARM, "--task", "a=makeTower([2, 1])", "--task",
                              "a=makeTower([4, 3])", "--percepts",
                              str(EX / "towers_percepts.jsonl")]))
    assert o.code == 2 and "two tasks are named `a`" in o.err


@pytest.mark.parametrize("option", ["--trace", "--record"])
def test_unwritable_output_paths_of_run(option: str, tmp_path: Path) -> None:
    for path, why in ((str(tmp_path), "it is a directory"),
                      (str(tmp_path / "missing" / "out"), "does not exist")):
        o = ok_or_diagnostic(run(["run", TWO_ARM, "--quiet", option, path]))
        assert o.code == 2 and why in o.err


def _trace(tmp_path: Path) -> str:
    o = run(["trace", ONE_ARM, "--task", "a=makeTower([2, 1])", "--task",
             "b=makeTower([4, 3])", "--percepts", str(EX / "towers_percepts.jsonl"),
             "--format", "jsonl"])
    assert o.code == 0
    return write(tmp_path, "t.jsonl", o.out)


def test_a_broken_tlatools_is_a_tool_error_not_a_rejected_trace(tmp_path: Path) -> None:
    trace = _trace(tmp_path)
    for body in ("echo garbage; exit 1", "echo 5; exit 1", "kill -SEGV $$"):
        tool = tmp_path / "tlatools"
        tool.write_text(f"#!/bin/sh\n{body}\n")
        os.chmod(tool, 0o755)
        o = ok_or_diagnostic(run(["conform", trace, "--tlatools", str(tool)]))
        assert o.code == 2 and "rejected" not in o.out and "error" in o.err, body


def test_conform_without_arbiter_events_is_a_usage_error(tmp_path: Path) -> None:
    o = run(["trace", str(EX / "bottle.tr"), "--task", "collect()", "--percepts",
             str(EX / "bottle_percepts.jsonl"), "--format", "jsonl"])
    assert o.code == 0 and '"event": "round"' in o.out
    single = write(tmp_path, "single.jsonl", o.out)
    for trace in (single, write(tmp_path, "empty.jsonl", "")):
        o = ok_or_diagnostic(run(["conform", trace]))
        assert o.code == 2 and "has no arbiter events" in o.err


# ---------------------------------------------------------------- wrong but quiet
@pytest.mark.parametrize("expr", ["- " * 301 + "Y", "-" * 301 + "Y", "- " * 150 + "(-1)",
                                  "- " * 120 + "(1 + Y)"])
def test_fmt_never_turns_a_valid_file_invalid(expr: str, tmp_path: Path) -> None:
    prog = write(tmp_path, "n.tr", f"p(X, Y) <= X = {expr}\n")
    assert run(["parse", prog]).code == 0
    o = ok_or_diagnostic(run(["fmt", "-i", prog]))
    assert o.code == 0
    assert run(["parse", prog]).code == 0
    assert run(["fmt", "--check", prog]).code == 0      # and it is a fixpoint


def test_a_facts_line_with_a_percepts_name_and_the_wrong_arity(tmp_path: Path) -> None:
    facts = write(tmp_path, "w.facts", "on(1, 2, 3)\non(1, table1)\n")
    o = ok_or_diagnostic(run(["query", ONE_ARM, "on(1, X)", "--facts", facts]))
    assert o.code == 2 and "`on` is a percept with 2 arguments, not 3  [bad-fact]" in o.err


def test_duplicate_keys_in_a_layout(tmp_path: Path) -> None:
    layout = write(tmp_path, "l.json", '{"table1": [[1, 2]],\n "table1": [[3]]}')
    o = ok_or_diagnostic(run(["run", TWO_ARM, "--quiet", "--layout", layout]))
    assert o.code == 2 and ':2:2: error: duplicate key "table1"' in o.err


@pytest.mark.parametrize("line,says", [
    ('{"t": 1, "message": []}', '"message" must be a term written as a string'),
    ('{"t": 1, "message": ["a", "b"]}', '"message" must be a term written as a string'),
    ('{"t": 1, "message": "hi", "from": []}', '"from" must be a term written as a string')])
def test_an_empty_message_is_not_dropped_silently(line: str, says: str,
                                                  tmp_path: Path) -> None:
    script = write(tmp_path, "s.jsonl", line + "\n")
    o = ok_or_diagnostic(run(["trace", ONE_ARM, "--task", "makeTower([2, 1])",
                              "--percepts", script]))
    assert o.code == 2 and says in o.err


@pytest.mark.parametrize("limit", ["0", "-1", "x"])
def test_query_limit_below_one_is_a_usage_error(limit: str) -> None:
    o = ok_or_diagnostic(run(["query", ONE_ARM, "on(X, Y)", f"--limit={limit}"]))
    assert o.code == 2 and "argument --limit" in o.err and o.out == ""


def test_length_error_names_both_variables() -> None:
    o = ok_or_diagnostic(run(["query", ONE_ARM, "length(L, N)"]))
    assert "length(L, N) needs a list or a count" in o.err


def test_a_query_breaking_a_relations_mode_says_so(tmp_path: Path) -> None:
    prog = write(tmp_path, "m.tr", "block ::= 1..3\npercept on: (block, block)\n"
                 "rel free(!block)\nfree(B) <= not on(_, B)\n")
    facts = write(tmp_path, "m.facts", "on(1, 2)\n")
    o = ok_or_diagnostic(run(["query", prog, "free(X)", "--facts", facts]))
    assert o.code == 1 and o.out.strip() == "false"
    assert "[unbound-input]" in o.err and "`X` may be unbound" in o.err
    o = ok_or_diagnostic(run(["query", prog, "free(1)", "--facts", facts]))
    assert o.code == 0 and o.err == ""
    o = ok_or_diagnostic(run(["query", TWO_ARM, "tower(L, table1)", "--facts",
                              str(EX / "towers_world.facts")]))
    assert o.code == 0 and o.err == ""    # answers found: nothing to warn about


# ---------------------------------------------------------------- linear loading keeps its checks
def test_a_big_batch_is_deduplicated_and_still_type_checked() -> None:
    prog = parse("block ::= 1..10\ntable ::= table1\nloc ::= table | block\n"
                 "percept on: (block, loc), count: (num)\n")
    store = BeliefStore(prog)
    batch = [Struct("on", (i % 10 + 1, Atom("table1"))) for i in range(5000)]
    batch += [Struct("on", (11, Atom("table1"))), Struct("count", (1.5,)),
              Struct("count", ("x",)), Struct("count", (1,)), Struct("count", (1.0,))]
    change = store.perceive(batch)
    assert len(store.snapshot().facts(("on", 2))) == 10
    assert [term_text(f) for f in store.snapshot().facts(("count", 1))] == ["count(1.5)",
                                                                           "count(1)"]
    assert sorted(r.fact for r in change.rejected) == ['count("x")', "on(11, table1)"]


# ---------------------------------------------------------------- terms that share subterms
def test_equal_terms_hash_alike_however_they_were_built() -> None:
    inner = Struct("g", (1,))
    hash(inner)                      # a subterm whose hash was taken before
    a, b = Struct("f", (inner,)), Struct("f", (Struct("g", (1,)),))
    assert a == b and hash(a) == hash(b) and b in {a}


def test_a_query_over_a_term_sharing_subterms_ends(tmp_path: Path) -> None:
    chain = " & ".join(f"X{i + 1} = f(X{i}, X{i})" for i in range(60))
    o = ok_or_diagnostic(run(["query", ONE_ARM, chain + " & Z = g(X60) & on(X60, W)"]))
    assert o.code == 1 and o.out.strip() == "false" and o.seconds < 10


def test_a_periodic_timer_and_a_far_off_until_end_with_a_warning(tmp_path: Path) -> None:
    script = write(tmp_path, "s.jsonl", '{"t": 0.0}\n')
    o = ok_or_diagnostic(run(["trace", str(EX / "bottle.tr"), "--task", "collect()",
                              "--percepts", script, "--until", "1e9", "--format", "jsonl"]))
    assert o.code == 0 and "timers fell due 10000 times" in o.out.splitlines()[-1]
