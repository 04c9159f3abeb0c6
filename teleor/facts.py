"""Facts files read into a BeliefStore, and the query tool's warnings.

Turning written terms into terms is the logic stage's job (:mod:`teleor.logic.ground`);
its names are re-exported here for the callers (CLI, shell, tests) that import them from
this module."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from teleor import diagnostics as d
from teleor.diagnostics import Diagnostic, Span
from teleor.lang import ast as A
from teleor.lang import parser
from teleor.logic.builtins import EvalError
from teleor.logic.compile import Database
from teleor.logic.ground import eval_diagnostic, ground_fact, parse_term, term_of
from teleor.logic.solve import Query
from teleor.logic.terms import Term
from teleor.runtime.beliefs import BeliefStore, Update, fact_key

__all__ = ["LoadedFacts", "eval_diagnostic", "ground_fact", "load_facts_file", "mode_warnings",
           "parse_term", "term_of", "unknown_relations"]


@dataclass
class LoadedFacts:
    facts: list[Term] = field(default_factory=list)
    diagnostics: list[Diagnostic] = field(default_factory=list)
    source: str | None = None


def load_facts_file(path: str, db: Database, store: BeliefStore) -> LoadedFacts:
    """Read a facts file into ``store``: declared percepts as percepts (checked against their
    types), everything else as beliefs.  Every refused line is a diagnostic."""
    out = LoadedFacts()
    result = parser.parse_file(path)
    out.source = result.source
    out.diagnostics.extend(result.diagnostics)
    percepts: list[Term] = []
    beliefs: list[Term] = []
    for item in result.program.items:
        if not isinstance(item, A.RelRule) or item.body is not None or item.commit is not None:
            out.diagnostics.append(Diagnostic.error(
                d.BAD_FACT, item.span, "a facts file holds facts only, one per line "
                "(no rules or declarations)", path))
            continue
        try:
            fact = ground_fact(item.head, db)
        except EvalError as err:
            out.diagnostics.append(eval_diagnostic(err, path))
            continue
        if fact is None:
            out.diagnostics.append(Diagnostic.error(
                d.BAD_FACT, item.span, "a fact must be ground: it has a variable", path))
            continue
        key = fact_key(fact)
        if key not in store.percept_decls and key is not None and key not in db.declared \
                and key not in db.preds:
            arities = sorted(n for name, n in store.percept_decls if name == key[0])
            if arities:   # a percept's name with the wrong number of arguments
                out.diagnostics.append(Diagnostic.error(
                    d.BAD_FACT, item.span, f"`{key[0]}` is a percept with "
                    f"{' or '.join(map(str, arities))} argument"
                    f"{'s' if arities != [1] else ''}, not {key[1]}", path))
                continue
        (percepts if key in store.percept_decls else beliefs).append(fact)
        out.facts.append(fact)
    change = store.apply(Update(add=percepts, remember=beliefs, new_percepts=True))
    spans: dict[str, Span] = {}
    if change.rejected:     # where each refused fact is written (the first line of it)
        for it in result.program.items:
            if isinstance(it, A.RelRule):
                spans.setdefault(_text_of(it, result.source), it.span)
    for rej in change.rejected:
        span = spans.get(rej.fact, Span(0, 0, 0, 1))
        out.diagnostics.append(Diagnostic.warning(
            d.REJECTED_FACT, span, f"`{rej.fact}` not stored: {rej.reason}", path))
    return out


def _text_of(item: A.RelRule, source: str) -> str:
    from teleor.lang.printer import print_expr
    return print_expr(item.head)


def mode_warnings(query: Query, program: A.Program) -> list[Diagnostic]:
    """Warnings for calls in a query that break a declared relation's modes (a `!`
    argument not ground where it is called): the relation is not written to answer such
    a call, so its answers (or its `false`) cannot be trusted."""
    from teleor.check.modes import _Flow, _Modes
    cond = getattr(query, "cond", None)
    if cond is None:
        return []
    checker = _Modes(program, "<query>")
    _Flow(checker, set(), "in the query").cond(cond)
    return [Diagnostic.warning(x.code, x.span, x.message + ": the answers may be wrong or "
                               "missing", x.file) for x in checker.diags]


def unknown_relations(query: Query, db: Database, facts: Any) -> list[Diagnostic]:
    """Warnings for calls in a query to relations that nothing defines or provides."""
    out: list[Diagnostic] = []
    cond = getattr(query, "cond", None)
    if cond is None:
        return out
    for c in A.condition_atoms(cond):
        if isinstance(c, (A.Call, A.Atom)):
            key = (c.name, len(c.args)) if isinstance(c, A.Call) else (c.name, 0)
            if not db.knows(key) and key not in facts and key not in (("not", 1), ("once", 1)):
                out.append(Diagnostic.warning(
                    d.UNKNOWN_RELATION, c.span,
                    f"`{key[0]}/{key[1]}` is not defined, declared or given as facts; "
                    "it has no answers", "<query>"))
    return out
