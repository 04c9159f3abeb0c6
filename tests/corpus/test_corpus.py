"""The TeleoR 1.0 corpus: programs written for this project in the style of the 1.0
examples.  Each one parses, prints and re-parses to the same AST in both dialects, passes
``teleor check`` without an error, and -- where it has a ``.expect`` file -- gives the
expected answers to queries and the expected effects of actions.

``NAME.expect`` holds blocks separated by blank lines:

    ?- query                       ! every answer, in order, as `teleor query --all` prints
    X = 1, Y = a
    ...                            ! (`false` for none)

    @- procedure_call              ! a task's first round: `do: action` for each robot action

    !- action_call                 ! run an action rule against the facts
    write: text\\n                  ! what it wrote (escapes \\n), then its effects:
    remember: fact / forget: fact / send: msg to addr / task: start call name /
    global: name = value / error: code
"""

from __future__ import annotations

from pathlib import Path

import pytest

from teleor.check import check_program
from teleor.facts import load_facts_file
from teleor.lang import consult, parser, printer
from teleor.lang import ast as A
from teleor.logic.solve import Engine
from teleor.logic.terms import term_text
from teleor.runtime.beliefs import BeliefStore
from teleor.runtime.evaluator import Program, TaskError, run_action

HERE = Path(__file__).parent
PROGRAMS = sorted(HERE.glob("*.qlg"))
IDS = [p.stem for p in PROGRAMS]


def load(path: Path) -> A.Program:
    result = consult.load_file(str(path))
    assert result.ok, [f"{d.span}: {d.message}" for d in result.diagnostics]
    return result.program


@pytest.mark.parametrize("path", PROGRAMS, ids=IDS)
def test_corpus_program_round_trips_in_both_dialects(path: Path) -> None:
    result = parser.parse_file(str(path))
    assert result.ok, [f"{d.span}: {d.message}" for d in result.diagnostics]
    prog = result.program
    for dialect in printer.DIALECTS:
        text = printer.print_program(prog, dialect)
        again = parser.parse_text(text)
        assert again.ok, (dialect, [d.message for d in again.diagnostics], text)
        assert again.program == prog, dialect
        # printing is a fixed point, comments included
        assert printer.print_program(again.program, dialect) == text


@pytest.mark.parametrize("path", PROGRAMS, ids=IDS)
def test_corpus_program_checks_without_errors(path: Path) -> None:
    prog = load(path)
    out = check_program(prog, str(path), z3=True, timeout_ms=2000)
    assert not out.errors, [f"{d.span}: {d.message} [{d.code.code}]" for d in out.errors]


def _blocks(path: Path) -> list[list[str]]:
    blocks: list[list[str]] = [[]]
    for line in path.read_text().splitlines():
        if not line.strip():
            if blocks[-1]:
                blocks.append([])
            continue
        blocks[-1].append(line)
    return [b for b in blocks if b]


EXPECTS = sorted(HERE.glob("*.expect"))


def _effects(prog: Program, call: str, facts: object, globals_: dict[str, int | float]
             ) -> list[str]:
    from teleor.facts import term_of
    term = term_of(parser.parse_query(call), prog.db)  # type: ignore[arg-type]
    try:
        out = run_action(prog, term, facts, globals_)  # type: ignore[arg-type]
    except TaskError as err:
        return [f"error: {err.code}"]
    lines = []
    if out.output:
        lines.append("write: " + "".join(out.output).replace("\n", "\\n"))
    lines += [f"forget: {term_text(f)}" for f in out.forget]
    lines += [f"remember: {term_text(f)}" for f in out.remember]
    lines += [f"send: {term_text(m)} to {term_text(t)}" for m, t in out.messages]
    lines += [f"task: {kind} {term_text(c) if c is not None else '-'} "
              f"{term_text(n) if n is not None else '-'}" for kind, c, n in out.tasks]
    lines += [f"global: {k} = {v}" for k, v in sorted(out.globals.items())]
    return lines


def _first_round(prog: Program, call: str, facts: object) -> list[str]:
    """The robot actions of a task's first round (``@- call`` blocks), its ``++`` writes."""
    from teleor.facts import term_of
    from teleor.runtime.evaluator import Evaluator
    term = term_of(parser.parse_query(call), prog.db)  # type: ignore[arg-type]
    out = Evaluator(prog, term).step(facts, 0.0)  # type: ignore[arg-type]
    if out.error is not None:
        return [f"error: {out.error.code}"]
    lines = [f"do: {term_text(a)}" for a in out.actions]
    if out.output:
        lines.append("write: " + "".join(out.output).replace("\n", "\\n"))
    return lines + [f"remember: {term_text(f)}" for f in out.remember]


@pytest.mark.parametrize("expect", EXPECTS, ids=[p.stem for p in EXPECTS])
def test_corpus_program_gives_the_expected_results(expect: Path) -> None:
    prog = load(expect.with_suffix(".qlg"))
    engine = Engine(prog)
    store = BeliefStore(prog)
    facts_path = expect.with_suffix(".facts")
    if facts_path.exists():
        loaded = load_facts_file(str(facts_path), engine.db, store)
        assert not loaded.diagnostics, [d.message for d in loaded.diagnostics]
    snap = store.snapshot()
    program = Program(prog)
    checked = 0
    for block in _blocks(expect):
        head, want = block[0], block[1:]
        if head.startswith("?- "):
            got = [a.text() for a in engine.query(head[3:]).answers(snap, snap.globals)]
            assert got == (want if want != ["false"] else []), head
        elif head.startswith("@- "):
            assert _first_round(program, head[3:], snap) == want, head
        else:
            assert head.startswith("!- "), head
            assert _effects(program, head[3:], snap, dict(snap.globals)) == want, head
        checked += 1
    assert checked
