"""The tower programs run in the simulator: towers built, hand-overs through shared,
recovery from disturbances, no clash, conformance of the arbiter trace, both profiles."""

from __future__ import annotations

import json

import pytest

from sim2d.interface import SimRun, Summary, parse_disturbance
from sim2d.percepts import Sensor
from sim2d.scenarios import DEMO, PAPER, Scenario, random_scenario
from sim2d.world import World
from teleor.facts import term_of
from teleor.lang.parser import parse_file, parse_query
from teleor.runtime.evaluator import Program
from teleor.runtime.trace import ListSink
from teleor.runtime.tracecheck import replay_arbiter, run_tlatools, tlatools_job
from tests.conftest import ROOT

PAPER_PROGRAM = Program(parse_file(str(ROOT / "examples" / "towers_two_arm.tr")).program)
TELEOR1_PROGRAM = Program(parse_file(str(ROOT / "examples" / "towers_two_arm.qlg")).program)
TLATOOLS = ROOT / ".tools" / "bin" / "tlatools"


def simulate(sc: Scenario, program: Program = PAPER_PROGRAM, profile: str = "paper",
             disturb: tuple[str, ...] = (), seed: int = 0, max_time: float = 300.0,
             **sensor: float) -> tuple[Summary, list[dict], World]:
    tasks = [(f"task{i}", term_of(parse_query(c), program.db))  # type: ignore[arg-type]
             for i, c in enumerate(sc.tasks, start=1)]
    world = World(sc.layout, seed=seed)
    sink = ListSink()
    run = SimRun(program, tasks, world, Sensor(world, profile, seed=seed, **sensor), sink,
                 [parse_disturbance(d) for d in disturb])
    return run.run(max_time), sink.events, world


def percept_times(events: list[dict], fact: str) -> list[float]:
    return [e["time"] for e in events if e["event"] == "percepts" and fact in e["facts"]]


def test_the_demo_builds_all_three_towers_handing_blocks_over_through_shared() -> None:
    s, events, world = simulate(DEMO)
    assert s.done, s.reason()
    assert s.towers["table1"] == [[1, 2, 3], [8, 9]] or s.towers["table1"] == [[8, 9], [1, 2, 3]]
    assert s.towers["table2"] == [[7, 4, 5, 6]]
    # 1, 8 and 9 crossed from table2 and 7 from table1, each resting on shared on the way
    for b in (1, 7, 8, 9):
        assert percept_times(events, f"on({b}, shared)"), b
    assert s.safety == [] and world.safety_events == []
    assert s.waits.get("shared", 0) > 0         # tasks really contended for shared
    assert s.sim_time < 120


def test_a_cross_table_transfer_uses_both_arms() -> None:
    s, events, _ = simulate(PAPER)
    assert s.done, s.reason()
    assert percept_times(events, "holding(arm2, 1)") and percept_times(events, "holding(arm1, 1)")
    first_on_shared = percept_times(events, "on(1, shared)")[0]
    assert percept_times(events, "holding(arm2, 1)")[0] < first_on_shared < \
        percept_times(events, "holding(arm1, 1)")[0]


HALF = Scenario("half", {"table1": [[3], [2]], "table2": [[1]]},
                ("makeTower(arm1, [1, 2, 3], table1)",), "one tower from scratch")


def test_a_block_taken_from_a_half_built_tower_is_fetched_back() -> None:
    s0, events0, _ = simulate(HALF)
    assert s0.done
    two_on_three = percept_times(events0, "on(2, 3)")[0]
    one_on_two = percept_times(events0, "on(1, 2)")[0]
    assert one_on_two - two_on_three > 2
    t = round(two_on_three + 1.0, 1)          # the tower is [2, 3]: a hand takes 2 away
    s, events, world = simulate(HALF, disturb=(f"{t}: move 2 to table2",))
    dist = [e for e in events if e["event"] == "disturbance"]
    assert dist and dist[0]["result"] == "block 2 moved to table2"
    after = [e for e in events if e["event"] == "percepts" and e["time"] > t + 0.2]
    assert "on(2, table2)" in after[0]["facts"]
    assert s.done, s.reason()
    assert s.towers["table1"] == [[1, 2, 3]]
    assert [t2 for t2 in percept_times(events, "holding(arm2, 2)") if t2 > t]  # handed back
    assert world.safety_events == []


