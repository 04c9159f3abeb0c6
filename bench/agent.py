"""The multi-task agent: from a percept batch to dispatched controls, 4/16/64 tasks.

Tasks of the two-arm tower program run under the agent, contending for that world's five
resources (arm1, arm2, table1, shared, table2); each measured round applies a percept
batch and lets every task respond in the arbiter's order.  A second, generated program
has 8 resources: each task's atomic call takes two neighbours of a ring r1..r8, so tasks
contend with both neighbours.  A third, generated program has 8 watcher procedures, each
reading its own sensor, under one atomic call over 8 resources; each batch changes one
sensor, so step 7 at the task level (a task whose call reads nothing the batch changed
keeps its round unevaluated) applies to the other tasks: measured with it and without it,
in the same run.  The tower tasks are four calls, each run by a quarter of the tasks: the
tasks of an update share the answers of their pure guards (teleor/runtime/shared.py), and a
task in the state of a task evaluated earlier in the update takes that round over when the
arbiter answers it alike (teleor/runtime/twins.py): the tower figures are measured with
both, and, interleaved, with the guard answers shared alone and with nothing shared.  Median
and p99 over 200 rounds.  Targets: under 1 ms median for 4 tasks of the tower program; 64 tower
tasks at most 3 ms median, and at most 12x the 4-task time (issue #21).
"""

from __future__ import annotations

import statistics
import time
from pathlib import Path

from teleor.logic.ground import term_of
from teleor.lang.parser import parse_file, parse_query
from teleor.runtime.agent import Agent
from teleor.runtime.beliefs import Update
from teleor.logic.terms import Term
from teleor.runtime.evaluator import Program

ROOT = Path(__file__).resolve().parent.parent
CALLS = ["makeTower(arm1, [3, 1], table1)", "makeTower(arm2, [5, 2], table2)",
         "makeTower(arm1, [6, 4], table1)", "makeTower(arm2, [8, 7], table2)"]


def measure(n_tasks: int, rounds: int = 200, shared: bool = True,
            share_rounds: bool | None = None) -> tuple[float, float]:
    """``shared``: guard answers shared; ``share_rounds`` (default: as ``shared``): whole
    rounds shared."""
    program = Program(parse_file(str(ROOT / "examples" / "towers_two_arm.tr")).program)
    agent = Agent(program)
    agent.shared = shared
    agent.share_rounds = shared if share_rounds is None else share_rounds
    for i in range(n_tasks):
        agent.start_task(f"t{i}", term_of(parse_query(CALLS[i % len(CALLS)]), program.db))  # type: ignore[arg-type]
    worlds = [
        ["on(1, table2)", "on(2, table1)", "on(3, table1)", "on(4, table2)", "on(5, table2)",
         "on(6, table1)", "on(7, table1)", "on(8, table1)"],
        ["on(1, table2)", "on(2, table1)", "on(3, table1)", "on(4, table2)", "on(5, table2)",
         "on(6, table1)", "on(7, table1)", "holding(arm1, 8)"],
    ]
    batches = [[term_of(parse_query(f), program.db) for f in w] for w in worlds]  # type: ignore[arg-type]
    return time_rounds(agent, batches, rounds)


def time_rounds(agent: Agent, batches: list[list[Term]], rounds: int) -> tuple[float, float]:
    """Median and p99 (ms) of a percept batch to dispatched controls, the batches in turn."""
    times = []
    for k in range(rounds):
        t0 = time.perf_counter()
        change = agent.store.apply(Update(percepts=batches[k % len(batches)], time=float(k),
                                          new_percepts=True))
        agent.step(float(k), change)
        times.append(time.perf_counter() - t0)
    times.sort()
    return statistics.median(times) * 1e3, times[int(len(times) * 0.99) - 1] * 1e3


RING = """
res ::= r1 | r2 | r3 | r4 | r5 | r6 | r7 | r8
resource res
percept free: (res), done: (res)
durative use: (res, res)
task_start work: (res, res)
work(A, B) {
  done(A) & done(B) ~> ()
  true ~> hold(A, B)
}
task_atomic hold
hold: (res, res)
hold(A, B) {
  done(A) & done(B) ~> ()
  free(A) ~> use(A, B)
  true ~> use(B, A)
}
"""


