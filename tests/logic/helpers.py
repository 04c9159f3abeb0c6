from __future__ import annotations

import textwrap

from teleor.lang.parser import parse
from teleor.logic.compile import FactTable
from teleor.logic.solve import Engine
from teleor.logic.terms import Term
from teleor.runtime.beliefs import fact_key, fact_row


def facts(*terms: Term) -> dict[tuple[str, int], FactTable]:
    rows: dict[tuple[str, int], list[tuple[Term, ...]]] = {}
    for t in terms:
        key = fact_key(t)
        assert key is not None
        rows.setdefault(key, []).append(fact_row(t))
    return {k: FactTable(v) for k, v in rows.items()}


def ask(src: str, query: str, given: dict[tuple[str, int], FactTable] | None = None,
        limit: int | None = None) -> list[str]:
    prog = parse(textwrap.dedent(src))
    return [a.text() for a in Engine(prog).ask(query, given or {}, limit=limit)]
