"""Coherent percepts: every batch accounts for every block once; a grasp and a release
each change holding and on/on_table in one batch; noise does not make facts flicker;
TeleoR 1.0's tracking/1; percepts a program does not declare are reported by name."""

from __future__ import annotations

import re

import pytest

from sim2d.percepts import Sensor
from sim2d.scenarios import DEMO, PAPER
from sim2d.world import World
from teleor.lang.parser import parse_text
from teleor.logic.terms import Atom, Struct, term_text
from teleor.runtime.evaluator import Program
from tests.conftest import ROOT
from tests.sim.helpers import batches, program, run_in

PAPER_PROGRAM = program("towers_two_arm.tr")
TELEOR1_PROGRAM = program("towers_two_arm.qlg")
BLOCK_FACT = re.compile(r"^(holding|on|on_table)\((.*)\)$")


def placements(facts: list[str], profile: str) -> dict[int, list[str]]:
    """block -> every fact that places it (held, on a block, on a table)."""
    out: dict[int, list[str]] = {}
    for f in facts:
        m = BLOCK_FACT.match(f)
        if not m:
            continue
        args = [a.strip() for a in m.group(2).split(",")]
        block = int(args[1]) if m.group(1) == "holding" else int(args[0])
        out.setdefault(block, []).append(f)
    return out


@pytest.mark.parametrize("prog, profile, noise, latency", [
    (PAPER_PROGRAM, "paper", 0.0, 0.0),
    (PAPER_PROGRAM, "paper", 0.3, 0.3),
    (TELEOR1_PROGRAM, "teleor1", 0.3, 0.1),
])
def test_every_batch_places_every_block_exactly_once(prog: Program, profile: str,
                                                     noise: float, latency: float) -> None:
    s, events, run = run_in(World(DEMO.layout, seed=3), prog, DEMO.tasks, profile, seed=3,
                            noise=noise, latency=latency)
    assert s.done, s.reason()
    seen = batches(events)
    assert len(seen) > 200
    for b in seen:
        where = placements(b["facts"], profile)
        assert sorted(where) == list(range(1, 10)), (b["time"], b["facts"])
        assert all(len(v) == 1 for v in where.values()), (b["time"], where)


def test_a_grasp_and_a_release_each_change_holding_and_on_in_one_batch() -> None:
    s, events, _ = run_in(World(DEMO.layout), PAPER_PROGRAM, DEMO.tasks, "paper")
    assert s.done
    seen = batches(events)
    grasps = releases = 0
    for before, after in zip(seen, seen[1:]):
        held_before = {f for f in before["facts"] if f.startswith("holding(")}
        held_after = {f for f in after["facts"] if f.startswith("holding(")}
        for f in held_after - held_before:            # a grasp
            block = f.split(",")[1].strip(" )")
            assert not any(g.startswith(f"on({block},") for g in after["facts"])
            assert any(g.startswith(f"on({block},") for g in before["facts"])
            grasps += 1
        for f in held_before - held_after:            # a release
            block = f.split(",")[1].strip(" )")
            assert any(g.startswith(f"on({block},") for g in after["facts"]), after
            releases += 1
    assert grasps >= 6 and releases >= 6


def test_noise_does_not_make_a_still_world_flicker() -> None:
    w = World({"table1": [[3, 2, 1]], "shared": [[4]], "table2": [[6, 5]]})
    sensor = Sensor(w, "teleor1", noise=0.3, seed=5)
    got = []
    for _ in range(120 * 30):
        w.step()
        b = sensor.poll()
        if b is not None:
            got.append(tuple(b))
    assert len(got) >= 300
    assert len(set(got)) == 1, set(got)
    # without hysteresis the same noise flickers: the strict test alone loses facts
    from sim2d.percepts import percepts
    import random
    rng = random.Random(1)
    fresh = {tuple(percepts(w, "teleor1", rng, 0.3)) for _ in range(300)}
    assert len(fresh) > 1


