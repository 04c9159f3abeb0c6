"""``mrel`` memo tables: a guard-style relation over a 300-edge chain of beliefs, asked
50 times, plain (``rel``) and memoised (``mrel``) in the same process; medians and the
ratio.  With an unrelated belief update before each call the table stays valid; with an
update of what the relation reads, every call recomputes (and the answers are checked to be
the plain relation's).

No target: the figure shows what memoising buys a guard whose beliefs rarely change.
"""

from __future__ import annotations

import statistics
import time

from teleor.lang import parser
from teleor.logic.solve import Engine
from teleor.logic.terms import Struct
from teleor.runtime.beliefs import BeliefStore

PROG = """
dyn edge(int, int)
dyn noise(int)
rel reach(!int, ?int)
reach(A, B) <= edge(A, B)
reach(A, C) <= edge(A, B) & reach(B, C)
mrel mreach(!int, ?int)
mreach(A, B) <= reach(A, B)
"""
N_EDGES = 300
CALLS = 50


def main() -> None:
    prog = parser.parse(PROG)
    eng = Engine(prog)
    store = BeliefStore(prog)
    store.remember([Struct("edge", (i, i + 1)) for i in range(N_EDGES)])

    fresh = iter(range(N_EDGES + 1, 10**9))

    def run(q: str, change: str | None) -> tuple[float, list[str]]:
        ts = []
        query = eng.query(q)
        answers: list[str] = []
        for i in range(CALLS):
            if change == "noise":
                store.remember([Struct("noise", (next(fresh),))])
            elif change == "edge":   # a new edge into the chain: reach(0, X) is the same
                store.remember([Struct("edge", (next(fresh), 0))])
            snap = store.snapshot()
            t0 = time.perf_counter()
            answers = [a.text() for a in query.answers(snap, snap.globals)]
            ts.append(time.perf_counter() - t0)
        return statistics.median(ts) * 1e3, answers

    for change in (None, "noise", "edge"):
        (p, pa), (m, ma) = run("reach(0, X)", change), run("mreach(0, X)", change)
        assert pa == ma, "a memoised call must give the plain call's answers"
        what = {None: "no update", "noise": "an unrelated update",
                "edge": "an update of edge/2"}[change]
        print(f"memo: {what} before each call: rel {p:.2f} ms, mrel {m:.2f} ms "
              f"(median of {CALLS}), ratio {p / m:.1f}x")


if __name__ == "__main__":
    main()
