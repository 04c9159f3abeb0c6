"""The one palette of every picture of a run: the GIF and the ``--view`` window
(sim2d.render), the live status (sim2d.status), ``teleor plot`` and the browser view
(teleor.view).

A task's colour is its place in the order the run's tasks were started (the first task
started is :data:`TASKS` [0], and so on, round again after the last): the order of
``--task`` options, of a scenario's tasks, and of a trace's tasks as they first appear in
it, which is the order they were started.  A resource is drawn in the colour of the task
that holds it, and in :data:`FREE` while no task does; a waiting task in its own colour,
pale and hatched.  Red is kept for what went wrong (failures, safety events, rejected
percepts, disturbances), grey for idle, so no task is drawn in either.

This module is at the bottom of the house (it imports nothing of teleor): every view may
use it.
"""

from __future__ import annotations

from typing import Iterable

RGB = tuple[int, int, int]

TASKS: tuple[RGB, ...] = (
    (31, 119, 180),     # blue
    (255, 127, 14),     # orange
    (44, 160, 44),      # green
    (148, 103, 189),    # purple
    (140, 86, 75),      # brown
    (227, 119, 194),    # pink
    (188, 189, 34),     # olive
    (23, 190, 207),     # cyan
)
"""The task colours, in start order (matplotlib's tab10 without its red and its grey)."""

IDLE: RGB = (217, 217, 217)          # a task that asks for no robot action
FAILED: RGB = (244, 166, 166)        # a failed task's lane
KILLED: RGB = (120, 120, 120)        # a killed task's lane and card
FREE: RGB = (110, 110, 110)          # an arm or table nobody holds (its outline, its label)
ALERT: RGB = (214, 39, 40)           # disturbances, rejected percepts
SAFETY: RGB = (176, 0, 0)            # safety events and task failures (the marks)
FAULT: RGB = (230, 161, 0)           # world faults (a missed grasp)
PERCEPTS: RGB = (127, 127, 127)      # a percept batch's tick
INK: RGB = (40, 40, 40)              # text
PAPER: RGB = (250, 250, 247)         # the background of a frame


def task_colour(index: int) -> RGB:
    """The colour of the task started ``index``-th (0 for the first)."""
    return TASKS[index % len(TASKS)]


def task_colours(names: Iterable[str]) -> dict[str, RGB]:
    """Each task's colour, ``names`` in start order."""
    return {name: task_colour(i) for i, name in enumerate(dict.fromkeys(names))}


def hex_colour(c: RGB) -> str:
    """``#rrggbb``."""
    return "#{:02x}{:02x}{:02x}".format(*c)


def unit(c: RGB, alpha: float = 1.0) -> tuple[float, float, float, float]:
    """The colour as matplotlib takes it (red, green, blue, alpha in 0..1)."""
    return (c[0] / 255, c[1] / 255, c[2] / 255, alpha)


def as_json() -> dict[str, object]:
    """The palette for the browser view (``#rrggbb`` strings)."""
    return {"tasks": [hex_colour(c) for c in TASKS], "idle": hex_colour(IDLE),
            "failed": hex_colour(FAILED), "killed": hex_colour(KILLED),
            "free": hex_colour(FREE), "alert": hex_colour(ALERT),
            "safety": hex_colour(SAFETY), "fault": hex_colour(FAULT),
            "percepts": hex_colour(PERCEPTS), "ink": hex_colour(INK),
            "paper": hex_colour(PAPER)}
