"""The Z3 transition relation of arbiter_induction.py is the TLA+ spec's, edge for edge,
on a small model.

The model checker tla-checker (`.tools/bin/tla`) exports the whole reachable state graph
of spec/MCTaskArbiter2.cfg (2 tasks, 2 resources, both tasks start and stop: every action
of the spec occurs).  The Z3 relation of arbiter_induction.py (the same code that the
induction proof uses, not a copy) is instantiated on the same finite model: the sorts
Task and Res are the model's values (enumeration sorts), Overlap is the model's relation,
each action's task t is a value of Task (Start and the removals only for a task of the
model's Dynamic) and its set S one of the model's Needs[t]; the ghost pred of a state is
its value there, and the joining rank's witnesses are free.  Every quantifier of the
relation ranges over a finite sort, so it is replaced by the conjunction (or disjunction)
of its instances: the relation becomes quantifier-free and Z3 decides it at once.

Then, for every state s of the graph, with s substituted into the relation:

  1. every edge s -> s' of the graph is a step of the Z3 relation (one satisfiability
     check per edge, s' pinned);
  2. the Z3 relation has no step from s to a state that is not a successor of s in the
     graph (one check: the relation and "s' is none of them" must be unsatisfiable);

and, for Init, 3. every initial state of the Z3 encoding is a state of the graph and every
state of the graph is reached from one along the graph's edges.  With 1 and 2 the graph's
successor sets are the relation's; with 3 the graph is exactly the set of states the Z3
encoding (init and relation) reaches.

`--mutant NAME` runs the same check on a mutant of the relation (the MUTANTS of
arbiter_induction.py, each one rule switched off), which must disagree; `--mutants` (what
`make check` runs) checks the relation, then each mutant of CAUGHT_MUTANTS: the mutants
this model tells apart from the spec.  (no_earlier_waiter is not among them: its bug
needs a third task, running, to hold what the first waiter lacks.)

Prints a line per relation checked ("checked N edges ...: AGREES" or "DISAGREES", with
the first disagreements found).  Exit status 0 iff the relation agrees and every mutant
checked disagrees, 1 otherwise, 2 if Z3 could not decide a check (not a verdict).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from functools import cache
from itertools import product
from pathlib import Path
from typing import Callable

from z3 import (And, Bool, BoolVal, Const, ExprRef, Int, IntVal, K, Not, Or, Select, Solver,
                Store, is_app, is_array, is_distinct, is_eq, is_quantifier, is_true, sat,
                simplify, substitute, substitute_vars, unsat)

sys.path.insert(0, str(Path(__file__).resolve().parent))
# the constants of MCTaskArbiter2 (spec/MCTaskArbiter.tla: Tasks2, Resources2, Needs2,
# Overlap2 (the identity); Dynamic is Tasks2)
CFG = "MCTaskArbiter2"
TASKS = ["t1", "t2"]
RES = ["r1", "r2"]
NEEDS = {t: [frozenset({"r1"}), frozenset({"r1", "r2"}), frozenset({"r2"})] for t in TASKS}
OVERLAP = {(r, r) for r in RES}
DYNAMIC = set(TASKS)
os.environ["ARBITER_FINITE"] = ",".join(TASKS) + ";" + ",".join(RES)
import arbiter_induction as A  # noqa: E402

from teleor.runtime.specgraph import ExportError, SpecState, export_graph  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
SPEC = ROOT / "spec"
TLA = ROOT / ".tools" / "bin" / "tla"
# the mutants of the Z3 relation that this model tells apart from the spec (make check
# expects each to fail this check); the others need more tasks than the model has
CAUGHT_MUTANTS = [m for m in A.MUTANTS if m != "no_earlier_waiter"]

# a state: ((task, status, need, holds, order, seen_) for each task, time_, jumped)
State = tuple
TC = dict(zip(TASKS, A.TASK_VALUES))
RC = dict(zip(RES, A.RES_VALUES))
STATUS = {"idle": A.IDLE, "waiting": A.WAITING, "running": A.RUNNING, "left": A.LEFT,
          "absent": A.ABSENT}


def as_state(s: SpecState) -> State:
    rows = tuple((t, s.status[t], s.need[t], s.holds[t], s.order[t], s.seen[t]) for t in TASKS)
    return rows, s.time, s.jumped


def exported_graph() -> dict[State, set[State]]:
    """Every state of the model checker's graph and its successors."""
    with tempfile.TemporaryDirectory() as tmp:
        try:
            g = export_graph(SPEC, CFG, TLA, Path(tmp), timeout=600)
        except ExportError as err:
            raise SystemExit(str(err))
    graph: dict[State, set[State]] = {as_state(s): set() for s in g.states.values()}
    for a, b in g.edges:
        graph[as_state(g.states[a])].add(as_state(g.states[b]))
    return graph


