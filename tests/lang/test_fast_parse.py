"""The fast LALR driver (teleor/lang/lalr.py) and lark's parse tree + the tree walker build
the same program: the same nodes with the same spans, and the same diagnostics."""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from teleor.lang import ast as A
from teleor.lang import parser, printer
from tests.conftest import EXAMPLES
from tests.lang import strategies as S

ROOT = Path(__file__).resolve().parents[2]
CORPUS = sorted((ROOT / "tests" / "corpus").glob("*.qlg"))
SETTINGS = settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def dump(x: Any) -> Any:
    """A node as nested tuples of every field, spans included (spans take no part in the
    nodes' own equality)."""
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        return (type(x).__name__, *((f.name, dump(getattr(x, f.name)))
                                    for f in dataclasses.fields(x)))
    if isinstance(x, (tuple, list)):
        return tuple(dump(v) for v in x)
    return (type(x).__name__, x)


def both(text: str, file: str = "t.tr") -> tuple[parser.ParseResult, parser.ParseResult]:
    out = []
    for fast in (True, False):
        parser.FAST_PATH = fast
        try:
            out.append(parser.parse_text(text, file))
        finally:
            parser.FAST_PATH = True
    return out[0], out[1]


def assert_same(text: str) -> None:
    fast, slow = both(text)
    assert dump(fast.program) == dump(slow.program)
    assert [(x.code, x.span, x.message) for x in fast.diagnostics] == \
        [(x.code, x.span, x.message) for x in slow.diagnostics]


@pytest.mark.parametrize("path", EXAMPLES + CORPUS, ids=lambda p: p.name)
def test_examples_and_corpus_parse_the_same_both_ways(path: Path) -> None:
    fast, slow = both(path.read_text())
    assert fast.ok
    assert dump(fast.program) == dump(slow.program)


def test_the_benchmark_program_parses_the_same_both_ways() -> None:
    sys.path.insert(0, str(ROOT / "bench"))
    try:
        import parse as bench_parse  # bench/parse.py
    finally:
        sys.path.remove(str(ROOT / "bench"))
    assert_same(bench_parse.generate(300))


def test_the_fast_path_is_taken_for_good_items(monkeypatch: pytest.MonkeyPatch) -> None:
    """A good item never reaches lark's tree (so the benchmark measures the driver)."""
    def no_tree(*args: object, **kwargs: object) -> object:
        raise AssertionError("lark's tree was built for a good item")
    monkeypatch.setattr(parser, "_transform", no_tree)
    result = parser.parse_text(EXAMPLES[0].read_text(), "x.tr")
    assert result.ok and result.program.items


@SETTINGS
@given(S.programs, st.sampled_from(printer.DIALECTS))
def test_generated_programs_parse_the_same_both_ways(prog: A.Program, dialect: str) -> None:
    assert_same(printer.print_program(prog, dialect))


def _mutations(text: str, data: st.DataObject) -> str:
    for _ in range(data.draw(st.integers(1, 3))):
        i = data.draw(st.integers(0, len(text)))
        j = data.draw(st.integers(i, min(len(text), i + 12)))
        insert = data.draw(st.sampled_from(["", "(", ")", "{", "}", "~>", "&", "\n", ",", "'",
                                            '"', ".", "X", " while ", "-", "[", "]", "::",
                                            " min ", "1.5", "%", "\n  "]))
        text = text[:i] + insert + text[j:]
    return text


@SETTINGS
@given(st.sampled_from(EXAMPLES), st.data())
def test_mutated_examples_give_the_same_program_and_diagnostics(path: Path,
                                                                 data: st.DataObject) -> None:
    assert_same(_mutations(path.read_text(), data))


@pytest.mark.parametrize("text", [
    "p(X) <= q(X",  # unclosed
    "p { q ~> }",  # a missing action
    "p <= X = " + "- " * 450 + "1",  # nested deeper than the tree allows
    "p <= X = [1, ..T, 2]",  # a builder's error
    "def t ::= 3..1",  # a builder's error in a declaration
    "p(a) . q(b) .\nr(c",  # a good item beside a bad one
])
def test_bad_items_give_the_same_diagnostics_both_ways(text: str) -> None:
    fast, slow = both(text)
    assert not slow.ok
    assert [(x.code, x.span, x.message) for x in fast.diagnostics] == \
        [(x.code, x.span, x.message) for x in slow.diagnostics]


def test_queries_parse_the_same_both_ways() -> None:
    for q in ["tower(L, table1) & L = [_, ..]", "not on(X, Y) & X \\= a", "X > 3 + 4 * Y"]:
        got = []
        for fast in (True, False):
            parser.FAST_PATH = fast
            try:
                got.append(dump(parser.parse_query(q)))
            finally:
                parser.FAST_PATH = True
        assert got[0] == got[1]

