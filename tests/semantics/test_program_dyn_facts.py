"""Facts of a ``dyn`` relation written in the program text are the agent's initial beliefs
(TeleoR 1.0 manual 4.10.2.1: dynamic relations are defined by facts that actions update),
so ``forget`` removes them and ``remember`` adds beside them; facts of a ``percept``
relation written in the text are the percepts until the first percept batch replaces
them.  Round 1 compiled them as fixed clauses: ``forget`` did nothing and the rule that
forgets kept firing."""

from __future__ import annotations

from pathlib import Path

import pytest

from teleor.cli import main

PROGRAM = """\
dyn todo(int)
percept seen(int)
todo(1)
todo(2)
seen(7)
tel go()
go() {
  todo(N) ~> () ++ forget([todo(N)])
  seen(7) ~> ()
  true ~> ()
}
"""

SCRIPT = "".join(f'{{"t": {t}.0, "percepts": ["seen({t})"]}}\n' for t in range(1, 5))


def fired(tmp_path: Path, capsys: pytest.CaptureFixture[str], program: str = PROGRAM
          ) -> list[str]:
    prog = tmp_path / "p.qlg"
    prog.write_text(program)
    script = tmp_path / "s.jsonl"
    script.write_text(SCRIPT)
    assert main(["trace", str(prog), "--task", "go()", "--percepts", str(script)]) == 0
    return [" ".join(x.split()[1:]) for x in capsys.readouterr().out.splitlines()
            if "go()#" in x]


def test_forget_removes_a_fact_written_in_the_program(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # each todo fact is forgotten once, in the text's order; then the rule no longer fires
    lines = fired(tmp_path, capsys)
    assert [x for x in lines if "forget" in x] == ["go()#1 forget todo(1)",
                                                   "go()#1 forget todo(2)"]
    assert lines[-1] == "go()#3"


def test_a_percept_written_in_the_program_is_replaced_by_the_first_batch(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # seen(7) of the text is a percept: the first batch (seen(1)) replaces it, so rule 2
    # never fires (as a fixed clause it would fire in every round)
    program = PROGRAM.replace("todo(1)\ntodo(2)\n", "")
    assert set(fired(tmp_path, capsys, program)) == {"go()#3"}


def test_a_query_sees_the_program_s_dyn_facts(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    prog = tmp_path / "p.qlg"
    prog.write_text(PROGRAM)
    assert main(["query", str(prog), "todo(X)", "--all"]) == 0
    assert capsys.readouterr().out.split("\n")[:2] == ["X = 1", "X = 2"]


def test_an_initial_fact_the_store_refuses_is_reported_not_dropped() -> None:
    from teleor.lang.parser import parse
    from teleor.logic.terms import Struct
    from teleor.runtime.beliefs import BeliefStore
    store = BeliefStore(parse("percept seen(int)\n"), percepts=[Struct("seen", ("x",))])
    change = store.perceive([Struct("seen", (1,))])
    assert [r.fact for r in change.rejected] == ['seen("x")']
    assert store.perceive([]).rejected == ()


def test_a_fact_that_computes_its_arguments_stays_a_clause_and_is_asked(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # `p($lim + 1)` needs the globals: it is not evaluated at load (it once crashed every
    # agent), it is a clause asked with the agent's globals, beside the beliefs
    prog = tmp_path / "g.qlg"
    prog.write_text("int lim := 3\ndyn p(int)\np($lim + 1)\np(7)\ndurative act(int)\n"
                    "tel go()\ngo() {\n  p(X) ~> act(X)\n  true ~> ()\n}\n")
    script = tmp_path / "s.jsonl"
    script.write_text('{"t": 0.0, "percepts": []}\n')
    assert main(["trace", str(prog), "--task", "go()", "--percepts", str(script)]) == 0
    assert "start(act(4))" in capsys.readouterr().out
    assert main(["query", str(prog), "p(X)", "--all"]) == 0
    assert capsys.readouterr().out.split("\n")[:2] == ["X = 4", "X = 7"]
