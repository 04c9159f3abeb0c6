"""The one-arm world and the bottles world: their vocabularies, layouts, and the
programs written for them reaching their goals."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from sim2d import bottles, one_arm
from sim2d.percepts import percepts
from teleor.cli import main
from tests.conftest import ROOT
from tests.sim.helpers import batches, program, run_in

ONE_ARM = str(ROOT / "examples" / "towers_one_arm_1.qlg")
BOTTLE = str(ROOT / "examples" / "bottle.tr")
COLLECTOR = str(ROOT / "examples" / "bottle_collector.qlg")


def test_the_one_arm_world_speaks_teleor1s_one_arm_vocabulary() -> None:
    w = one_arm.make_world({"table": [[1], [3, 2]]})
    w.run_for(0.3)
    assert percepts(w) == ["on(2, 3)", "on_table(1)", "on_table(3)"]
    w.arms["arm"].start("pickup", 2, "table")
    w.run_for(3.0)
    assert "holding(2)" in percepts(w) and "on(2, 3)" not in percepts(w)
    assert sorted(one_arm.TELEOR1.actions.values()) == [
        "pickup(block)", "put_on_block(block)", "put_on_table()"]


def test_three_tower_tasks_share_the_one_arm_through_the_agent_wide_lock() -> None:
    prog = program("towers_one_arm_1.qlg")
    assert prog.implicit_resource            # tel_atomic with no resource parameters
    w = one_arm.make_world({"table": [[1], [3, 2], [6, 5, 4]]}, seed=2)
    s, events, _ = run_in(w, prog, ("makeTower([1, 2, 3])", "makeTower([4, 5])",
                                    "makeTower([6])"), seed=2, noise=0.2)
    assert s.done, s.reason()
    assert sorted(map(sorted, s.towers["table"])) == [[1, 2, 3], [4, 5], [6]]
    holders = [t for e in events if e["event"] == "arbiter" for t, st in e["tasks"].items()
               if st["holds"]]
    assert len(set(holders)) >= 2            # more than one task took the lock in turn
    for e in events:                          # never two at once
        if e["event"] == "arbiter":
            assert sum(1 for st in e["tasks"].values() if st["holds"]) <= 1


def test_one_arm_layouts_name_the_one_table(capsys: pytest.CaptureFixture[str],
                                            tmp_path: Path) -> None:
    layout = tmp_path / "one.json"
    layout.write_text('{"table": [[1], [3, 2]]}')
    code = main(["run", ONE_ARM, "--world", "one-arm", "--layout", str(layout), "--task",
                 "makeTower([1, 2, 3])", "--quiet"])
    out = capsys.readouterr().out
    assert code == 0, out
    assert "table: [1, 2, 3]" in out
    layout.write_text('{"table1": [[1]]}')
    code = main(["run", ONE_ARM, "--world", "one-arm", "--layout", str(layout), "--task",
                 "makeTower([1])", "--quiet"])
    assert code == 2 and "unknown table `table1` (tables: table)" in capsys.readouterr().err


def test_the_bottles_world_speaks_teleor1s_bottle_collector_vocabulary() -> None:
    arena = bottles.check_arena({"robots": [{"id": "robot1", "x": 100, "y": 150}],
                                 "bottles": [[200, 150]], "drop": [350, 250, 30]})
    w = bottles.BottleWorld(arena)
    assert percepts(w) == ["gripper_open()", "see_at(bottle, 8, dead_centre)",
                           "see_at(drop, 25, left)"]
    assert percepts(w, "paper") == ["see(bottle, centre, 0.85)"]
    t1 = bottles.PROFILES["teleor1"]
    assert sorted(t1.percepts.values()) == [
        "gripper_open()", "holding()", "over_drop()", "see_at(thing, int, dir)",
        "touching(dir)", "touching_wall(dir)"]
    assert sorted(t1.actions.values()) == ["close_gripper()", "move(num)", "open_gripper()",
                                           "turn(dir, num)"]


def test_a_bottle_pushed_hard_falls_over_and_can_no_longer_be_gripped() -> None:
    arena = bottles.check_arena({"robots": [{"id": "robot1", "x": 100, "y": 150}],
                                 "bottles": [[150, 150]]})
    w = bottles.BottleWorld(arena)
    r = w.robots["robot1"]
    r.speed = 150.0
    w.run_for(1.0)
    assert w.bottles[0].fallen and any("knocked over" in n for _, n in w.notes)
    r.speed = 0.0
    r.close()
    assert r.held is None and not percepts(w, "paper")


def test_the_papers_bottle_program_collects_a_bottle(capsys: pytest.CaptureFixture[str],
                                                     tmp_path: Path) -> None:
    gif = tmp_path / "b.gif"
    code = main(["run", BOTTLE, "--world", "bottles", "--profile", "paper", "--quiet",
                 "--record", str(gif), "--fps", "2"])
    out = capsys.readouterr().out
    assert code == 0, out
    assert "result: done: every task's goal holds" in out
    assert gif.exists()


def test_the_papers_bottle_program_collects_a_bottle_in_most_seeded_arenas() -> None:
    prog = program("bottle.tr")
    done = 0
    for seed in range(1, 6):
        s, _, _ = run_in(bottles.BottleWorld(seed=seed), prog, ("collect()",), "paper",
                         seed=seed, max_time=150)
        done += s.done
    assert done >= 4


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_teleor1_bottle_collector_delivers_a_bottle_to_the_drop_zone(seed: int) -> None:
    prog = program("bottle_collector.qlg")
    w = bottles.BottleWorld(seed=seed)
    s, events, _ = run_in(w, prog, ("deliver()",), seed=seed, max_time=120)
    assert s.done, s.reason()
    last = batches(events)[-1]["facts"]
    assert "holding()" in last and "over_drop()" in last
    assert w.in_drop(*w.robots["robot1"].body.position)


def test_two_robots_percepts_and_actions_carry_the_robot_id(tmp_path: Path) -> None:
    from teleor.lang.parser import parse_text
    from teleor.runtime.evaluator import Program
    src = """