def test_a_knocked_block_is_on_nothing_only_while_it_falls() -> None:
    w = World({"table1": [[1, 2, 3]]})
    sensor = Sensor(w, "paper")
    w.knock(3, -1.0)                                   # off table1's left edge
    series = []
    for _ in range(120 * 3):
        w.step()
        b = sensor.poll()
        if b is not None:
            series.append((w.time, [term_text(f) for f in b]))
    on_nothing = [t for t, b in series if not any(f.startswith("on(3,") for f in b)]
    assert on_nothing                                  # it fell ...
    assert w.blocks[3].top < 0                         # ... to the floor, where it lies
    assert not any(f.startswith("on(3,") for f in series[-1][1])
    assert all("on(2, 1)" in b and "on(1, table1)" in b for _, b in series)


def test_the_teleor1_profile_is_the_authors_two_arm_vocabulary() -> None:
    from sim2d.two_arm import TELEOR1
    assert sorted(TELEOR1.percepts.values()) == [
        "holding(arm, block)", "on(block, block)", "on_table(block, table)",
        "over_home(arm)", "tracking(arm)"]
    assert sorted(TELEOR1.actions.values()) == [
        "pickup(arm, block, table)", "put_on_block(arm, block, table)",
        "put_on_table(arm, table)"]
    s, events, _ = run_in(World(PAPER.layout), TELEOR1_PROGRAM, PAPER.tasks, "teleor1")
    assert s.done, s.reason()
    seen = batches(events)
    assert any("tracking(arm2)" in b["facts"] for b in seen)
    assert all(b["rejected"] == [] for b in seen)       # every fact is one it declares
    assert not any("tracking(arm1)" in b["facts"] and "holding(arm1, 1)" not in b["facts"]
                   and b["time"] < 0.05 for b in seen)


OLD_TRACKING = (ROOT / "examples" / "towers_two_arm.qlg").read_text().replace(
    "tel_percept tracking(arm)\n", "tel_percept tracking(arm, block)\n")


def test_a_percept_the_program_does_not_declare_is_reported_once_by_name() -> None:
    assert "tracking(arm, block)" in OLD_TRACKING
    r = parse_text(OLD_TRACKING, "old.qlg")
    assert r.ok
    prog = Program(r.program)
    s, events, run = run_in(World(PAPER.layout), prog, PAPER.tasks, "teleor1", max_time=20)
    notes = [n for _, n in run.world.notes]
    vocab = [n for n in notes if "tracking/1" in n and "does not declare" in n]
    assert len(vocab) == 1 and "it declares tracking/2" in vocab[0]
    assert any("declares percept tracking/2, which the two-arm world" in n for n in notes)
    rejected = [n for n in notes if n.startswith("percept `tracking(")]
    assert len(rejected) == 1 and "not a declared percept" in rejected[0]
    world_events = [e for e in events if e["event"] == "world"]
    assert world_events[0]["time"] == 0.0 and "tracking/1" in world_events[0]["note"]


def test_a_batch_is_ground_terms_the_agent_believes_as_they_are() -> None:
    # the sensor hands terms (labels are numbers, tables and arms atoms), never text
    w = World({"table1": [[1]], "table2": [[3, 2]]})
    sensor = Sensor(w, "teleor1")
    batch = None
    while batch is None:
        w.step()
        batch = sensor.poll()
    assert Struct("on", (2, 3)) in batch and Struct("on_table", (1, Atom("table1"))) in batch
    assert Struct("over_home", (Atom("arm1"),)) in batch
    assert all(type(f) is Struct for f in batch)
    texts = [term_text(f) for f in batch]
    assert texts == sorted(texts)
    # and the run believes exactly those facts
    prog = program("towers_two_arm.qlg")
    summary, events, run = run_in(w, prog, [], profile="teleor1", max_time=0.5)
    believed = run.replay.agent.store.snapshot().all_facts()
    for f in (Struct("on", (2, 3)), Struct("on_table", (1, Atom("table1")))):
        assert f in believed


def test_a_fact_keeps_its_arguments_types() -> None:
    from sim2d.profiles import fact
    assert fact("see", "bottle", 1) == Struct("see", (Atom("bottle"), 1))
    one = fact("see", "bottle", 1.0).args[1]
    assert type(one) is float                      # not the int fact made just before
    assert type(fact("see", "bottle", 1).args[1]) is int
    assert term_text(fact("holding")) == "holding()"
    assert fact("on", 2, "table1") is fact("on", 2, "table1")   # made once, shared
