"""Terms from expressions written in program syntax (facts, percepts, messages, task calls).

The logic stage's own job: an expression of the AST becomes the term it denotes, its
arithmetic evaluated by the engine (:func:`term_of`); :func:`parse_term` reads one term
from text.  Everything that hands terms to the runtime (percept scripts, facts files, the
CLI's ``--task``, the network's wire format) builds them here, so no stage below the
runtime needs the runtime.
"""

from __future__ import annotations

from typing import Any

from teleor import diagnostics as d
from teleor.diagnostics import Diagnostic, DiagnosticError, Span
from teleor.lang import ast as A
from teleor.lang import parser
from teleor.logic.builtins import EvalError
from teleor.logic.compile import Context, Database, Scope, build
from teleor.logic.terms import Term, is_ground, resolve


def eval_diagnostic(err: EvalError, file: str) -> Diagnostic:
    """An evaluation fault in a written fact as a diagnostic at the fact's place."""
    span = err.span if err.span is not None else Span(0, 0, 0, 1)
    return Diagnostic.error(d.EVAL_ERROR, span, err.message, file)


def term_of(expr: A.Expr, db: Database) -> Term:
    """The term an expression denotes (arithmetic evaluated; variables stay variables)."""
    scope = Scope()
    tmpl = db.term(expr, scope)
    frame: list[Any] = [None] * scope.size
    return resolve(build(tmpl, frame, Context({})))


def parse_term(text: str, file: str = "<term>") -> A.Expr:
    """Parse ``text`` as one term (a fact, a message, an agent address such as
    ``bill@phone.home``), not as a condition; raise DiagnosticError if it is not one."""
    if "\n" in text or "\r" in text:
        raise DiagnosticError([Diagnostic.error(d.BAD_TERM, Span(0, 0, 0, 1),
                                                "a term is written on one line", file)])
    try:
        wrapped = parser.parse_query(f"term_({text})", file)
    except DiagnosticError:
        parser.parse_query(text, file)   # the same fault, at the user's own columns
        raise
    if not isinstance(wrapped, A.Call) or wrapped.name != "term_" or len(wrapped.args) != 1:
        raise DiagnosticError([Diagnostic.error(d.BAD_TERM, Span(0, 0, 0, 1),
                                                "not one term", file)])
    return wrapped.args[0]


def ground_fact(expr: A.Expr, db: Database) -> Term | None:
    """The ground term an expression denotes (arithmetic evaluated), or ``None``."""
    value = term_of(expr, db)
    return value if is_ground(value) else None
