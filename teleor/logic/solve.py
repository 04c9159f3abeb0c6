"""Asking questions: first answer, all answers, and negation as failure.

:class:`Engine` wraps a compiled :class:`~teleor.logic.compile.Database`.  A query is a
condition (AST or text); an answer maps the query's named variables to ground-or-not terms
resolved at the moment of the answer.  Runtime faults surface as :class:`EvalError` with the
span of the offending call.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Iterator, Mapping

from teleor.lang import ast as A
from teleor.lang.parser import parse_query
from teleor.logic.builtins import EvalError
from teleor.logic.compile import (Context, Database, FactSource, FactTable, Goal, Key, Scope,
                                  too_deep)
from teleor.logic.goals import CallKind, GCall
from teleor.logic.relations import Pred
from teleor.logic.templates import SEval, SFun, Slot, build
from teleor.logic.terms import Term, Var, resolve, term_text, undo

__all__ = ["Answer", "Engine", "EvalError", "Query", "facts_from"]


@dataclass(frozen=True)
class Answer:
    bindings: dict[str, Term]

    def text(self) -> str:
        if not self.bindings:
            return "true"
        names: dict[int, str] = {}
        return ", ".join(f"{k} = {term_text(v, names)}" for k, v in self.bindings.items())


class Query:
    """A compiled query: run it as often as you like against different facts."""

    def __init__(self, db: Database, cond: A.Cond) -> None:
        self.db = db
        self.cond = cond
        self.scope = Scope()
        ir = db.ir(cond, self.scope)
        self.goal: Goal = db.run_ir(ir)
        self.names = [n for n in self.scope.slots if not n.startswith("_")]
        # a query that is one call of a generated relation: `holds` asks its deterministic
        # entry first (no generator when the call has one answer or none)
        self.call: tuple[Pred, tuple[Any, ...]] | None = None
        # ... and its arguments, when they are constants (built once, here)
        self.const_args: tuple[Term, ...] | None = None
        if isinstance(ir, GCall) and ir.kind is CallKind.PRED and ir.pred is not None \
                and ir.pred.generated:
            self.call = (ir.pred, ir.args)
            if not any(isinstance(t, (Slot, SFun, SEval)) for t in ir.args):
                self.const_args = tuple(ir.args)

    def answers(self, facts: FactSource, globals: Mapping[str, int | float] | None = None,
                limit: int | None = None) -> Iterator[Answer]:
        ctx = Context(facts, globals)
        frame: list[Any] = [None] * self.scope.size
        count = 0
        it = iter(self.goal(frame, ctx))
        while True:
            try:
                next(it)
            except StopIteration:
                break
            except RecursionError:
                undo(ctx.trail, 0)
                raise too_deep() from None
            bindings = {}
            for name in self.names:
                value = frame[self.scope.slots[name]]
                if value is None:
                    continue
                value = resolve(value)
                if type(value) is not Var:  # unbound variables are not answers
                    bindings[name] = value
            yield Answer(bindings)
            count += 1
            if limit is not None and count >= limit:
                break
        undo(ctx.trail, 0)

    def first(self, facts: FactSource, globals: Mapping[str, int | float] | None = None
              ) -> Answer | None:
        for answer in self.answers(facts, globals, limit=1):
            return answer
        return None

    def holds(self, facts: FactSource, globals: Mapping[str, int | float] | None = None) -> bool:
        ctx = Context(facts, globals)
        frame: list[Any] = [None] * self.scope.size
        try:
            if self.call is not None:
                pred, tmpls = self.call
                args = self.const_args
                if args is None:
                    args = tuple([build(t, frame, ctx) for t in tmpls])
                found = pred.det(args, ctx)
                if found is None:
                    found = False
                    for _ in pred.solve(args, ctx):
                        found = True
                        break
                if ctx.trail:
                    undo(ctx.trail, 0)
                return found
            for _ in self.goal(frame, ctx):
                undo(ctx.trail, 0)
                return True
        except RecursionError:
            undo(ctx.trail, 0)
            raise too_deep() from None
        return False


def facts_from(items: Mapping[Key, list[tuple[Term, ...]]]) -> dict[Key, FactTable]:
    return {k: FactTable(v) for k, v in items.items()}


class Engine:
    """The program's definitions, compiled once; queries against any set of facts."""

    def __init__(self, program: A.Program) -> None:
        self.program = program
        self.db = Database.load(program)

    def query(self, text_or_cond: str | A.Cond) -> Query:
        if isinstance(text_or_cond, str):
            cond = parse_query(text_or_cond)
        else:
            cond = text_or_cond
        return Query(self.db, cond)

    def ask(self, text: str, facts: FactSource | None = None, limit: int | None = None
            ) -> list[Answer]:
        return list(self.query(text).answers(facts or {}, limit=limit))