# ---------------------------------------------------------------- finite instantiation
def _values(sort: object) -> list[ExprRef]:
    return [sort.constructor(i)() for i in range(sort.num_constructors())]


def ground(e: ExprRef, memo: dict[int, tuple[ExprRef, ExprRef]]) -> ExprRef:
    """`e` without quantifiers: over an enumeration sort, ForAll is the conjunction of its
    instances, Exists their disjunction, and a Lambda the array of its values (exactly
    equivalent, since a value of the sort is one of its constructors)."""
    hit = memo.get(e.get_id())
    if hit is not None:
        return hit[1]
    out = e
    if is_quantifier(e):
        n = e.num_vars()
        combos = list(product(*[_values(e.var_sort(i)) for i in range(n)]))
        # the body's variable 0 is the last bound one
        insts = [ground(substitute_vars(e.body(), *reversed(c)), memo) for c in combos]
        if e.is_forall():
            out = And(insts)
        elif e.is_exists():
            out = Or(insts)
        else:
            assert n == 1, "a Lambda of one variable"
            out = K(e.var_sort(0), insts[0])
            for (value,), inst in zip(combos[1:], insts[1:]):
                out = Store(out, value, inst)
    elif (is_eq(e) or (is_distinct(e) and e.num_args() == 2)) and is_array(e.arg(0)):
        # extensionality over a finite domain: equal arrays agree at each of its values
        a, b = e.arg(0), e.arg(1)
        same = And([ground(Select(a, v) == Select(b, v), memo) for v in _values(a.domain())])
        out = same if is_eq(e) else Not(same)
    elif is_app(e) and e.num_args() > 0:
        kids = [ground(c, memo) for c in e.children()]
        if any(not k.eq(c) for k, c in zip(kids, e.children())):
            out = e.decl()(*kids)
    memo[e.get_id()] = (e, out)
    return out


def scalar_state(tag: str) -> A.S:
    """A state of the model made of one Z3 constant per task (and resource): each array
    the Store chain of its values (the solver then needs no array reasoning)."""
    def fn(name: str, values: Callable[[str], ExprRef], default: ExprRef) -> ExprRef:
        out = K(A.Task, default)
        for x in TASKS:
            out = Store(out, TC[x], values(x))
        return out

    def rs(name: str, x: str) -> ExprRef:
        out = A.EMPTY
        for r in RES:
            out = Store(out, RC[r], Bool(f"{name}{tag}_{x}_{r}"))
        return out
    return A.S(fn("status", lambda x: Const(f"status{tag}_{x}", A.St), A.ABSENT),
               fn("need", lambda x: rs("need", x), A.EMPTY),
               fn("holds", lambda x: rs("holds", x), A.EMPTY),
               fn("order", lambda x: Int(f"order{tag}_{x}"), IntVal(0)),
               fn("seen", lambda x: Int(f"seen{tag}_{x}"), IntVal(0)),
               Int(f"time{tag}"), Bool(f"jumped{tag}"),
               fn("pred", lambda x: Const(f"pred{tag}_{x}", A.Task), TC[TASKS[0]]))


@cache
def rset(names: frozenset) -> ExprRef:
    out = A.EMPTY
    for r in sorted(names):
        out = Store(out, RC[r], True)
    return out


def table(default: ExprRef, values: dict[str, ExprRef]) -> ExprRef:
    out = K(A.Task, default)
    for t in TASKS:
        out = Store(out, TC[t], values[t])
    return out


def ghost_pred(state: State) -> ExprRef:
    """The ghost pred of a state: the task one rank before each waiter (any task for
    the others)."""
    rows = state[0]
    pred = {t: TC[TASKS[0]] for t in TASKS}
    for t, *_, order, _seen in rows:
        for u, *_, o2, _s2 in rows:
            if order > 1 and o2 == order - 1:
                pred[t] = TC[u]
    return table(TC[TASKS[0]], pred)


