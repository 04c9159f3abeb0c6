"""Modes inside moded types: they may only become less restrictive inward (TeleoR 1.0
manual 5.1), and an `mrel` argument may not mix `!` and non-`!` modes (4.10.2.3)."""

from __future__ import annotations

from teleor.check import check_program
from teleor.lang.parser import parse_text

BODY = """
dyn d(int, int)
p(L, N) <= d(N, _) & L = [N]
"""


def codes(decl: str, code: str = "mrel-mixed-mode") -> list[tuple[str, int, int]]:
    result = parse_text(decl + BODY, "m.qlg")
    assert result.ok, result.diagnostics
    return [(x.code.code, x.span.line, x.span.column)
            for x in check_program(result.program, "m.qlg", z3=False).diagnostics
            if x.code.code == code]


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
    assert codes("rel p(!list(?int), ?int)", "mode-order") == []


def test_an_inner_mode_more_restrictive_than_the_one_around_it_is_reported_at_it() -> None:
    order = "mode-order"
    assert codes("rel p(?list(!int), ?int)", order) == [(order, 0, 13)]
    assert codes("act p(??list(?int), ?int)", order) == [(order, 0, 14)]
    assert codes("rel p(!list(?list(!int)), ?int)", order) == [(order, 0, 19)]
    for ok in ("rel p(!list(?int), ?int)", "rel p(?list(??int), ?int)",
               "rel p(!list(!int), ?int)", "rel p(?list(int), ?int)"):
        assert codes(ok, order) == [], ok


def test_a_code_type_s_parameters_have_modes_of_their_own() -> None:
    order = "mode-order"
    assert codes("rel p(?rel(!int), ?int)", order) == []
    assert codes("rel p(!rel(?list(!int)), ?int)", order) == [(order, 0, 18)]


def test_the_message_names_the_argument_and_the_modes() -> None:
    result = parse_text("mrel p(!list(?int), ?int)" + BODY, "m.qlg")
    [diag] = [x for x in check_program(result.program, "m.qlg", z3=False).diagnostics
              if x.code.code == "mrel-mixed-mode"]
    assert diag.is_error
    assert "argument 1" in diag.message and "`!`" in diag.message and "`?`" in diag.message
