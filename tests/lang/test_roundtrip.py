"""parse(print(ast)) == ast, in both dialects, for generated ASTs and for the examples."""

from __future__ import annotations

from hypothesis import HealthCheck, given, settings

from teleor.lang import ast as A
from teleor.lang import parser, printer
from tests.lang import strategies as S

SETTINGS = settings(max_examples=300, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow])


def reparse(prog: A.Program, dialect: str) -> A.Program:
    text = printer.print_program(prog, dialect)
    result = parser.parse_text(text)
    assert result.ok, (text, [d.message for d in result.diagnostics])
    return result.program


@SETTINGS
@given(S.programs)
def test_generated_programs_round_trip_in_the_paper_dialect(prog: A.Program) -> None:
    assert reparse(prog, "paper") == prog


@SETTINGS
@given(S.programs)
def test_generated_programs_round_trip_in_the_teleor1_dialect(prog: A.Program) -> None:
    assert reparse(prog, "teleor1") == prog


@SETTINGS
@given(S.terms_all)
def test_generated_terms_round_trip_inside_a_fact(term: A.Expr) -> None:
    prog = A.Program((A.RelRule(A.Call("fact", (term,)), None, None),))
    assert reparse(prog, "paper") == prog


@SETTINGS
@given(S.conds)
def test_generated_conditions_round_trip_as_a_rule_body(cond: A.Cond) -> None:
    prog = A.Program((A.RelRule(A.Atom("p"), None, cond),))
    assert reparse(prog, "teleor1") == prog


def test_printing_is_a_fixed_point(example_programs: dict[str, A.Program]) -> None:
    for name, prog in example_programs.items():
        for dialect in printer.DIALECTS:
            once = printer.print_program(prog, dialect)
            twice = printer.print_program(parser.parse(once), dialect)
            assert once == twice, name
