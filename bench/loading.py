"""Loading facts: a facts file of n facts, and one percept batch of n facts through the
agent, each the median of repeated runs (issue #15: both used to be quadratic).

Targets: a 20k-fact file loads in at most 2.5 x the time of a 10k-fact file (linear, with
room for noise), and a 20k-fact percept batch goes through the agent (the BeliefStore
update and a task's round) in under 100 ms.
"""

from __future__ import annotations

import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from teleor.facts import load_facts_file  # noqa: E402
from teleor.lang.parser import parse_text  # noqa: E402
from teleor.logic.terms import Atom, Struct, Term  # noqa: E402
from teleor.runtime.beliefs import BeliefStore  # noqa: E402
from teleor.runtime.evaluator import Program  # noqa: E402
from teleor.runtime.replay import AgentReplay, ScriptLine  # noqa: E402
from teleor.runtime.trace import NullSink  # noqa: E402

PROGRAM = """
percept reading: (num, num)
percept go: ()
durative move: (num)
tel_start watch: ()
watch() {
  reading(0, V) & go() ~> move(V)
  true ~> ()
}
"""
RATIO_TARGET = 2.5
BATCH_TARGET_S = 0.100
RUNS = 5


def median_time(fn: object, runs: int = RUNS) -> float:
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        fn()  # type: ignore[operator]
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def facts_file(n: int, directory: str) -> str:
    path = os.path.join(directory, f"facts{n}.facts")
    with open(path, "w", encoding="utf-8") as f:
        for i in range(n):
            f.write(f"reading({i}, {i % 97})\n" if i % 2 else f"seen(s{i}, {i})\n")
    return path


def main() -> int:
    prog = parse_text(PROGRAM).program
    program = Program(prog)
    file_times = {}
    with tempfile.TemporaryDirectory() as tmp:
        for n in (10_000, 20_000, 40_000):
            path = facts_file(n, tmp)

            def load(path: str = path) -> None:
                loaded = load_facts_file(path, program.db, BeliefStore(prog))
                assert not loaded.diagnostics, loaded.diagnostics[:3]
            file_times[n] = median_time(load, 3)
            print(f"facts file, {n:>6} facts: {file_times[n] * 1000:8.1f} ms (median of 3)")
    ratio = file_times[20_000] / file_times[10_000]
    print(f"20k / 10k facts file: {ratio:.2f} x")
    print(f"target facts file 20k <= {RATIO_TARGET} x 10k: "
          f"{'met' if ratio <= RATIO_TARGET else 'NOT met'}")

    batch: list[Term] = [Struct("reading", (i, i % 97)) for i in range(20_000)] + [Atom("go")]
    store_t = median_time(lambda: BeliefStore(prog).perceive(batch))
    print(f"20k-fact percept batch, BeliefStore update: {store_t * 1000:7.1f} ms (median of {RUNS})")

    def through_agent() -> None:
        replay = AgentReplay(program, [("w", Atom("watch"))], NullSink(), monitor=True)
        replay.feed(ScriptLine(1, 0.0, "percepts", batch))
        assert replay.last["w"].actions and not replay.failed
    agent_t = median_time(through_agent)
    print(f"20k-fact percept batch through the agent (update + round): {agent_t * 1000:7.1f} ms "
          f"(median of {RUNS})")
    print(f"target 20k-fact batch through the agent < {BATCH_TARGET_S * 1000:.0f} ms: "
          f"{'met' if agent_t < BATCH_TARGET_S else 'NOT met'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
