"""The multi-task agent: from a percept batch to dispatched controls, 4/16/64 tasks.

Tasks of the two-arm tower program run under the agent, contending for that world's five
resources (arm1, arm2, table1, shared, table2; the issue asks for 8 resources, which this
program does not have); each measured round applies a percept batch and lets every task
respond in the arbiter's order.  Median and p99 over 200 rounds.  Target (issue: agent):
under 1 ms median for 4 tasks of the tower program.
"""

from __future__ import annotations

import statistics
import time
from pathlib import Path

from teleor.facts import term_of
from teleor.lang.parser import parse_file, parse_query
from teleor.runtime.agent import Agent
from teleor.runtime.beliefs import Update
from teleor.runtime.evaluator import Program

ROOT = Path(__file__).resolve().parent.parent
CALLS = ["makeTower(arm1, [3, 1], table1)", "makeTower(arm2, [5, 2], table2)",
         "makeTower(arm1, [6, 4], table1)", "makeTower(arm2, [8, 7], table2)"]


def measure(n_tasks: int, rounds: int = 200) -> tuple[float, float]:
    program = Program(parse_file(str(ROOT / "examples" / "towers_two_arm.tr")).program)
    agent = Agent(program)
    for i in range(n_tasks):
        agent.start_task(f"t{i}", term_of(parse_query(CALLS[i % len(CALLS)]), program.db))  # type: ignore[arg-type]
    worlds = [
        ["on(1, table2)", "on(2, table1)", "on(3, table1)", "on(4, table2)", "on(5, table2)",
         "on(6, table1)", "on(7, table1)", "on(8, table1)"],
        ["on(1, table2)", "on(2, table1)", "on(3, table1)", "on(4, table2)", "on(5, table2)",
         "on(6, table1)", "on(7, table1)", "holding(arm1, 8)"],
    ]
    batches = [[term_of(parse_query(f), program.db) for f in w] for w in worlds]  # type: ignore[arg-type]
    times = []
    for k in range(rounds):
        t0 = time.perf_counter()
        change = agent.store.apply(Update(percepts=batches[k % 2], time=float(k),
                                          new_percepts=True))
        agent.step(float(k), change)
        times.append(time.perf_counter() - t0)
    times.sort()
    return statistics.median(times) * 1e3, times[int(len(times) * 0.99) - 1] * 1e3


def main() -> None:
    results = {n: measure(n) for n in (4, 16, 64)}
    for n, (med, p99) in results.items():
        print(f"agent: {n:3d} tasks, 5 resources: median {med:7.3f} ms, p99 {p99:7.3f} ms "
              "per percept batch")
    med4 = results[4][0]
    print(f"agent: target 4 tasks under 1 ms median: {'met' if med4 < 1 else 'NOT met'} "
          f"({med4:.3f} ms)")


if __name__ == "__main__":
    main()
