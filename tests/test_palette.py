"""One palette (teleor.palette) for every picture of a run: the GIF's frames, the live
status, `teleor plot` and the browser view give a task the same colour, its place in the
order the tasks were started."""

from __future__ import annotations

import io
import re
from pathlib import Path

from teleor import palette
from teleor.plot import draw, read_events, timeline


def test_a_task_s_colour_is_its_place_in_the_start_order() -> None:
    assert palette.task_colour(0) == palette.TASKS[0]
    assert palette.task_colour(len(palette.TASKS)) == palette.TASKS[0]
    assert palette.task_colours(["b", "a", "b", "c"]) == {
        "b": palette.TASKS[0], "a": palette.TASKS[1], "c": palette.TASKS[2]}
    # red is for failures and alerts, grey for idle: no task is drawn in either
    assert palette.ALERT not in palette.TASKS and palette.IDLE not in palette.TASKS
    assert palette.hex_colour((31, 119, 180)) == "#1f77b4"
    web = palette.as_json()
    assert web["tasks"] == [palette.hex_colour(c) for c in palette.TASKS]


def _svg_fills(svg: str) -> set[str]:
    return {m.lower() for m in re.findall(r"fill:\s*(#[0-9a-fA-F]{6})", svg)}


def test_the_gif_and_the_timeline_draw_a_task_in_the_same_colour(tmp_path: Path) -> None:
    """task2 holds arm1: the GIF draws arm1 in task2's colour (the second task started),
    and so does teleor plot's lane of arm1 (it was task1 red, task2 blue in the GIF and
    task1 blue in the plot before)."""
    from sim2d.render import frame, view_for
    from sim2d.scenarios import DEMO
    from sim2d.world import World

    w = World(DEMO.layout)
    state = {"time": 0.0, "goals": {}, "goal_texts": {},
             "calls": {"task1": "a()", "task2": "b()", "task3": "c()"},
             "tasks": {"task1": {"status": "idle", "holds": [], "need": [], "order": 0},
                       "task2": {"status": "running", "holds": ["arm1"], "need": ["arm1"],
                                 "order": 0},
                       "task3": {"status": "idle", "holds": [], "need": [], "order": 0}}}
    v = view_for(w, 3)
    img = frame(w, state, v)
    arm = w.arms["arm1"]
    x, y = v.px(arm.x, arm.y + 1)                 # the gripper's bar
    assert img.getpixel((int(x), int(y))) == palette.TASKS[1]
    arm2 = w.arms["arm2"]
    x, y = v.px(arm2.x, arm2.y + 1)
    assert img.getpixel((int(x), int(y))) == palette.FREE

    trace = "\n".join([
        '{"event": "percepts", "update": 1, "time": 0.0, "facts": [], "rejected": []}',
        '{"event": "arbiter", "update": 1, "time": 0.0, "tasks": {'
        '"task1": {"status": "idle", "holds": [], "need": [], "order": 0}, '
        '"task2": {"status": "running", "holds": ["arm1"], "need": ["arm1"], "order": 0}}, '
        '"steps": {}, "sequence": [], "failed": {}}',
        '{"event": "percepts", "update": 2, "time": 1.0, "facts": [], "rejected": []}'])
    tl = timeline(read_events(trace))
    out = tmp_path / "t.svg"
    draw(tl, str(out))
    fills = _svg_fills(out.read_text())
    assert palette.hex_colour(palette.TASKS[1]) in fills        # arm1's lane: task2
    assert palette.hex_colour(palette.TASKS[0]) in fills        # task1's legend patch


def test_the_live_status_names_each_task_in_its_colour() -> None:
    from rich.console import Console

    from sim2d.status import table
    from tests.sim.helpers import program, run_in
    from sim2d.scenarios import DEMO
    from sim2d.world import World

    _s, _e, run = run_in(World(DEMO.layout), program("towers_two_arm.tr"), DEMO.tasks,
                         max_time=0.5, until_done=False)
    out = io.StringIO()
    Console(file=out, force_terminal=True, color_system="truecolor", width=200).print(
        table(run))
    text = out.getvalue()
    for i, name in enumerate(["task1", "task2", "task3"]):
        r, g, b = palette.TASKS[i]
        assert f"38;2;{r};{g};{b}m{name}" in text.replace("1;38", "38")
