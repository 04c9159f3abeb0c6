"""The live status of `teleor run`: each task's status (with its place in the wait order),
call, goal, fired procedures and resources, in columns whose widths do not change during
a run, and the latest disturbance or failure."""

from __future__ import annotations

import io

from rich.console import Console

import teleor
from sim2d.interface import SimRun, parse_disturbance
from sim2d.percepts import Sensor
from sim2d.scenarios import SCENARIOS
from sim2d.status import FIRED_WIDTH, goal_text, table
from sim2d.world import World
from teleor.facts import term_of
from teleor.lang.parser import parse_query
from teleor.runtime.trace import ListSink
from tests.conftest import ROOT

PROGRAM = teleor.load(str(ROOT / "examples" / "towers_two_arm.tr"))


def demo_run(*disturbances: str) -> SimRun:
    demo = SCENARIOS["demo"]
    tasks = [(f"task{i}", term_of(parse_query(c), PROGRAM.db))  # type: ignore[arg-type]
             for i, c in enumerate(demo.tasks, start=1)]
    world = World(demo.layout)
    return SimRun(PROGRAM, tasks, world, Sensor(world), ListSink(),
                  disturbances=[parse_disturbance(d) for d in disturbances])


def render(run: SimRun, width: int = 220) -> str:
    out = io.StringIO()
    Console(file=out, width=width).print(table(run))
    return out.getvalue()


def rows(text: str) -> dict[str, list[str]]:
    return {line.split("│")[1].strip(): [c.strip() for c in line.split("│")[2:-1]]
            for line in text.splitlines() if line.startswith("│")}


def borders(text: str) -> list[int]:
    """Where the column separators are, in the table's header rule."""
    top = next(line for line in text.splitlines() if line.startswith("┏"))
    return [i for i, ch in enumerate(top) if ch in "┳┓"]


def test_each_task_shows_its_call_goal_place_and_resources() -> None:
    run = demo_run()
    run.run(1.0, until_done=False)
    r = rows(render(run))
    assert r["task1"][:4] == ["running", "makeTower(arm1, [1, 2, 3], table1)",
                              "tower([1, 2, 3], table1)",
                              "makeTower#4 > moveAcrossToLoc#3 > moveToLoc#4"]
    assert r["task2"][0] == "waiting #1" and r["task3"][0] == "waiting #2"
    assert r["task2"][2] == "tower([7, 4, 5, 6], table2)"
    assert r["task2"][5] == "arm1, shared, table1" and r["task1"][4] == "arm2, shared, table2"


def test_column_widths_stay_put_as_the_run_goes_on() -> None:
    run = demo_run("2: move 2 to table2")
    seen = []
    for t in (0.5, 3.0, 9.0, 20.0, 40.0):
        run.run(t, until_done=False)
        text = render(run)
        seen.append(borders(text))
        for line in text.splitlines():   # a long fired stack is cut, not widened
            if line.startswith("│"):
                assert len(line.split("│")[5].strip()) <= FIRED_WIDTH
    assert all(b == seen[0] for b in seen), seen


def test_the_latest_disturbance_and_failures_are_shown() -> None:
    run = demo_run("2: move 2 to table2")
    run.run(1.0, until_done=False)
    assert "latest: no disturbance or failure" in render(run)
    run.run(3.0, until_done=False)
    assert "latest: t=2.0s disturbance 2: move 2 to table2" in render(run)
    run.replay.agent.failed["task3"] = "[no-fireable-rule] no rule of f/1 can fire"
    text = render(run)
    assert "task3 FAILED [no-fireable-rule]" in text and rows(text)["task3"][0] == "failed"


def test_the_goal_is_the_first_rule_with_the_calls_arguments() -> None:
    call = term_of(parse_query("makeTower(arm2, [5], table2)"), PROGRAM.db)  # type: ignore[arg-type]
    assert goal_text(PROGRAM.ast, call) == "tower([5], table2)"
    other = term_of(parse_query("moveToLoc(arm1, 3, table1, shared, shared)"), PROGRAM.db)  # type: ignore[arg-type]
    assert goal_text(PROGRAM.ast, other) == "on(3, shared)"
    assert goal_text(PROGRAM.ast, term_of(parse_query("nothing(1)"), PROGRAM.db)) == ""  # type: ignore[arg-type]
