"""No input gives a Python traceback: only diagnostics with positions inside the file."""

from __future__ import annotations

import random
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from teleor import cli
from teleor.diagnostics import render_text
from teleor.lang.parser import parse_file, parse_text
from tests.conftest import EXAMPLES

VOCAB = ("p q(X) on( holding ) ( [ ] { } , ; & ~> ~+> <= -> :: ::= == || | . .. ? ?? ! : := "
         "+:= -> not once exists forall in mod while until min or_while commit_while min_time "
         "for wait repeat to def percept durative discrete tel tel_start tel_atomic rel fun act "
         "dyn resource task_start task_atomic ?- 1 2.5 -3 'q a' \"s\" X _ Blks [H|T] [a, ..] "
         "ag@host.x $g >>> <<< % /* */ \n \n\t  = \\= < > >= =< <> ++ + - * /").split(" ")


def check(text: str) -> None:
    result = parse_text(text, "f.tr")
    lines = max(1, text.count("\n") + 1)
    for diag in result.diagnostics:
        assert 0 <= diag.span.line < lines + 1, diag
        assert diag.span.column >= 0
        render_text(diag, text)


FUZZ = settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@FUZZ
@given(st.lists(st.sampled_from(VOCAB), max_size=40).map(" ".join))
def test_token_soup(text: str) -> None:
    check(text)


@FUZZ
@given(st.text(max_size=200))
def test_arbitrary_text(text: str) -> None:
    check(text)


@FUZZ
@given(st.sampled_from(EXAMPLES), st.data())
def test_mutated_examples(path: Path, data: st.DataObject) -> None:
    text = path.read_text()
    for _ in range(data.draw(st.integers(1, 4))):
        i = data.draw(st.integers(0, len(text)))
        j = data.draw(st.integers(i, min(len(text), i + 20)))
        insert = data.draw(st.sampled_from(["", "(", ")", "{", "}", "~>", "&", "\n", ",", "'",
                                            '"', "/*", ".", "X", " while "]))
        text = text[:i] + insert + text[j:]
    check(text)


def test_empty_and_blank_files() -> None:
    for text in ("", "\n\n", "   ", "% only a comment\n", "/* c */"):
        result = parse_text(text)
        assert result.ok and result.program.items == ()


@pytest.mark.parametrize("nest", [
    lambda n: "p <= q(" + "(" * n + "a" + ")" * n + ")",
    lambda n: "p <= q(" + "f(" * n + "a" + ")" * n + ")",
    lambda n: "f(" + "[" * n + "]" * n + ")",
    lambda n: "p " + "{ " * n + "} " * n,
    lambda n: "p <= X = " + " + ".join(["1"] * n),
    lambda n: "p <= " + "not " * n + "q",
    lambda n: "p <= X = " + "- " * n + "Y",
])
def test_ten_thousand_deep_nesting_is_an_error_not_a_crash(nest: object) -> None:
    text = nest(10_000)  # type: ignore[operator]
    result = parse_text(text)
    assert not result.ok
    assert [d.code.code for d in result.diagnostics] == ["too-deep"]


def test_long_flat_constructs_are_fine() -> None:
    assert parse_text("p <= " + " & ".join(["q"] * 10_000)).ok
    assert parse_text("f([" + ", ".join(map(str, range(10_000))) + "])").ok
    assert parse_text("p {\n" + "  a ~> b\n" * 5_000 + "}\n").ok


def test_nul_bytes_and_non_utf8(tmp_path: Path) -> None:
    garbage = tmp_path / "garbage.tr"
    rng = random.Random(1)
    garbage.write_bytes(bytes(rng.randrange(256) for _ in range(4096)))
    result = parse_file(str(garbage))
    assert not result.ok and result.diagnostics[0].code.code in ("not-utf8", "binary-file")
    latin = tmp_path / "latin.tr"
    latin.write_bytes(b"p(a).\nq('caf\xe9').\n")
    result = parse_file(str(latin))
    d = result.diagnostics[0]
    assert (d.code.code, d.span.line, d.span.column) == ("not-utf8", 1, 6)
    nul = tmp_path / "nul.tr"
    nul.write_bytes(b"p(a).\nq(\x00)\n")
    result = parse_file(str(nul))
    d = result.diagnostics[0]
    assert (d.code.code, d.span.line, d.span.column) == ("binary-file", 1, 2)


def test_missing_file_is_a_diagnostic(tmp_path: Path) -> None:
    result = parse_file(str(tmp_path / "nope.tr"))
    assert [d.code.code for d in result.diagnostics] == ["file-unreadable"]


def test_too_many_errors_stops_and_says_so() -> None:
    result = parse_text("p <= &\n" * 1000)
    codes = [d.code.code for d in result.diagnostics]
    assert codes.count("syntax") == 200 and codes[-1] == "too-many-errors"


def test_cli_never_shows_a_traceback(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.tr"
    bad.write_bytes(b"\xff\xfe p <= (((\x00")
    assert cli.main(["parse", str(bad)]) == 1
    assert cli.main(["fmt", str(bad)]) == 1
    out, err = capsys.readouterr()
    assert "Traceback" not in out + err


@pytest.mark.slow
def test_a_fifty_megabyte_file(tmp_path: Path) -> None:
    unit = (Path(EXAMPLES[0]).parent / "towers_two_arm.tr").read_text()
    big = tmp_path / "big.tr"
    copies = 50 * 1024 * 1024 // len(unit) + 1
    big.write_text(unit * copies)
    result = parse_file(str(big))
    assert result.ok
    assert len(result.program.items) == 37 * copies
