"""A tiny scenario harness: a program, a task call, percept batches at times."""

from __future__ import annotations

import textwrap
from dataclasses import dataclass

from teleor.facts import ground_fact, term_of
from teleor.lang.parser import parse, parse_query
from teleor.logic.terms import Term, term_text
from teleor.runtime.beliefs import BeliefStore, Update
from teleor.runtime.evaluator import Evaluator, Program, Round


@dataclass
class Scenario:
    program: Program
    evaluator: Evaluator
    store: BeliefStore

    def term(self, text: str) -> Term:
        t = ground_fact(parse_query(text), self.program.db)  # type: ignore[arg-type]
        assert t is not None, text
        return t

    def pattern(self, text: str) -> Term:
        return term_of(parse_query(text), self.program.db)  # type: ignore[arg-type]

    def at(self, time: float, *percepts: str) -> Round:
        self.store.apply(Update(percepts=[self.term(p) for p in percepts], time=time,
                                new_percepts=True))
        return self.tick(time)

    def tick(self, time: float) -> Round:
        r = self.evaluator.step(self.store.snapshot(), time)
        self.store.apply(Update(remember=r.remember, forget=r.forget, globals=r.globals))
        return r


def scenario(src: str, call: str) -> Scenario:
    prog = Program(parse(textwrap.dedent(src)))
    sc = Scenario(prog, None, BeliefStore(prog.ast))  # type: ignore[arg-type]
    sc.evaluator = Evaluator(prog, sc.term(call))
    return sc


def controls(r: Round) -> list[str]:
    return [c.text() for c in r.controls]


def actions(r: Round) -> list[str]:
    return [term_text(a) for a in r.actions]