def test_a_knocked_tower_is_rebuilt() -> None:
    s, events, world = simulate(DEMO, disturb=("25: knock 7 left",))
    assert s.done, s.reason()
    assert world.safety_events == []


def test_noise_and_latency_slow_the_run_but_it_finishes() -> None:
    s0, _, _ = simulate(PAPER)
    s, _, world = simulate(PAPER, noise=0.1, latency=0.3, seed=4)
    assert s.done, s.reason()
    assert s.sim_time > s0.sim_time
    assert world.safety_events == []


def test_a_dropped_holding_percept_can_strand_a_held_block() -> None:
    # A finding, not a wish: moveAcrossToLoc continues a move only `while holding(...)`;
    # one batch without the holding fact ends that firing, and no rule of the paper's
    # program starts a new one for a block that is held and so on nothing.
    s, events, world = simulate(PAPER, noise=0.1, latency=0.2, dropout=0.02, seed=4,
                                max_time=120)
    assert not s.done
    assert world.arms["arm1"].held == 1 and world.arms["arm1"].action is None
    # the run says so: its rules only flicker with the lost facts, nothing moves
    assert s.outcome == "stuck" and s.sim_time < 100
    assert "block 1 is held by arm1, which has no action to go on with" in s.stuck["task1"]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_random_layouts_finish_without_clash(seed: int) -> None:
    s, _, world = simulate(random_scenario(seed), seed=seed)
    assert s.done, s.reason()
    assert world.safety_events == [] and not s.failed


@pytest.mark.slow
def test_fifty_random_layouts_never_deadlock_or_clash() -> None:
    for seed in range(50):
        s, _, world = simulate(random_scenario(seed), seed=seed)
        assert s.done, (seed, s.reason())
        assert world.safety_events == [], seed


def test_the_arbiter_trace_of_a_sim_run_conforms_to_the_spec() -> None:
    s, events, _ = simulate(DEMO)
    r = replay_arbiter([e for e in events if e["event"] == "arbiter"])
    assert r.updates > 100
    if TLATOOLS.exists():
        verdict = run_tlatools(tlatools_job(r, (ROOT / "spec" / "TaskArbiter.tla").read_text()),
                               TLATOOLS)
        assert verdict.ok, verdict.detail


def test_the_teleor1_spelling_program_builds_its_towers_on_the_teleor1_profile() -> None:
    s, events, world = simulate(DEMO, TELEOR1_PROGRAM, "teleor1")
    assert s.done, s.reason()
    assert any("on_table(1, shared)" in e["facts"] for e in events if e["event"] == "percepts")
    controls = [c for e in events if e["event"] == "round" for c in e["controls"]]
    assert any(c.startswith("start(put_on_block(") for c in controls)
    assert any(c.startswith("start(put_on_table(") for c in controls)
    assert world.safety_events == []


def test_the_same_seed_gives_the_same_trace() -> None:
    _, a, _ = simulate(PAPER, seed=7, noise=0.2)
    _, b, _ = simulate(PAPER, seed=7, noise=0.2)
    assert json.dumps(a) == json.dumps(b)


def test_the_live_status_shows_tasks_fired_procedures_resources_and_stacks() -> None:
    import io

    from rich.console import Console

    from sim2d.runner import table
    tasks = [(f"task{i}", term_of(parse_query(c), PAPER_PROGRAM.db))  # type: ignore[arg-type]
             for i, c in enumerate(DEMO.tasks, start=1)]
    world = World(DEMO.layout)
    run = SimRun(PAPER_PROGRAM, tasks, world, Sensor(world), ListSink())
    run.run(1.0, until_done=False)
    out = io.StringIO()
    Console(file=out, width=200).print(table(run))
    rows = {line.split("│")[1].strip(): [c.strip() for c in line.split("│")[2:-1]]
            for line in out.getvalue().splitlines() if line.startswith("│")}
    assert rows["task1"] == ["running", "makeTower(arm1, [1, 2, 3], table1)",
                             "tower([1, 2, 3], table1)",
                             "makeTower#4 > moveAcrossToLoc#3 > moveToLoc#4",
                             "arm2, shared, table2", ""]
    assert rows["task2"][0] == "waiting #1" and rows["task2"][5] == "arm1, shared, table1"
    assert "stacks (top first): table1: [2, 3] [7]" in out.getvalue()
