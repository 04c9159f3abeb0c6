"""`mrel` declarations with mixed modes are errors (TeleoR 1.0 manual, 4.10.2.3)."""

from __future__ import annotations

from teleor.check import check_program
from teleor.lang.parser import parse_text

BODY = """
dyn d(int, int)
p(L, N) <= d(N, _) & L = [N]
"""


def codes(decl: str) -> list[tuple[str, int, int]]:
    result = parse_text(decl + BODY, "m.qlg")
    assert result.ok, result.diagnostics
    return [(x.code.code, x.span.line, x.span.column)
            for x in check_program(result.program, "m.qlg", z3=False).diagnostics
            if x.code.code == "mrel-mixed-mode"]


def test_an_argument_mixing_ground_and_non_ground_modes_is_reported_at_it() -> None:
    assert codes("mrel p(!list(?int), ?int)") == [("mrel-mixed-mode", 0, 7)]
    assert codes("mrel p(?list(!int), ?int)") == [("mrel-mixed-mode", 0, 7)]
    assert codes("mrel p(!int, ?list(?list(!int)))") == [("mrel-mixed-mode", 0, 13)]


def test_wholly_ground_or_wholly_non_ground_arguments_are_accepted() -> None:
    for decl in ("mrel p(!list(int), ?int)", "mrel p(!list(!int), ?int)",
                 "mrel p(?list(?int), ?int)", "mrel p(!int, ?int)",
                 "mrel p(!int, ?list(?list(??int)))"):
        assert codes(decl) == [], decl


def test_a_plain_rel_may_mix_modes() -> None:
    assert codes("rel p(!list(?int), ?int)") == []


def test_the_message_names_the_argument_and_the_modes() -> None:
    result = parse_text("mrel p(!list(?int), ?int)" + BODY, "m.qlg")
    [diag] = [x for x in check_program(result.program, "m.qlg", z3=False).diagnostics
              if x.code.code == "mrel-mixed-mode"]
    assert diag.is_error
    assert "argument 1" in diag.message and "`!`" in diag.message and "`?`" in diag.message
