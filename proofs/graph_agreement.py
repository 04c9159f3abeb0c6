"""The Z3 transition relation of arbiter_induction.py is the TLA+ spec's, edge for edge,
on a small model.

The model checker (tla-checker, `.tools/bin/tla`) exports the whole state graph of
spec/MCTaskArbiter2.cfg (2 tasks, 2 resources, both tasks start and stop: every action of
the spec occurs).  The Z3 relation is instantiated on the same finite model (the sorts
Task and Res the model's values (enumeration sorts), Overlap the identity, each action's set S one of
the model's Needs[t]; the ghost pred of s its
value there, the joining rank's witness free) and, for
every state s of the graph, every successor Z3 admits is enumerated (a model, then a
blocking clause, until unsat).  The two successor sets must be equal for every s: each
edge of the graph is a step of the Z3 relation, and the Z3 relation has no step the spec
lacks.  `--mutant NAME` runs the same check on a mutant of the Z3 relation (the MUTANTS of
arbiter_induction.py); `make check` expects those rows to FAIL.

Exit status 0 iff the relation agrees with the graph on every state, 1 if it disagrees
somewhere, 2 if Z3 could not decide an edge (a timeout: not a verdict).  Prints
"checked N edges".
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from z3 import (And, Const, Distinct, ForAll, Int, IntVal, K, Not, Or, Select, Solver, Store, is_true,
                sat, unsat)

sys.path.insert(0, str(Path(__file__).resolve().parent))
# the constants of MCTaskArbiter2 (spec/MCTaskArbiter.tla: Tasks2, Resources2, Needs2)
TASKS = ["t1", "t2"]
RES = ["r1", "r2"]
os.environ["ARBITER_FINITE"] = ",".join(TASKS) + ";" + ",".join(RES)
import arbiter_induction as A  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
SPEC = ROOT / "spec"
TLA = ROOT / ".tools" / "bin" / "tla"
CFG = "MCTaskArbiter2"
NEEDS = {t: [frozenset({"r1"}), frozenset({"r1", "r2"}), frozenset({"r2"})] for t in TASKS}

State = tuple
_ENTRY = re.compile(r'(\w+) :> ("[^"]*"|\{[^}]*\}|-?\d+)')


def _fun(text: str) -> dict:
    out: dict = {}
    for name, value in _ENTRY.findall(text):
        if value.startswith('"'):
            out[name] = value.strip('"')
        elif value.startswith("{"):
            inner = value[1:-1].strip()
            out[name] = frozenset(x.strip() for x in inner.split(",")) if inner else frozenset()
        else:
            out[name] = int(value)
    return out


def exported_graph() -> dict[State, set[State]]:
    """Every state of the model checker's graph and its successors."""
    cfg = (SPEC / f"{CFG}.cfg").read_text()
    cfg = re.sub(r"^(INVARIANT|PROPERTY).*$", "", cfg, flags=re.M)
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        for name in ("TaskArbiter.tla", "MCTaskArbiter.tla"):
            (d / name).write_text((SPEC / name).read_text())
        (d / "G.cfg").write_text(cfg)
        proc = subprocess.run([str(TLA), "MCTaskArbiter.tla", "--config", "G.cfg",
                               "--export-dot", "g.dot", "--dot-mode", "full"], cwd=d,
                              capture_output=True, text=True, timeout=600)
        if proc.returncode != 0:
            raise SystemExit(f"tla-checker failed:\n{proc.stdout[-2000:]}{proc.stderr[-2000:]}")
        dot = (d / "g.dot").read_text()
    nodes: dict[str, State] = {}
    graph: dict[State, set[State]] = {}
    for line in dot.splitlines():
        m = re.match(r'\s*(s\d+) \[label="(.*)"\];$', line)
        if m:
            f = dict(p.split("=", 1) for p in m.group(2).replace('\\"', '"').split("\\n"))
            st, need, holds = _fun(f["status"]), _fun(f["need"]), _fun(f["holds"])
            order, seen = _fun(f["order"]), _fun(f["seen_"])
            rows = tuple((t, st[t], need[t], holds[t], order[t], seen[t]) for t in TASKS)
            nodes[m.group(1)] = (rows, int(f["time_"]), f["jumped"] == "true")
            graph.setdefault(nodes[m.group(1)], set())
            continue
        m = re.match(r"\s*(s\d+) -> (s\d+)", line)
        if m:
            graph[nodes[m.group(1)]].add(nodes[m.group(2)])
    return graph


UNKNOWN: list[State] = []     # states where Z3 could not decide "no other successor"
TC = dict(zip(TASKS, A.TASK_VALUES))
RC = dict(zip(RES, A.RES_VALUES))
STATUS = {"idle": A.IDLE, "waiting": A.WAITING, "running": A.RUNNING, "left": A.LEFT,
          "absent": A.ABSENT}


def rset(names: frozenset) -> object:
    out = A.EMPTY
    for r in sorted(names):
        out = Store(out, RC[r], True)
    return out


