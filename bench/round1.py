"""The agent against round 1's code, in the same run: issue #21's many-task target in a form
that does not depend on the machine.

Issue #21 measured a percept batch for 64 tower tasks at 9.9 ms on round 1's code and set
the target at 3 ms, that is 3.3 times faster.  The machine this runs on need not be as
fast as the one the issue was measured on (round 1's parse path ran at 5,700 lines/s there
and at 3,700 on a quiet run here on 2026-12-23; SWI-Prolog's naive reverse at 57 M LIPS
there and 39 M here), so this script exports round 1's last
commit (``ROUND1``, with ``git archive``) and times the same workload -- each tree's own
``bench/agent.py`` ``measure``: the tower program's tasks, two alternating percept batches,
median over 200 batches -- in separate processes, the two trees interleaved.  Targets: 64
tower tasks at least 3.3x faster than round 1 (median of the per-pair ratios); 4 tower
tasks no slower than round 1 (issue #21: no regression elsewhere).  Without git or the
commit (an export of the tree, a shallow clone) it says so and prints no target.
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
ROUND1 = "f4cbc0a"  # round 1's last commit (2026-12-14): the code issue #21's figures measured
ISSUE_MS, TARGET_MS = 9.9, 3.0
PAIRS = 5

SNIPPET = """
import json, sys
sys.path.insert(0, "bench")
import agent
print(json.dumps({n: agent.measure(n)[0] for n in (4, 64)}))
"""


def export(dest: Path) -> str | None:
    """Round 1's tree under ``dest``; None if it is there, else why it is not."""
    try:
        proc = subprocess.run(["git", "-C", str(ROOT), "archive", "--format=tar", ROUND1],
                              capture_output=True, timeout=120)
    except (OSError, subprocess.TimeoutExpired) as exc:
        return f"git is not available ({exc})"
    if proc.returncode != 0:
        return f"commit {ROUND1} is not in this clone ({proc.stderr.decode().strip()[:120]})"
    tar = dest / "round1.tar"
    tar.write_bytes(proc.stdout)
    with tarfile.open(tar) as archive:
        archive.extractall(dest / "tree", filter="data")
    return None


def run(tree: Path) -> dict[int, float]:
    env = dict(os.environ, PYTHONPATH=str(tree))
    proc = subprocess.run([sys.executable, "-c", SNIPPET], cwd=tree, env=env,
                          capture_output=True, text=True, check=True)
    return {int(k): v for k, v in json.loads(proc.stdout.splitlines()[-1]).items()}


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        why = export(Path(tmp))
        if why is not None:
            print(f"round1: skipped: {why}")
            return
        ours: dict[int, list[float]] = {4: [], 64: []}
        theirs: dict[int, list[float]] = {4: [], 64: []}
        for _ in range(PAIRS):
            for n, ms in run(ROOT).items():
                ours[n].append(ms)
            for n, ms in run(Path(tmp) / "tree").items():
                theirs[n].append(ms)
    ratio = {n: statistics.median(t / o for t, o in zip(theirs[n], ours[n])) for n in ours}
    for n in (4, 64):
        print(f"round1: {n:2d} tower tasks: now {statistics.median(ours[n]):7.3f} ms, round 1 "
              f"{statistics.median(theirs[n]):7.3f} ms (medians of {PAIRS} runs, interleaved): "
              f"round 1 / now {ratio[n]:.2f}")
    need = ISSUE_MS / TARGET_MS
    print(f"round1: target 64 tower tasks >= {need:.1f}x faster than round 1 (same run): "
          f"{'met' if ratio[64] >= need else 'NOT met'} ({ratio[64]:.2f}x)")
    print(f"round1: target 4 tower tasks no slower than round 1 (same run): "
          f"{'met' if ratio[4] >= 1.0 else 'NOT met'} ({ratio[4]:.2f}x)")


if __name__ == "__main__":
    main()
