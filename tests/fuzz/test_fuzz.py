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


def _round_trip(src: str) -> bool:
    """If ``src`` parses, its canonical form parses too and is a fixpoint; True if it
    parsed."""
    from teleor.cli import guess_dialect
    from teleor.lang import parser, printer
    first = parser.parse_text(src, "a.tr")
    if not first.ok:
        return False
    dialect = guess_dialect("a.tr", src)
    text = printer.print_program(first.program, dialect)
    second = parser.parse_text(text, "b.tr")
    assert second.ok, (src, text, [d.message for d in second.diagnostics])
    assert printer.print_program(second.program, dialect) == text, (src, text)
    return True


def test_fmt_round_trips_over_the_fuzz_corpus_and_its_mutants() -> None:
    import random

    from tests.fuzz.harness import Mutator
    parsed = sum(_round_trip(src) for src in CORPUS)
    assert parsed >= 50
    m = Mutator(random.Random(15))
    mutants = sum(_round_trip(m.text(src, 1)) for src in CORPUS * 3)
    assert mutants >= 30
