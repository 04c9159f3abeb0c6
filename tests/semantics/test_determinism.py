"""Point 12 of issue 13: the same program and script give the same trace bytes whatever
the hash seed (docs/trace.md; README, reliability).  The percept event of a single-task
run lists every fact, read from a store whose tables are keyed by predicate: their order
must not follow the hash seed."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

PROGRAM = """
percept a: (num), b: (num), c: (num), d: (num), e: (num), f: (num), g: (num), h: (num)
durative move: (num)
dyn seen(num)
p: ()
p() {
  a(X) & b(Y) ~> move(X) ++ remember([seen(Y)])
  true ~> ()
}
"""
SCRIPT = """\
{"t": 0.0, "percepts": ["h(1)", "g(1)", "f(1)", "e(1)", "d(1)", "c(1)", "b(1)", "a(1)"]}
{"t": 1.0, "percepts": ["a(2)", "c(2)", "e(2)", "g(2)", "b(2)", "d(2)", "f(2)", "h(2)"]}
{"t": 2.0, "add": ["a(3)", "h(3)", "d(3)"], "remove": ["a(2)"]}
"""


def test_traces_do_not_depend_on_the_hash_seed(tmp_path: Path) -> None:
    (tmp_path / "p.tr").write_text(PROGRAM)
    (tmp_path / "s.jsonl").write_text(SCRIPT)
    outs = set()
    for seed in ("1", "2", "3", "4"):
        env = dict(os.environ, PYTHONHASHSEED=seed)
        proc = subprocess.run([sys.executable, "-m", "teleor", "trace", str(tmp_path / "p.tr"),
                               "--task", "p()", "--percepts", str(tmp_path / "s.jsonl"),
                               "--format", "jsonl"], capture_output=True, text=True, env=env,
                              timeout=120)
        assert proc.returncode == 0, proc.stderr
        outs.add(proc.stdout)
    assert len(outs) == 1
    facts = [line for line in outs.pop().splitlines() if '"event": "percepts"' in line][0]
    # predicate order, then as stored (the script's order within a predicate)
    assert '"facts": ["a(1)", "b(1)", "c(1)", "d(1)", "e(1)", "f(1)", "g(1)", "h(1)"]' in facts