def thing ::= bottle | drop
def robot ::= robot1 | robot2
def dir ::= left | centre | dead_centre | right
tel_percept see_at(robot, thing, int, dir), holding(robot), gripper_open(robot)
tel_percept over_drop(robot), touching(robot, dir), touching_wall(robot, dir)
tel_action move(robot, num), turn(robot, dir, num), open_gripper(robot), close_gripper(robot)

tel_start spin(robot)
spin(R) {
  see_at(R, bottle, 0, _) ~> ()
  see_at(R, bottle, _, dead_centre) ~> move(R, 2)
  true ~> turn(R, left, 0.5)
}
"""
    prog = Program(parse_text(src, "two.qlg").program)
    arena = bottles.check_arena({
        "robots": [{"id": "robot1", "x": 60, "y": 150, "heading": 0},
                   {"id": "robot2", "x": 340, "y": 150, "heading": 180}],
        "bottles": [[120, 220], [280, 80]]})
    w = bottles.BottleWorld(arena, robots=2)
    facts = percepts(w)
    assert "gripper_open(robot1)" in facts and "gripper_open(robot2)" in facts
    s, events, _ = run_in(w, prog, ("spin(robot1)", "spin(robot2)"), max_time=60)
    assert s.done, s.reason()
    controls = [c for e in events if e["event"] == "round" for c in e["controls"]]
    assert any("turn(robot1, left" in c for c in controls)
    assert any("move(robot2, 2)" in c for c in controls)
    assert s.safety == []


def test_bottles_layout_files_place_everything_and_bad_ones_say_what_is_wrong(
        capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    layout = tmp_path / "arena.json"
    layout.write_text(json.dumps({"arena": [300, 200],
                                  "robots": [{"id": "robot1", "x": 50, "y": 100}],
                                  "bottles": [[150, 100]], "drop": [250, 100, 30]}))
    code = main(["run", COLLECTOR, "--world", "bottles", "--layout", str(layout),
                 "--quiet", "--max-sim-time", "120"])
    out = capsys.readouterr().out
    assert code == 0, out
    layout.write_text('{"robots": [{"id": "robot1", "x": 50, "y": 100}],\n'
                      ' "bottles": [[900, 100]]}')
    code = main(["run", COLLECTOR, "--world", "bottles", "--layout", str(layout), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and "outside the 400 x 300 arena" in err and "[bad-layout]" in err
    assert "Traceback" not in err


@pytest.mark.parametrize("text, says", [
    ('{"bottles": [[150, 100]], "bottles": [[160, 100]]}', 'duplicate key "bottles"'),
    ("[" * 50_000 + "]" * 50_000, "nested too deeply"),
    ('{"bottles": [[NaN, 100]]}', "not a JSON number"),
])
def test_a_bottles_layout_that_is_not_plain_json_is_a_diagnostic(
        capsys: pytest.CaptureFixture[str], tmp_path: Path, text: str, says: str) -> None:
    layout = tmp_path / "arena.json"
    layout.write_text(text)
    code = main(["run", COLLECTOR, "--world", "bottles", "--layout", str(layout), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2 and says in err and "[bad-layout]" in err and "Traceback" not in err
