"""The fuzz suite (issue #15): seeded mutants of programs, queries, percept scripts,
layouts and traces through every ``teleor`` command, in process.  Oracle: success or a
diagnostic; never an internal error, a hang over 10 s or unbounded memory.  The normal
suite runs a few hundred cases; the slow one more than ten thousand."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.fuzz.harness import corpus, fuzz_case

CORPUS = corpus()


def _check(seeds: range, tmp: Path) -> int:
    runs = 0
    bad = []
    for seed in seeds:
        for o in fuzz_case(seed, tmp, CORPUS):
            runs += 1
            why = o.problem()
            if why is not None:
                bad.append(f"seed {seed}: teleor {' '.join(a[:80] for a in o.argv)}: {why}")
    assert not bad, "\n".join(bad[:10])
    return runs


@pytest.mark.parametrize("block", range(10))
def test_fuzz_every_command(block: int, tmp_path: Path) -> None:
    assert _check(range(block * 30, block * 30 + 30), tmp_path) >= 30


@pytest.mark.slow
def test_fuzz_every_command_slow(tmp_path: Path) -> None:
    assert _check(range(100_000, 110_000), tmp_path) >= 10_000