def measure_ring(n_tasks: int, rounds: int = 200) -> tuple[float, float]:
    from teleor.lang.parser import parse_text
    program = Program(parse_text(RING, "ring.tr").program)
    agent = Agent(program)
    for i in range(n_tasks):
        a, b = f"r{i % 8 + 1}", f"r{(i + 1) % 8 + 1}"
        agent.start_task(f"t{i}", term_of(parse_query(f"work({a}, {b})"), program.db))  # type: ignore[arg-type]
    batches = [[term_of(parse_query(f"free(r{j})"), program.db) for j in range(1, 9)  # type: ignore[arg-type]
                if (j + k) % 3] for k in range(3)]
    return time_rounds(agent, batches, rounds)


WATCHERS = 8


def watch_program() -> str:
    lines = ["res ::= " + " | ".join(f"r{k}" for k in range(WATCHERS)), "resource res",
             "percept " + ", ".join(f"s{k}: (num)" for k in range(WATCHERS)),
             "durative use: (res, num)", "task_atomic probe", "probe: (res, num)",
             "probe(R, N) {", "  N > 100 ~> ()", "  true ~> use(R, N)", "}"]
    for k in range(WATCHERS):
        lines += [f"task_start w{k}: ()", f"w{k}() {{", f"  s{k}(N) & N > 50 ~> ()",
                  f"  s{k}(N) ~> probe(r{k}, N)", "  true ~> ()", "}"]
    return "\n".join(lines) + "\n"


def measure_watch(n_tasks: int, incremental: bool, rounds: int = 200) -> tuple[float, float]:
    from teleor.lang.parser import parse_text
    program = Program(parse_text(watch_program(), "watch.tr").program)
    agent = Agent(program)
    agent.incremental = incremental
    for i in range(n_tasks):
        agent.start_task(f"t{i}", term_of(parse_query(f"w{i % WATCHERS}()"), program.db))  # type: ignore[arg-type]
    # one sensor's reading changes per batch, in turn; the others stay as they were
    batches = []
    for k in range(2 * WATCHERS):
        batches.append([term_of(parse_query(f"s{j}({(k if j == k % WATCHERS else 0) % 40})"),
                                program.db) for j in range(WATCHERS)])  # type: ignore[arg-type]
    return time_rounds(agent, batches, rounds)


Figures = tuple[float, float]


def steady(n_tasks: int, repeats: int = 5) -> tuple[Figures, Figures, Figures]:
    """Median of the per-run medians (and of the p99s): everything shared, the guards'
    answers alone, nothing; the runs interleaved: this VM's timer noise is large."""
    runs: tuple[list[Figures], list[Figures], list[Figures]] = ([], [], [])
    for _ in range(repeats):
        runs[0].append(measure(n_tasks))
        runs[1].append(measure(n_tasks, share_rounds=False))
        runs[2].append(measure(n_tasks, shared=False))
    on, guards, off = ((statistics.median(m for m, _ in r), statistics.median(p for _, p in r))
                       for r in runs)
    return on, guards, off


def main() -> None:
    both = {n: steady(n) if n < 64 else steady(n, 3) for n in (4, 16, 64)}
    results = {n: on for n, (on, _, _) in both.items()}
    for n, ((med, p99), (med_guards, _), (med_off, _)) in both.items():
        print(f"agent: {n:3d} tasks, 5 resources: median {med:7.3f} ms, p99 {p99:7.3f} ms "
              f"per percept batch ({med_guards:7.3f} ms sharing guard answers only, "
              f"{med_off:7.3f} ms sharing nothing)")
    for n in (4, 16, 64):
        med, p99 = measure_ring(n)
        print(f"agent: {n:3d} tasks, 8 resources (ring): median {med:7.3f} ms, p99 "
              f"{p99:7.3f} ms per percept batch")
    on = measure_watch(64, True)
    off = measure_watch(64, False)
    print(f"agent:  64 tasks, 8 watchers, one sensor changed per batch: median {on[0]:7.3f} ms "
          f"with step 7 at the task level, {off[0]:7.3f} ms without ({off[0] / on[0]:.1f}x)")
    med4, med64 = results[4][0], results[64][0]
    print(f"agent: target 4 tasks under 1 ms median: {'met' if med4 < 1 else 'NOT met'} "
          f"({med4:.3f} ms)")
    print(f"agent: target 64 tower tasks at most 3 ms median per percept batch: "
          f"{'met' if med64 <= 3 else 'NOT met'} ({med64:.3f} ms)")
    ratio = med64 / med4
    print(f"agent: target 64-task time at most 12x the 4-task time: "
          f"{'met' if ratio <= 12 else 'NOT met'} ({ratio:.1f}x: {med64:.3f} ms / {med4:.3f} ms)")


if __name__ == "__main__":
    main()