@cache
def concrete(tag: str, state: State) -> list[tuple[ExprRef, ExprRef]]:
    """The substitution that makes the state A.state(tag) this state (with its ghost
    pred)."""
    s = A.state(tag)
    rows, time_, jumped = state
    col = {row[0]: row for row in rows}
    return [(s.status, table(A.ABSENT, {t: STATUS[col[t][1]] for t in TASKS})),
            (s.need, table(A.EMPTY, {t: rset(col[t][2]) for t in TASKS})),
            (s.holds, table(A.EMPTY, {t: rset(col[t][3]) for t in TASKS})),
            (s.order, table(IntVal(0), {t: IntVal(col[t][4]) for t in TASKS})),
            (s.seen, table(IntVal(0), {t: IntVal(col[t][5]) for t in TASKS})),
            (s.time, IntVal(time_)), (s.jumped, BoolVal(jumped)), (s.pred, ghost_pred(state))]


@cache
def pin(tag: str, state: State) -> ExprRef:
    """scalar_state(tag) is this state (its spec variables; the ghost is left free)."""
    rows, time_, jumped = state
    parts = [Int(f"time{tag}") == time_, Bool(f"jumped{tag}") == jumped]
    for x, st, need, holds, order, seen in rows:
        parts += [Const(f"status{tag}_{x}", A.St) == STATUS[st], Int(f"order{tag}_{x}") == order,
                  Int(f"seen{tag}_{x}") == seen]
        parts += [Bool(f"need{tag}_{x}_{r}") == (r in need) for r in RES]
        parts += [Bool(f"holds{tag}_{x}_{r}") == (r in holds) for r in RES]
    return And(*parts)


def read(m: object, tag: str) -> State:
    """The state of scalar_state(tag) in the model m."""
    def val(e: ExprRef) -> ExprRef:
        return m.eval(e, True)
    rows = []
    for x in TASKS:
        need = frozenset(r for r in RES if is_true(val(Bool(f"need{tag}_{x}_{r}"))))
        holds = frozenset(r for r in RES if is_true(val(Bool(f"holds{tag}_{x}_{r}"))))
        rows.append((x, str(val(Const(f"status{tag}_{x}", A.St))), need, holds,
                     val(Int(f"order{tag}_{x}")).as_long(), val(Int(f"seen{tag}_{x}")).as_long()))
    return tuple(rows), val(Int(f"time{tag}")).as_long(), is_true(val(Bool(f"jumped{tag}")))


def overlap_facts() -> ExprRef:
    return And(*[A.Overlap(RC[a], RC[b]) == ((a, b) in OVERLAP) for a in RES for b in RES])


def relation(rules: A.Rules, s: A.S, s2: A.S) -> ExprRef:
    """The Z3 relation on the model: some action of some task (and set S) steps s to s2."""
    k = Int("k")
    steps = []
    for name, act in A.actions(rules).items():
        # PerceptUpdate is no task's step; Start and the removals only of Dynamic's
        tasks = TASKS[:1] if name == "PerceptUpdate" else \
            [x for x in TASKS if x in DYNAMIC] if name in ("Start", "Remove") else TASKS
        for x in tasks:
            # the actions with a parameter S (the others do not read it)
            sets = NEEDS[x] if name in ("WaitChange", "Acquire", "IdleEnter", "IdleWait") \
                else [frozenset()]
            steps += [act(s, s2, TC[x], rset(S), k) for S in sets]
    return simplify(ground(And(overlap_facts(), Or(*steps)), {}))


class Undecided(Exception):
    pass


def check(solver: Solver) -> bool:
    res = solver.check()
    if res not in (sat, unsat):
        raise Undecided(str(res))
    return res == sat


def initial_states() -> set[State]:
    """Every initial state of the Z3 encoding (A.init) on the model (a task outside
    Dynamic starts live), enumerated."""
    s = scalar_state("0")
    solver = Solver()
    solver.add(ground(A.init(s), {}))
    for t in TASKS:
        if t not in DYNAMIC:
            solver.add(Select(s.status, TC[t]) == A.IDLE)
    out: set[State] = set()
    while check(solver):
        st = read(solver.model(), "0")
        out.add(st)
        solver.add(Not(pin("0", st)))
    return out


