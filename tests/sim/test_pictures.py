"""Pictures people can read: 800 px wide, each task's call and goal in the header,
disturbances marked on the frames where they happen, labels drawn over the arms."""

from __future__ import annotations

from pathlib import Path

from sim2d.interface import state_json
from teleor import palette
from sim2d.status import goal_text
from sim2d.render import frame, view_for
from sim2d.scenarios import DEMO
from sim2d.world import World
from teleor.facts import term_of
from teleor.lang.parser import parse_query
from tests.sim.helpers import program, run_in


def test_each_tasks_goal_is_its_first_guard_with_the_tasks_arguments() -> None:
    prog = program("towers_two_arm.tr")
    call = term_of(parse_query("makeTower(arm1, [1, 2, 3], table1)"), prog.db)
    assert goal_text(prog.ast, call) == "tower([1, 2, 3], table1)"  # type: ignore[arg-type]
    one = program("towers_one_arm_1.qlg")
    call = term_of(parse_query("makeTower([4, 5])"), one.db)
    assert goal_text(one.ast, call) == "tower([4, 5])"  # type: ignore[arg-type]


def test_frames_are_800_px_wide_and_mark_a_disturbance_for_a_second() -> None:
    s, _, run = run_in(World(DEMO.layout), program("towers_two_arm.tr"), DEMO.tasks,
                       disturb=("2: knock 9 left",), max_time=2.5, until_done=False)
    state = state_json(run)
    assert state["goal_texts"]["task3"] == "tower([8, 9], table1)"
    img = frame(run.world, state)
    assert img.size[0] == 800
    red = palette.ALERT                                               # teleor.palette
    assert img.getpixel((img.size[0] // 2, img.size[1] - 2)) == red     # the frame's border
    run.world.run_for(1.2)
    later = frame(run.world, state)
    assert later.getpixel((later.size[0] // 2, later.size[1] - 2)) != red


def test_a_block_label_is_drawn_over_the_gripper_that_holds_it() -> None:
    w = World({"table1": [[1]]})
    w.arms["arm1"].start("pickup", 1, "table1")
    w.run_for(3.0)
    assert w.arms["arm1"].held == 1
    v = view_for(w, 1)
    img = frame(w, None, v)
    x, y = v.px(w.blocks[1].x, w.blocks[1].y)
    box = [img.getpixel((int(x) + dx, int(y) + dy)) for dx in range(-4, 5) for dy in range(-5, 6)]
    assert (0, 0, 0) in box or any(sum(p) < 150 for p in box)          # the label's ink
    assert (255, 255, 255) in box                                     # ... on its outline


def test_writing_a_long_gif_tells_how_far_it_has_got(tmp_path: Path) -> None:
    import io

    from sim2d.render import Recorder
    s, _, run = run_in(World(DEMO.layout), program("towers_two_arm.tr"), DEMO.tasks,
                       max_time=12, until_done=False)
    rec = Recorder(fps=5)
    w = run.world
    for _ in range(60):
        w.run_for(0.2)
        rec.maybe(w, state_json(run))
    out = io.StringIO()
    rec.save(str(tmp_path / "long.gif"), progress=out)
    text = out.getvalue()
    assert "frame 25/60" in text and "frame 60/60" in text and text.endswith("\n")
