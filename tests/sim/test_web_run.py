"""sim2d/web.py: `teleor run --web`'s side of the browser view: the page's controls done on
the run's own thread, with --task's refusals; a killed task no longer holds the run open;
pacing to --speed; frames only while a page watches."""

from __future__ import annotations

import time

import pytest

from sim2d.scenarios import DEMO
from sim2d.web import Pacer, SimController, WebRun
from sim2d.world import World
from teleor.view.controls import Refused, Request
from teleor.view.hub import Hub
from tests.sim.helpers import program, run_in


def _web() -> tuple[WebRun, SimController, Hub]:
    _s, _e, run = run_in(World(DEMO.layout), program("towers_two_arm.tr"), DEMO.tasks,
                         max_time=1.0, until_done=False)
    controller = SimController()
    hub = Hub("live", {"title": "t"}, controller)
    return WebRun(run, hub, speed=100.0, controller=controller), controller, hub


def _ask(web: WebRun, c: SimController, r: Request) -> str:
    f = c.submit(r)
    web.service()
    return f.result(timeout=1)


def test_the_page_s_controls_are_done_between_two_steps_with_task_s_refusals() -> None:
    web, c, _hub = _web()
    run = web.run
    assert _ask(web, c, Request(1, "kill", "task2")).startswith("killed task2 at t = ")
    assert run.live_tasks() == ["task1", "task3"] and "task2" in run.killed
    assert "task2" not in run.goals()
    said = _ask(web, c, Request(2, "start", "t4=makeTower(arm2, [7, 4], table2)"))
    assert said.startswith("started t4: makeTower(arm2, [7, 4], table2)")
    assert run.live_tasks()[-1] == "t4"
    for req, why in [(Request(3, "start", "makeTower(arm1,"), "unclosed"),
                     (Request(4, "start", "t4=makeTower(arm1, [1], table1)"), "two tasks are named"),
                     (Request(5, "start", "makeTower(arm9, [1], table1)"), "arm9"),
                     (Request(6, "kill", "nobody"), "no task named nobody"),
                     (Request(7, "message", "hello(", "web"), "not a term"),
                     (Request(8, "message", "hello(X)", "web"), "variables"),
                     (Request(9, "resume"), "not paused")]:
        with pytest.raises(Refused, match=why):
            _ask(web, c, req)
    assert _ask(web, c, Request(10, "message", "hello(world)", "bob@lab")).startswith(
        "delivered hello(world) from bob@lab")
    assert _ask(web, c, Request(11, "pause")).startswith("the world is paused")
    assert web.paused
    assert _ask(web, c, Request(12, "resume")).startswith("the world resumed")


def test_a_run_whose_every_task_is_killed_stops() -> None:
    web, c, _hub = _web()
    for name in ("task1", "task2", "task3"):
        _ask(web, c, Request(None, "kill", name))
    s = web.run.run(30.0)
    assert s.outcome == "stopped" and not s.done and set(s.killed) == {"task1", "task2", "task3"}
    assert "every task was killed" in s.reason()


def test_frames_only_while_a_page_watches() -> None:
    web, _c, hub = _web()
    web.frame()
    assert hub.frame() is None
    hub.clients = 1
    web.frame()
    f = hub.frame()
    assert f is not None and f.png.startswith(b"\x89PNG") and f.width == 800


def test_the_pacer_keeps_to_its_speed() -> None:
    p = Pacer(4.0)
    t0 = time.perf_counter()
    for i in range(9):
        p.pace(i * 0.1)            # 0.8 simulated seconds at 4x: 0.2 s
    assert 0.18 <= time.perf_counter() - t0 < 0.6