def agreement(rules: A.Rules, graph: dict[State, set[State]], stop_early: bool = False
              ) -> tuple[list[tuple[State, State]], list[tuple[State, State]]]:
    """(graph edges the relation does not allow, relation steps the graph lacks)."""
    s, s2 = A.state(""), scalar_state("'")
    rel = relation(rules, s, s2)
    missing: list[tuple[State, State]] = []
    extra: list[tuple[State, State]] = []
    for state, succ in graph.items():
        solver = Solver()
        solver.set("timeout", 60_000)
        solver.add(simplify(substitute(rel, *concrete("", state))))
        for nxt in succ:                    # 1. each edge is a step
            solver.push()
            solver.add(pin("'", nxt))
            if not check(solver):
                missing.append((state, nxt))
            solver.pop()
        solver.add(*[Not(pin("'", nxt)) for nxt in succ])
        if check(solver):                   # 2. and there is no other
            extra.append((state, read(solver.model(), "'")))
        if stop_early and (missing or extra):
            break                           # a mutant: one state that disagrees is enough
    return missing, extra


def unreached(graph: dict[State, set[State]], init: set[State]) -> set[State]:
    seen = set(init & graph.keys())
    todo = list(seen)
    while todo:
        for nxt in graph[todo.pop()]:
            if nxt not in seen:
                seen.add(nxt)
                todo.append(nxt)
    return graph.keys() - seen


def report(graph: dict[State, set[State]], init: set[State], rules: A.Rules,
           mutant: str | None) -> bool:
    """Check one relation (the real one, or a mutant: then stop at the first state where
    it disagrees) and print its line; whether it agrees with the graph."""
    t0 = time.perf_counter()
    missing, extra = agreement(rules, graph, stop_early=mutant is not None)
    not_init = init - graph.keys()
    cut_off = unreached(graph, init)
    for what, pairs in (("an edge of the model checker's graph that the Z3 relation does "
                         "not allow", missing),
                        ("a step of the Z3 relation that the spec does not have", extra)):
        for a, b in pairs[:3]:
            print(f"{what}:\n    from {a}\n    to   {b}")
    for st in sorted(not_init)[:3]:
        print(f"an initial state of the Z3 encoding that the graph lacks: {st}")
    for st in sorted(cut_off)[:3]:
        print(f"a state of the graph not reached from the Z3 initial states: {st}")
    ok = not (missing or extra or not_init or cut_off)
    edges = sum(len(v) for v in graph.values())
    verdict = ("AGREES: the Z3 relation is the spec's" if ok else
               f"DISAGREES: {len(missing)} edges missing, {len(extra)} states with an extra "
               f"step, {len(not_init)} initial states missing, {len(cut_off)} states "
               f"unreached" + (" (stopped at the first state that disagrees)" if mutant else ""))
    print(f"graph agreement{' (mutant ' + mutant + ')' if mutant else ''}: checked {edges} "
          f"edges of {len(graph)} states of {CFG} and {len(init)} initial states: {verdict} "
          f"({time.perf_counter() - t0:.1f} s)", flush=True)
    return ok


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--mutant", action="append", default=[], choices=sorted(A.MUTANTS),
                    help="check this mutant relation instead (repeatable): it must disagree")
    ap.add_argument("--mutants", action="store_true",
                    help="check the relation, then each mutant of CAUGHT_MUTANTS")
    ap.add_argument("--list-mutants", action="store_true",
                    help="print CAUGHT_MUTANTS and exit")
    args = ap.parse_args(argv)
    if args.list_mutants:
        print("\n".join(CAUGHT_MUTANTS))
        return 0
    runs: list[str | None] = list(args.mutant) or [None]
    if args.mutants:
        runs = [None, *CAUGHT_MUTANTS]
    graph = exported_graph()
    ok = True
    try:
        init = initial_states()
        for mutant in runs:
            rules = A.MUTANTS[mutant] if mutant else A.Rules()
            agrees = report(graph, init, rules, mutant)
            ok &= agrees == (mutant is None)
    except Undecided as err:
        print(f"z3 could not decide a check ({err}): no verdict")
        return 2
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
