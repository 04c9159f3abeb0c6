"""The paper's two-arm program and a TeleoR 1.0-style two-arm program finish every tower
in at least 39 of 40 seeded random layouts under percept noise up to 0.3 cm and latency
up to 0.3 s (slow suite)."""

from __future__ import annotations

import pytest

from sim2d.scenarios import random_scenario
from sim2d.world import World
from tests.sim.helpers import program, run_in


def noise_of(seed: int) -> tuple[float, float]:
    """Noise 0.1, 0.2 or 0.3 cm and latency 0, 0.1, 0.2 or 0.3 s, by seed."""
    return 0.1 + 0.1 * (seed % 3), 0.1 * (seed % 4)


@pytest.mark.slow
@pytest.mark.parametrize("name, profile", [("towers_two_arm.tr", "paper"),
                                           ("towers_two_arm.qlg", "teleor1")])
def test_forty_noisy_late_random_layouts(name: str, profile: str) -> None:
    prog = program(name)
    done, failures = 0, []
    for seed in range(40):
        sc = random_scenario(seed)
        noise, latency = noise_of(seed)
        s, _, _ = run_in(World(sc.layout, seed=seed), prog, sc.tasks, profile, seed=seed,
                         max_time=400, noise=noise, latency=latency)
        assert s.safety == [], (seed, s.safety)
        if s.done:
            done += 1
        else:
            failures.append((seed, s.outcome, s.reason()))
    assert done >= 39, failures
