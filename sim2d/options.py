"""The options of ``teleor run`` (kept free of heavy imports: every ``teleor`` command
builds its argument parser)."""

from __future__ import annotations

import argparse

from teleor.validate import positive, seconds
from teleor.view.options import add_web_arguments

PROFILES = ("paper", "teleor1")
WORLDS = ("two-arm", "one-arm", "bottles")
SCENARIO_NAMES = ("demo", "paper")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", metavar="PROGRAM")
    p.add_argument("--world", choices=WORLDS, default="two-arm",
                   help="two-arm: two arms, three tables (default); one-arm: one arm, one "
                        "table; bottles: a mobile robot collecting bottles (docs/sim.md)")
    p.add_argument("--profile", choices=PROFILES, default=None,
                   help="the percepts and actions of the world: the paper's or TeleoR "
                        "1.0's (default: paper in the two-arm world, teleor1 elsewhere)")
    p.add_argument("--robots", type=int, default=1, choices=(1, 2),
                   help="bottles world: one robot, or two whose percepts and actions carry "
                        "a robot id")
    p.add_argument("--layout", metavar="FILE.json",
                   help='the blocks: {"table1": [[3, 2]], "shared": [], "table2": [[1]]}, '
                        'each stack bottom to top; one-arm: {"table": [[1], [3, 2]]}; '
                        "bottles: the robot, bottles, drop zone and walls (docs/sim.md)")
    p.add_argument("--scenario", choices=SCENARIO_NAMES, default="demo",
                   help="a named layout with its tasks, used for what --layout and --task "
                        "do not give (default: demo)")
    p.add_argument("--task", action="append", default=[], metavar="[NAME=]CALL",
                   help='a task, e.g. "makeTower(arm1, [1, 2, 3], table1)"; repeat for more')
    p.add_argument("--until-done", action="store_true",
                   help="(the default now) stop once every task's goal holds and the world "
                        "is still")
    p.add_argument("--keep-running", action="store_true",
                   help="do not stop when every goal holds: run to --max-sim-time")
    p.add_argument("--stuck-after", type=float, default=30.0, metavar="S",
                   help="stop as stuck when for S simulated seconds no task's fired rules, "
                        "no action and nothing in the world changed (default 30; 0: never)")
    p.add_argument("--max-sim-time", type=seconds, default=600.0, metavar="S",
                   help="stop after S simulated seconds (default 600)")
    p.add_argument("--seed", type=int, default=0, help="seed for noise, misses and dropout")
    p.add_argument("--rate", type=positive, default=10.0, help="percept batches per second")
    p.add_argument("--noise", type=seconds, default=0.0, metavar="CM",
                   help="Gaussian noise on perceived positions (standard deviation, cm)")
    p.add_argument("--latency", type=seconds, default=0.0, metavar="S",
                   help="percept batches arrive S seconds late")
    p.add_argument("--dropout", type=float, default=0.0, metavar="P",
                   help="each percept fact is lost with probability P")
    p.add_argument("--miss-rate", type=float, default=0.0, metavar="P",
                   help="each grasp misses with probability P")
    p.add_argument("--disturb", action="append", default=[], metavar='"T: move B to TABLE"',
                   help='a disturbance at simulated time T: "T: move B to TABLE" or '
                        '"T: knock B [left|right]"; repeatable')
    p.add_argument("--record", metavar="OUT.gif", help="write an animated GIF")
    p.add_argument("--fps", type=positive, default=5.0,
                   help="GIF frames per simulated second (played at twice real time)")
    p.add_argument("--trace", metavar="OUT.jsonl", help="write the JSONL trace")
    p.add_argument("--view", action="store_true", help="watch in a window (needs pygame)")
    add_web_arguments(p)
    p.add_argument("--web-wait", action="store_true",
                   help="with --web: start the world once a page has opened the view")
    p.add_argument("--web-linger", type=seconds, metavar="S",
                   help="with --web: serve the page S seconds after the run ends (default: "
                        "until Ctrl-C)")
    p.add_argument("--speed", type=positive, metavar="X",
                   help="run the world at X times real time (default: as fast as it goes; "
                        "real time with --view or --web)")
    p.add_argument("--quiet", action="store_true", help="no live status, only the summary")
    p.add_argument("--debug", action="store_true",
                   help="assert the arbiter's MutualExclusion, NoHoldAndWait and WaitOrderOK, and "
                        "that no robot action with a resource argument runs for a task that "
                        "does not hold that resource, after every round (a violation stops "
                        "the run with exit status 3)")

