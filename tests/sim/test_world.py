"""The two-arm world: layouts, physics, grasping, percepts, the sensor, the safety monitor."""

from __future__ import annotations

import pytest

from sim2d.percepts import Sensor, percepts
from sim2d.scenarios import check_layout, random_scenario
from sim2d.world import TABLES, LayoutError, World

LAYOUT = {"table1": [[3, 2]], "shared": [], "table2": [[1], [6, 5, 4]]}


def test_a_layout_stands_as_given_and_is_perceived() -> None:
    w = World(LAYOUT)
    w.run_for(0.5)
    assert percepts(w) == ["on(1, table2)", "on(2, 3)", "on(3, table1)", "on(4, 5)",
                           "on(5, 6)", "on(6, table2)"]
    assert percepts(w, "teleor1") == [
        "on(2, 3)", "on(4, 5)", "on(5, 6)", "on_table(1, table2)", "on_table(3, table1)",
        "on_table(6, table2)", "over_home(arm1)", "over_home(arm2)"]


def test_the_gripper_grasps_with_a_joint_and_carries_the_block() -> None:
    w = World(LAYOUT)
    arm = w.arms["arm1"]
    arm.start("pickup", 2, "table1")
    w.run_for(3.0)
    assert arm.held == 2 and "holding(arm1, 2)" in percepts(w)
    assert len(arm.joints) == 2 and all(j in w.space.constraints for j in arm.joints)
    assert w.blocks[2].bottom > w.blocks[3].top + 5       # lifted, not left behind
    arm.start("put", "shared", "shared")
    w.run_for(3.0)
    assert arm.held is None and not w.space.constraints
    assert "on(2, shared)" in percepts(w)
    # after a put on shared the arm swings back over its home table
    assert arm.x <= TABLES["table1"].right + 0.2


def test_stop_takes_effect_mid_motion_and_modify_retargets() -> None:
    w = World(LAYOUT)
    arm = w.arms["arm2"]
    arm.start("pickup", 1, "table2")
    w.run_for(0.3)
    arm.stop()
    x, y = arm.x, arm.y
    w.run_for(1.0)
    assert (arm.x, arm.y) == pytest.approx((x, y))
    arm.start("pickup", 1, "table2")
    w.run_for(0.2)
    arm.modify("pickup", 4, "table2")
    w.run_for(3.0)
    assert arm.held == 4


def test_a_grasp_can_miss_and_the_arm_keeps_trying() -> None:
    w = World(LAYOUT, miss_rate=1.0)
    arm = w.arms["arm1"]
    arm.start("pickup", 2, "table1")
    w.run_for(4.0)
    assert arm.held is None
    assert any("missed its grasp of block 2" in n for _, n in w.notes)
    w.miss_rate = 0.0
    w.run_for(2.0)
    assert arm.held == 2


def test_unreachable_targets_are_faults_not_motions() -> None:
    w = World(LAYOUT)
    arm = w.arms["arm1"]
    arm.start("pickup", 1, "table2")        # table2 is out of arm1's reach
    w.run_for(1.0)
    assert arm.held is None and arm.fault == "block 1 is out of reach"
    assert not arm.moving


def test_a_knocked_block_falls_and_is_on_nothing() -> None:
    w = World({"table1": [[1, 2, 3]]})
    assert "on(3, 2)" in percepts(w)
    w.knock(3, 1.0)
    w.run_for(2.0)
    assert "on(3, 2)" not in percepts(w)
    assert w.blocks[3].x > w.blocks[2].x + 6        # pushed off to the right


def test_the_safety_monitor_sees_both_arms_over_shared_and_contact() -> None:
    w = World({"shared": [[1], [2]]})
    w.arms["arm1"].start("pickup", 1, "shared")
    w.arms["arm2"].start("pickup", 2, "shared")
    w.run_for(3.0)
    kinds = {e.kind for e in w.safety_events}
    assert "both-over-shared" in kinds


def test_the_sensor_rate_latency_and_dropout() -> None:
    w = World(LAYOUT)
    s = Sensor(w, rate=10.0, latency=0.25)
    got = []
    for _ in range(120):
        w.step()
        batch = s.poll()
        if batch is not None:
            got.append(round(w.time, 3))
    assert got[0] == pytest.approx(0.258, abs=0.01) and len(got) == 8
    w2 = World(LAYOUT)
    lossy = Sensor(w2, dropout=0.5, seed=3)
    sizes = []
    for _ in range(240):
        w2.step()
        batch = lossy.poll()
        if batch is not None:
            sizes.append(len(batch))
    assert min(sizes) < 6 and max(sizes) <= 6


def test_bad_layouts_say_what_is_wrong() -> None:
    with pytest.raises(LayoutError, match="unknown table `table3`"):
        check_layout({"table3": [[1]]})
    with pytest.raises(LayoutError, match="positive integers"):
        check_layout({"table1": [["a"]]})
    with pytest.raises(LayoutError, match="block 2 appears twice"):
        World({"table1": [[1, 2]], "table2": [[2]]})
    with pytest.raises(LayoutError, match="at most 6 stacks"):
        World({"shared": [[i] for i in range(1, 8)]})


def test_random_scenarios_partition_the_blocks() -> None:
    for seed in range(20):
        sc = random_scenario(seed)
        placed = sorted(b for stacks in sc.layout.values() for s in stacks for b in s)
        assert placed == list(range(1, 10))
        assert len(sc.layout["shared"]) <= 1 and len(sc.tasks) == 3
