"""The grammar's LALR table: its few shift/reduce conflicts are the ones parser.py explains."""

from __future__ import annotations

import logging

from lark import Lark, logger

from teleor.lang.parser import GRAMMAR_PATH

EXPECTED = {  # rule that would reduce -> how many terminals it conflicts on
    "<cmp : sum>": 1, "<cmp : sum EQ sum>": 1, "<cmp : sum EQEQ sum>": 1,
    "<cmp : sum GE sum>": 1, "<cmp : sum GT sum>": 1, "<cmp : sum IN sum>": 1,
    "<cmp : sum LE sum>": 1, "<cmp : sum LT sum>": 1, "<cmp : sum NEQ sum>": 1,
    "<cmp : sum NEQ2 sum>": 1, "<primary : WAIT prod REPEAT prod>": 3, "<rhs_body : acts>": 1,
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
