"""parse_text pauses the cyclic garbage collector while it parses and leaves it as it
found it: on after a good file, a bad file, or a file the builders reject; off if the
caller had switched it off."""

from __future__ import annotations

import gc

import pytest

from teleor.lang import parser

_GOOD = "percept on: (block, block)\np(X) <= on(X, Y) & q(Y)\n"
_BAD = "p(X) <= on(X, Y) &\nq(a b)\n"
_REJECTED = "def t ::= 5..1\n"  # a builder's error: an empty range


@pytest.mark.parametrize("text", [_GOOD, _BAD, _REJECTED])
def test_collector_restored(text: str) -> None:
    seen: list[bool] = []
    real = parser._parse_text

    def spy(t: str, f: str) -> parser.ParseResult:
        seen.append(gc.isenabled())
        return real(t, f)

    assert gc.isenabled()
    parser._parse_text = spy  # type: ignore[assignment]
    try:
        result = parser.parse_text(text, "t.tr")
    finally:
        parser._parse_text = real
    assert seen == [False]  # paused while parsing
    assert gc.isenabled()
    assert result.ok == (text == _GOOD)
    gc.disable()
    try:
        parser.parse_text(text, "t.tr")
        assert not gc.isenabled()  # the caller's choice is kept
    finally:
        gc.enable()


def test_collector_restored_when_parsing_raises(monkeypatch: pytest.MonkeyPatch) -> None:
    def boom(t: str, f: str) -> parser.ParseResult:
        raise RuntimeError("boom")

    monkeypatch.setattr(parser, "_parse_text", boom)
    with pytest.raises(RuntimeError):
        parser.parse_text(_GOOD)
    assert gc.isenabled()
