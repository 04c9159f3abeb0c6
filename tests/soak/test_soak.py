"""Soak (slow): 40 seeded random layouts x {plain, disturbed, noisy, both} with the
run-time monitor on.  No monitor violation (it would raise), no safety episode, no
deadlock, every run's arbiter trace conformant to the spec's actions, and every run done
or stopped for a reason its summary names."""

from __future__ import annotations

import random

import pytest

from sim2d.scenarios import random_scenario
from sim2d.world import World
from teleor.runtime.tracecheck import replay_arbiter
from tests.sim.helpers import program, run_in

KINDS = ("plain", "disturbed", "noisy", "both")


def disturbances(seed: int) -> tuple[str, ...]:
    """One or two seeded disturbances: a knock or a hand moving a block, at 3-30 s."""
    rng = random.Random(seed * 101 + 5)
    out = []
    for _ in range(rng.randint(1, 2)):
        t = round(rng.uniform(3.0, 30.0), 1)
        b = rng.randint(1, 9)
        if rng.random() < 0.5:
            out.append(f"{t}: knock {b} {rng.choice(['left', 'right'])}")
        else:
            out.append(f"{t}: move {b} to {rng.choice(['table1', 'table2', 'shared'])}")
    return tuple(sorted(out, key=lambda d: float(d.split(":")[0])))


@pytest.mark.slow
@pytest.mark.parametrize("kind", KINDS)
def test_soak(kind: str) -> None:
    prog = program("towers_two_arm.tr")
    outcomes: dict[str, int] = {}
    for seed in range(40):
        sc = random_scenario(seed)
        disturb = disturbances(seed) if kind in ("disturbed", "both") else ()
        sensor = {"noise": 0.3, "latency": 0.2} if kind in ("noisy", "both") else {}
        s, events, run = run_in(World(sc.layout, seed=seed), prog, sc.tasks, "paper",
                                disturb=disturb, seed=seed, max_time=400, monitor=True,
                                **sensor)
        where = (kind, seed, disturb)
        assert s.safety == [], where
        arbiter = [e for e in events if e["event"] == "arbiter"]
        r = replay_arbiter(arbiter)        # raises TraceRejected at a step the spec forbids
        assert r.updates > 0 and r.steps > 0, (where, r.updates, len(arbiter))
        assert s.outcome in ("done", "stuck", "failed"), (where, s.outcome, s.reason())
        if not s.done:
            assert s.reason() and all(s.task_outcome(t) != "not done" for t in s.goals
                                      if not s.goals[t]), (where, s.reason())
        # no deadlock: a run never ends with a task waiting on one that waits too
        state = run.replay.agent.state()
        waiting = {t for t, st in state.items() if st["status"] == "waiting"}
        holders = {res: t for t, st in state.items() for res in st["holds"]}
        for t in waiting:
            need = state[t]["need"]
            assert not any(holders.get(x) in waiting for x in need), (where, state)
        outcomes[s.outcome] = outcomes.get(s.outcome, 0) + 1
    if kind in ("plain", "noisy"):
        assert outcomes.get("done", 0) >= 39, outcomes
