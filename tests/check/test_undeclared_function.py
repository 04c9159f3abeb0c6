"""A call used as a number that is no declared function is reported as such
(`target/1` is not declared), not as "`target(1)` is not a number"."""

from __future__ import annotations

from teleor.check import check_program
from teleor.lang.parser import parse_text

HEAD = "percept dist: (num)\npercept seen: (term)\ndurative move: (num)\ntask_start go: ()\n"


def codes_and_messages(body: str, extra: str = "") -> list[tuple[str, str]]:
    result = parse_text(HEAD + extra + "go() {\n" + body + "  true ~> ()\n}\n", "t.tr")
    assert result.ok, [d.message for d in result.diagnostics]
    return [(d.code.code, d.message) for d in check_program(result.program, "t.tr").diagnostics
            if d.is_error]


def test_an_undefined_call_compared_as_a_number() -> None:
    errs = codes_and_messages("  dist(D) & D > target(1) ~> move(1.0)\n")
    assert len(errs) == 1 and errs[0][0] == "undeclared-function"
    assert errs[0][1].startswith("`target/1` is not declared")
    assert "fun target(num) -> num" in errs[0][1]


def test_a_function_with_rules_but_no_declaration() -> None:
    errs = codes_and_messages("  dist(D) & D >= target(D, 2) ~> move(1.0)\n",
                              "target(M, N) -> M * N\n")
    assert errs == [("undeclared-function", "function `target/2` is not declared: it has "
                     "rules, but a function needs a type declaration, e.g. "
                     "`fun target(num, num) -> num`")]


def test_a_numeric_argument_and_an_arithmetic_operand() -> None:
    errs = codes_and_messages("  dist(D) ~> move(speed(D))\n")
    assert [c for c, _ in errs] == ["undeclared-function"] and "`speed/1`" in errs[0][1]
    errs = codes_and_messages("  dist(D) & D + gap(D) > 1 ~> move(1.0)\n")
    assert [c for c, _ in errs] == ["undeclared-function"] and "`gap/1`" in errs[0][1]


def test_declared_functions_and_data_terms_are_fine() -> None:
    assert codes_and_messages("  dist(D) & D > target(1) ~> move(1.0)\n",
                              "fun target(num) -> num\ntarget(M) -> M * 2\n") == []
    assert codes_and_messages("  seen(f(1)) & dist(D) & D > abs(-2) ~> move(1.0)\n") == []
