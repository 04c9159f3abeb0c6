"""sim2d: the real-time factor of a headless three-task run (the demo scenario).

The two-arm tower program builds the demo's three towers in the Pymunk world, with no
recording and no trace: simulated seconds per wall-clock second, median of 5 runs, and
where the time goes (physics alone, for the same simulated span).  Target (issue: sim2d):
a real-time factor of at least 20.
"""

from __future__ import annotations

import statistics
import time
from pathlib import Path

from sim2d.interface import SimRun
from sim2d.percepts import Sensor
from sim2d.scenarios import DEMO
from sim2d.world import World
from teleor.facts import term_of
from teleor.lang.parser import parse_file, parse_query
from teleor.runtime.evaluator import Program
from teleor.runtime.trace import NullSink

ROOT = Path(__file__).resolve().parent.parent


def one_run() -> tuple[float, float, bool]:
    program = Program(parse_file(str(ROOT / "examples" / "towers_two_arm.tr")).program)
    tasks = [(f"task{i}", term_of(parse_query(c), program.db))  # type: ignore[arg-type]
             for i, c in enumerate(DEMO.tasks, start=1)]
    world = World(DEMO.layout)
    run = SimRun(program, tasks, world, Sensor(world), NullSink())
    t0 = time.perf_counter()
    s = run.run(600.0)
    return s.sim_time, time.perf_counter() - t0, s.done


def physics_only(sim_time: float) -> float:
    world = World(DEMO.layout)
    t0 = time.perf_counter()
    world.run_for(sim_time)
    return time.perf_counter() - t0


def main() -> None:
    runs = [one_run() for _ in range(5)]
    assert all(done for _, _, done in runs), "a demo run did not finish"
    sim = statistics.median(s for s, _, _ in runs)
    wall = statistics.median(w for _, w, _ in runs)
    factor = statistics.median(s / w for s, w, _ in runs)
    phys = physics_only(sim)
    print(f"demo scenario, 3 tasks: {sim:.1f} s simulated in {wall:.2f} s wall (median of 5)")
    print(f"  real-time factor {factor:.0f}x; physics alone {sim / phys:.0f}x "
          f"({phys / wall * 100:.0f}% of the run's time)")
    print(f"target real-time factor >= 20x: {'met' if factor >= 20 else 'NOT met'}")


if __name__ == "__main__":
    main()
