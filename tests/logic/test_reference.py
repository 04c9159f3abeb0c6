"""The engine against a naive bottom-up reference solver on random Datalog programs with
(stratified) negation: the same answers, for every generated program."""

from __future__ import annotations

import itertools

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from teleor.lang.parser import parse
from teleor.logic.solve import Engine
from teleor.logic.terms import Atom, Struct
from tests.logic.helpers import facts

CONSTS = ["a", "b", "c"]
VARS = ["X", "Y", "Z"]
EDB = {"e": 2, "f": 1}          # e: program facts, f: dynamic facts (like percepts)


@st.composite
def programs(draw: st.DrawFn) -> tuple[str, dict[str, set[tuple[str, ...]]], list[tuple]]:
    e_facts = draw(st.sets(st.tuples(st.sampled_from(CONSTS), st.sampled_from(CONSTS)),
                           max_size=6))
    f_facts = draw(st.sets(st.tuples(st.sampled_from(CONSTS)), max_size=3))
    arities = {**EDB}
    rules: list[tuple[str, tuple[str, ...], list[tuple[bool, str, tuple[str, ...]]]]] = []
    for i in range(1, draw(st.integers(1, 3)) + 1):
        name = f"p{i}"
        arity = draw(st.integers(1, 2))
        arities[name] = arity
        lower = [n for n in arities if n != name]
        for _ in range(draw(st.integers(1, 2))):
            body: list[tuple[bool, str, tuple[str, ...]]] = []
            for _ in range(draw(st.integers(1, 2))):
                pred = draw(st.sampled_from(lower))
                args = tuple(draw(st.sampled_from(VARS + CONSTS)) for _ in range(arities[pred]))
                body.append((True, pred, args))
            bound = sorted({a for _, _, args in body for a in args if a in VARS})
            if not bound:
                bound_args = CONSTS
            else:
                bound_args = bound + CONSTS
            if draw(st.booleans()):
                pred = draw(st.sampled_from(lower))
                args = tuple(draw(st.sampled_from(bound_args)) for _ in range(arities[pred]))
                body.append((False, pred, args))
            head = tuple(draw(st.sampled_from(bound_args)) for _ in range(arity))
            rules.append((name, head, body))
    lines = [f"e({x}, {y})" for x, y in sorted(e_facts)]
    for name, head, body in rules:
        lits = [("" if pos else "not ") + f"{p}({', '.join(args)})" for pos, p, args in body]
        lines.append(f"{name}({', '.join(head)}) <= {' & '.join(lits)}")
    edb = {"e": set(e_facts), "f": set(f_facts)}
    return "\n".join(lines) + "\n", edb, rules


def reference(edb: dict[str, set[tuple[str, ...]]], rules: list[tuple]) -> dict[str, set]:
    rel: dict[str, set[tuple[str, ...]]] = {k: set(v) for k, v in edb.items()}
    for name in sorted({r[0] for r in rules}, key=lambda n: int(n[1:])):
        rel.setdefault(name, set())
        for rname, head, body in rules:
            if rname != name:
                continue
            for values in itertools.product(CONSTS, repeat=len(VARS)):
                env = dict(zip(VARS, values))

                def val(a: str) -> str:
                    return env.get(a, a)
                ok = all((tuple(map(val, args)) in rel.get(p, set())) == pos
                         for pos, p, args in body)
                if ok:
                    rel[name].add(tuple(map(val, head)))
    return rel


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(programs())
def test_engine_agrees_with_the_reference_solver(case: tuple) -> None:
    src, edb, rules = case
    expected = reference(edb, rules)
    engine = Engine(parse(src))
    dyn = facts(*[Struct("f", (Atom(x),)) for (x,) in sorted(edb["f"])])
    for name in sorted({r[0] for r in rules}):
        arity = next(len(r[1]) for r in rules if r[0] == name)
        qvars = ["Q1", "Q2"][:arity]
        query = engine.query(f"{name}({', '.join(qvars)})")
        got = {tuple(a.bindings[v].name for v in qvars)  # type: ignore[union-attr]
               for a in query.answers(dyn)}
        assert got == expected[name], (src, name)
