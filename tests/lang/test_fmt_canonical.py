"""`teleor fmt`: the shipped examples are canonical, and the printer keeps the blank lines a
reader relies on (after a file's header comment, between comment blocks), sets a
procedure's declaration right above it, and breaks a long rule after its arrow."""

from __future__ import annotations

from pathlib import Path

import pytest

from teleor.cli import main
from teleor.lang import parser, printer
from tests.conftest import EXAMPLES


def fmt(text: str, dialect: str = "paper") -> str:
    result = parser.parse_text(text)
    assert result.ok, [d.message for d in result.diagnostics]
    return printer.print_program(result.program, dialect)


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_every_shipped_example_is_canonical(path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    status = main(["fmt", "--check", str(path)])
    assert status == 0, capsys.readouterr().out


def test_the_check_finds_an_example_that_is_not_canonical(tmp_path: Path,
                                                          capsys: pytest.CaptureFixture[str]) -> None:
    src = EXAMPLES[0].read_text()
    bad = tmp_path / EXAMPLES[0].name
    bad.write_text(src.replace(" ~> ", "  ~>  ", 1))
    assert main(["fmt", "--check", str(bad)]) == 1
    assert "would be reformatted" in capsys.readouterr().out


def test_a_header_comments_blank_line_is_kept() -> None:
    text = "% A program.\n% Two lines of header.\n\nthing ::= a | b\npercept p: (thing)\n"
    assert fmt(text) == text


def test_blank_lines_between_comment_blocks_are_kept_and_none_are_added() -> None:
    text = ("% header\n\n% about the types\nthing ::= a | b\n\n% about the percepts\n"
            "percept p: (thing)\n% no blank above this one\npercept q: (thing)\n")
    assert fmt(text) == text


def test_several_blank_lines_become_one() -> None:
    assert fmt("% header\n\n\n\nthing ::= a | b\n") == "% header\n\nthing ::= a | b\n"


def test_a_procedures_declaration_sits_above_it_and_procedures_are_set_apart() -> None:
    text = ("% h\nthing ::= a | b\npercept p: (thing)\ndurative go: (thing)\n"
            "task_start f: (thing)\nf(X) {\n  p(X) ~> ()\n  true ~> go(X)\n}\n"
            "g: ()\ng() {\n  true ~> f(a)\n}\n")
    out = fmt(text)
    assert "task_start f: (thing)\nf(X) {" in out
    assert "}\n\ng: ()\ng() {" in out
    assert fmt(out) == out


def test_a_long_rule_is_broken_after_its_arrow_and_reads_back_the_same() -> None:
    long_args = ", ".join(f"Argument{i}" for i in range(8))
    text = (f"percept p: (num)\ndurative go: (num)\ntask_start f: ()\nf() {{\n"
            f"  p(X) & X > 1 ~> go({long_args})\n  true ~> ()\n}}\n")
    out = fmt(text)
    lines = out.splitlines()
    assert "  p(X) & X > 1 ~>" in lines
    assert f"    go({long_args})" in lines
    assert all(len(line) <= printer.MAX_WIDTH for line in lines)
    assert parser.parse_text(out).program == parser.parse_text(text).program
    assert fmt(out) == out
    for dialect in printer.DIALECTS:  # the same in the other spelling, with or without comments
        again = fmt(out, dialect)
        assert parser.parse_text(again).program == parser.parse_text(text).program


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_fmt_is_idempotent_and_keeps_the_program_whatever_the_blank_lines(path: Path) -> None:
    import random
    src = path.read_text()
    original = parser.parse_text(src).program
    lines = src.splitlines()
    for seed in range(5):
        rnd = random.Random(seed)
        out: list[str] = []
        for line in lines:              # blank lines added or removed between items
            if line and not line[0].isspace() and line[0] != "}" and rnd.random() < 0.4:
                out.extend([""] * rnd.randint(1, 3))
            if line == "" and rnd.random() < 0.5:
                continue
            out.append(line)
        text = "\n".join(out) + "\n"
        dialect = "teleor1" if path.suffix == ".qlg" else "paper"
        once = fmt(text, dialect)
        assert parser.parse_text(once).program == original
        assert fmt(once, dialect) == once
        assert "\n\n\n" not in once
