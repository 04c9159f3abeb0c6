"""The grammar's LALR table: its few shift/reduce conflicts are the ones parser.py explains."""

from __future__ import annotations

import logging

from lark import Lark, logger

from teleor.lang.parser import GRAMMAR_PATH

EXPECTED = {  # rule that would reduce -> how many terminals it conflicts on
    "<cmp : sum>": 1, "<cmp : sum EQ sum>": 1, "<cmp : sum EQEQ sum>": 1,
    "<cmp : sum GE sum>": 1, "<cmp : sum GT sum>": 1, "<cmp : sum IN sum>": 1,
    "<cmp : sum LE sum>": 1, "<cmp : sum LT sum>": 1, "<cmp : sum NEQ sum>": 1,
    "<cmp : sum NEQ2 sum>": 1, "<rhs_body : acts>": 1,
    # the TeleoR 1.0 comparisons: the same `x = 1 - 2` reading as the others
    "<cmp : sum ONEEQ sum>": 1, "<cmp : sum SLT sum>": 1, "<cmp : sum SLE sum>": 1,
    "<cmp : sum SGT sum>": 1, "<cmp : sum SGE sum>": 1, "<cmp : sum NUMEQ sum>": 1,
    "<cmp : sum NUMNE sum>": 1,
    # `wait T repeat N op M`: the whole product is the repeat count
    "<primary : WAIT prod REPEAT prod>": 8,
    # `[L =? A <> B :: C]`: a `::` after a pattern segment is the segment's test
    "<pat_seg : power>": 1, "<pat_seg : power SLASH power>": 1,
    # `-X ** 2` is `-(X ** 2)`
    "<power : unary>": 1,
    # `f: g(int) -> int`: `g(int) -> int` is read as a function type
    "<simple_type : FUNCTOR LPAR arg_types RPAR>": 1,
    # `repeat repeat A until C`: the `until` belongs to the inner repeat
    "<qact : REPEAT qact>": 1,
}


class _Collect(logging.Handler):
    def __init__(self) -> None:
        super().__init__()
        self.records: list[str] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.records.append(record.getMessage())


def test_only_the_known_shift_reduce_conflicts() -> None:
    handler = _Collect()
    logger.addHandler(handler)
    old = logger.level
    logger.setLevel(logging.DEBUG)
    try:
        Lark.open(str(GRAMMAR_PATH), parser="lalr", debug=True)
    finally:
        logger.setLevel(old)
        logger.removeHandler(handler)
    found: dict[str, int] = {}
    lines = "\n".join(handler.records).splitlines()
    for i, line in enumerate(lines):
        if line.startswith("Shift/Reduce conflict"):
            rule = lines[i + 1].strip().lstrip("* ").strip()
            found[rule] = found.get(rule, 0) + 1
    assert found == EXPECTED