def pin(s: A.S, state: State, ghost: bool = False, full: bool = False) -> object:
    """s is this concrete state (with the closure axioms, arrays are determined)."""
    rows, time_, jumped = state
    parts = [s.time == time_, s.jumped == jumped]
    # the ghost pred: the task one rank before each waiter (any task for the others)
    pred = K(A.Task, TC[TASKS[0]])
    for t, *_, order, _seen in rows:
        for u, *_, o2, _s2 in rows:
            if order > 1 and o2 == order - 1:
                pred = Store(pred, TC[t], TC[u])
    for t, st, need, holds, order, seen in rows:
        x = TC[t]
        parts += [Select(s.status, x) == STATUS[st], Select(s.order, x) == order,
                  Select(s.seen, x) == seen]
        for r in RES:
            parts += [Select(Select(s.need, x), RC[r]) == (r in need),
                      Select(Select(s.holds, x), RC[r]) == (r in holds)]
    if ghost or full:
        # the whole arrays, as constants (Z3 then needs no search for them)
        def table(default: object, value: object) -> object:
            out = K(A.Task, default)
            for row in rows:
                out = Store(out, TC[row[0]], value(row))
            return out
        parts = [s.time == time_, s.jumped == jumped, *([s.pred == pred] if ghost else []),
                 s.status == table(A.ABSENT, lambda row: STATUS[row[1]]),
                 s.need == table(A.EMPTY, lambda row: rset(row[2])),
                 s.holds == table(A.EMPTY, lambda row: rset(row[3])),
                 s.order == table(IntVal(0), lambda row: IntVal(row[4])),
                 s.seen == table(IntVal(0), lambda row: IntVal(row[5]))]
    return And(*parts)


def read(m: object, s: A.S) -> State:
    rows = []
    for t in TASKS:
        x = TC[t]
        st = str(m.eval(Select(s.status, x), True))
        need = frozenset(r for r in RES if is_true(m.eval(Select(Select(s.need, x), RC[r]), True)))
        holds = frozenset(r for r in RES
                          if is_true(m.eval(Select(Select(s.holds, x), RC[r]), True)))
        rows.append((t, st, need, holds, m.eval(Select(s.order, x), True).as_long(),
                     m.eval(Select(s.seen, x), True).as_long()))
    return tuple(rows), m.eval(s.time, True).as_long(), is_true(m.eval(s.jumped, True))


def z3_successors(rules: A.Rules, graph: dict[State, set[State]],
                  stop_early: bool = False) -> dict[State, set[State]]:
    s, s2 = A.state(""), A.state("'")
    t, S_, k = Const("t", A.Task), Const("S", A.SetR), Int("k")
    solvers = []
    for act in A.actions(rules).values():       # one solver per action and task: easier
        for x in TASKS:
            solver = Solver()
            solver.set("timeout", 60_000)
            solver.add(ForAll([A.r, A.r2], A.Overlap(A.r, A.r2) == (A.r == A.r2)))
            solver.add(Or(*[S_ == rset(ns) for ns in NEEDS[x]]))
            solver.add(act(s, s2, TC[x], S_, k))
            solvers.append(solver)
    out: dict[State, set[State]] = {}
    for state in graph:
        found: set[State] = set()
        for solver in solvers:
            solver.push()
            solver.add(pin(s, state, ghost=True))
            # each of the graph's successors: is it a step of this action?
            for nxt in graph[state]:
                solver.push()
                solver.add(pin(s2, nxt, full=True))
                res = solver.check()
                solver.pop()
                if res == sat:
                    found.add(nxt)
                elif res != unsat:
                    print(f"z3 gave up ({res}) on the edge {state} -> {nxt}")
                    raise SystemExit(2)     # undecided: neither agreement nor a disagreement
            # and no other successor
            solver.add(*[Not(pin(s2, nxt)) for nxt in graph[state]])
            res = solver.check()
            if res == sat:
                found.add(read(solver.model(), s2))
            elif res != unsat:
                UNKNOWN.append(state)
            solver.pop()
        out[state] = found
        if stop_early and found != graph[state]:
            break               # a mutant: one state that disagrees is enough
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--mutant", choices=sorted(A.MUTANTS), help="check a mutant relation")
    args = ap.parse_args(argv)
    rules = A.MUTANTS[args.mutant] if args.mutant else A.Rules()
    t0 = time.perf_counter()
    graph = exported_graph()
    edges = sum(len(v) for v in graph.values())
    z3 = z3_successors(rules, graph, stop_early=bool(args.mutant))
    missing = [(a, b) for a in z3 for b in graph[a] - z3[a]]
    extra = [(a, b) for a in z3 for b in z3[a] - graph[a]]
    for what, pairs in (("an edge of the model checker's graph that the Z3 relation does "
                         "not allow", missing),
                        ("a step of the Z3 relation that the spec does not have", extra)):
        for a, b in pairs[:3]:
            print(f"{what}:\n    from {a}\n    to   {b}")
    for a in UNKNOWN[:3]:
        print(f"z3 could not show that the Z3 relation has no other step from {a}")
    if UNKNOWN and not missing and not extra:
        return 2
    ok = not missing and not extra
    print(f"graph agreement{' (mutant ' + args.mutant + ')' if args.mutant else ''}: "
          f"checked {edges} edges of {len(graph)} states of {CFG}: "
          f"{'the Z3 relation is the spec' if ok else f'{len(missing)} edges missing, {len(extra)} extra'}"
          f" ({time.perf_counter() - t0:.0f} s)")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
