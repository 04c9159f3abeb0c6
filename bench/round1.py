"""Round 1's code in the same run: issue #21's many-task and parsing targets in a form that
does not depend on the machine.

Issue #21 measured a percept batch for 64 tower tasks at 9.9 ms on round 1's code and set
the target at 3 ms, that is 3.3 times faster; it measured parsing at 5,700 lines/s and set
the target at 20,000.  The machine this runs on need not be as fast as the one the issue
was measured on (here, on 2026-12-23: round 1's code parsed at about 4,500 lines/s and ran
64 tower tasks in about 14 ms; SWI-Prolog's naive reverse ran at 39 M LIPS against the
issue's 57 M), so this script exports round 1's last commit (``ROUND1``, with ``git
archive``) and times the same workloads with both trees, in separate processes,
interleaved: each tree's own ``bench/agent.py`` ``measure`` (the tower program's tasks, two
alternating percept batches, median over 200 batches) and a parse of ``bench/parse.py``'s
5,000-line program (median of 3).  Targets, on the median of the per-pair ratios: 64 tower
tasks at least 3.3x faster than round 1; the parse at least 20,000 / 5,700 = 3.5x faster;
4 tower tasks no slower than round 1 (issue #21: no regression elsewhere).  The parse uses
the driver ``make`` builds (compiled with mypyc where it can be: teleor/lang/native.py, and
the script says which); the pure Python driver's ratio is printed as context.  Without git
or the commit (an export of the tree, a shallow clone) it says so and prints no target.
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

from parse import generate  # bench/parse.py's program (this directory is on sys.path)

from teleor.lang import native

ROOT = Path(__file__).resolve().parent.parent
ROUND1 = "f4cbc0a"  # round 1's last commit (2026-12-14): the code issue #21's figures measured
ISSUE_MS, TARGET_MS = 9.9, 3.0
PARSE_NEED = 20_000 / 5_700  # issue #21: 5,700 lines/s on round 1's code, target 20,000
PAIRS = 5

SNIPPET = """
import json, os, statistics, sys, time
sys.path.insert(0, "bench")
from teleor.lang import parser
text = open(sys.argv[1], encoding="utf-8").read()
parser.parse_text(text, "bench.tr")
times = []
for _ in range(3):
    t0 = time.perf_counter()
    parser.parse_text(text, "bench.tr")
    times.append(time.perf_counter() - t0)
out = {}
if not os.environ.get("ROUND1_PARSE_ONLY"):
    import agent
    out = {str(n): agent.measure(n)[0] for n in (4, 64)}
out["parse"] = statistics.median(times) * 1000
print(json.dumps(out))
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


def run(tree: Path, program: Path, **extra: str) -> dict[str, float]:
    """Milliseconds: the 4- and 64-task batches (``"4"``, ``"64"``) and a parse of
    ``program`` (``"parse"``), with the code of ``tree`` (and ``extra`` in the
    environment)."""
    env = dict(os.environ, PYTHONPATH=str(tree), **extra)
    proc = subprocess.run([sys.executable, "-c", SNIPPET, str(program)], cwd=tree, env=env,
                          capture_output=True, text=True, check=True)
    return json.loads(proc.stdout.splitlines()[-1])  # type: ignore[no-any-return]


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        why = export(Path(tmp))
        if why is not None:
            print(f"round1: skipped: {why}")
            return
        program = Path(tmp) / "bench.tr"
        program.write_text(generate(5000), encoding="utf-8")
        keys = ("4", "64", "parse")
        ours: dict[str, list[float]] = {k: [] for k in keys}
        theirs: dict[str, list[float]] = {k: [] for k in keys}
        pure: list[float] = []
        for _ in range(PAIRS):
            for k, ms in run(ROOT, program).items():
                ours[k].append(ms)
            for k, ms in run(Path(tmp) / "tree", program).items():
                theirs[k].append(ms)
            pure.append(run(ROOT, program, ROUND1_PARSE_ONLY="1",
                            TELEOR_PURE_PARSER="1")["parse"])
    ratio = {k: statistics.median(t / o for t, o in zip(theirs[k], ours[k])) for k in keys}
    pure_ratio = statistics.median(t / o for t, o in zip(theirs["parse"], pure))
    print(f"round1: {native.status()}")
    for k in keys:
        what = "parse of bench/parse.py's 5,000 lines" if k == "parse" else f"{k:>2} tower tasks"
        print(f"round1: {what}: now {statistics.median(ours[k]):7.3f} ms, round 1 "
              f"{statistics.median(theirs[k]):7.3f} ms (medians of {PAIRS} runs, interleaved): "
              f"round 1 / now {ratio[k]:.2f}")
    need = ISSUE_MS / TARGET_MS
    print(f"round1: target 64 tower tasks >= {need:.1f}x faster than round 1 (same run): "
          f"{'met' if ratio['64'] >= need else 'NOT met'} ({ratio['64']:.2f}x)")
    print(f"round1: target parse >= {PARSE_NEED:.1f}x faster than round 1 (same run): "
          f"{'met' if ratio['parse'] >= PARSE_NEED else 'NOT met'} ({ratio['parse']:.2f}x)")
    print(f"round1: (context) the parse with the pure Python driver (TELEOR_PURE_PARSER=1): "
          f"{statistics.median(pure):7.3f} ms, round 1 / now {pure_ratio:.2f}")
    print(f"round1: target 4 tower tasks no slower than round 1 (same run): "
          f"{'met' if ratio['4'] >= 1.0 else 'NOT met'} ({ratio['4']:.2f}x)")


if __name__ == "__main__":
    main()
