"""The differential suite against TeleoR 1.0 itself (slow: ``.ci/run`` runs it; it needs the
oracle, ``make oracle``).

* every fixed case is run on TeleoR 1.0 again and must give the log stored beside it (a
  stale log fails: record it again with ``python -m tests.differential record FOLDER``);
* 500 generated cases (seeds 0-499; ``TELEOR_DIFF_SEEDS=LO:HI`` for others), run with
  run1's ``--quiet 0.05`` and two workers, must show no difference that is not listed.  A
  failing case prints both sides at its first differing step and is saved (program,
  script, args, 1.0's log, the verdict) under ``.differential-failures/gen-SEED`` (or
  ``$TELEOR_DIFF_FAILURES``), to replay and shrink by hand::

      .venv/bin/python -m tests.differential run .differential-failures/gen-SEED
      .venv/bin/python -m tests.differential run .differential-failures/gen-SEED --live

  No shrinking here: the seed gives the same case on every machine.
"""

from __future__ import annotations

import os
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from tests.differential import compare, harness, oracle
from tests.differential.case import Case, fixed_cases
from tests.needs import needs

pytestmark = pytest.mark.slow

WORKERS = 2
SEEDS = os.environ.get("TELEOR_DIFF_SEEDS", "0:500")
FAILURES = Path(os.environ.get("TELEOR_DIFF_FAILURES", oracle.ROOT / ".differential-failures"))


def _fresh(case: Case) -> tuple[Case, oracle.OracleRun]:
    return case, oracle.run(case.program, case.script, case.args)


def test_the_stored_logs_are_teleor1s() -> None:
    needs(oracle.available(), oracle.missing())
    stale = []
    with ThreadPoolExecutor(WORKERS) as pool:
        for case, run in pool.map(_fresh, fixed_cases()):
            assert run.refused is None, f"{case.name}: TeleoR 1.0 refuses it:\n{run.refused}"
            assert case.oracle is not None
            stored = oracle.parse_log(case.oracle).records
            d = compare.first_difference(stored, run.records)
            if d is not None:
                stale.append(f"{case.name}: the stored log differs from TeleoR 1.0's run "
                             f"now (record it again):\n{compare.side_by_side(d)}")
    assert not stale, "\n\n".join(stale)


def test_generated_cases() -> None:
    needs(oracle.available(), oracle.missing())
    lo, _, hi = SEEDS.partition(":")
    seeds = list(range(int(lo), int(hi or int(lo) + 1)))
    t0 = time.monotonic()
    outcomes: list[harness.Outcome] = []
    failed: list[str] = []
    with ThreadPoolExecutor(WORKERS) as pool:
        for out in pool.map(harness.check_generated, seeds):
            outcomes.append(out)
            if not out.verdict.ok:
                where = harness.save_failure(out, FAILURES)
                failed.append(f"seed {out.prepared.seed} ({where}; replay: .venv/bin/python "
                              f"-m tests.differential run {where}):\n{out.verdict.text()}")
    wall = time.monotonic() - t0
    print(f"\n{len(seeds)} generated cases in {wall:.0f} s with {WORKERS} workers")
    print(harness.dump(outcomes))
    assert len(outcomes) >= 500 or SEEDS != "0:500"
    assert not failed, f"{len(failed)} of {len(seeds)} generated cases fail:\n\n" + \
        "\n\n".join(failed[:10])
