"""The one-arm world: one arm over one table of 16 stack places, and up to 16 blocks.

The vocabulary is that of TeleoR 1.0's one-arm tower programs: percepts ``holding(block)``,
``on_table(block)`` and ``on(block, block)``; actions ``pickup(block)``,
``put_on_block(block)`` and ``put_on_table()``.  No action names the arm, so programs
for it have no resource parameters: their ``tel_atomic`` procedures take the one
agent-wide lock.  Layouts name the one table: ``{"table": [[1], [3, 2]]}`` (each stack
bottom to top).  The physics is the two-arm world's (``sim2d.world``).
"""

from __future__ import annotations

from teleor.logic.terms import Struct, term_text

from sim2d.geometry import ONE_ARM
from sim2d.perception import BlockScene
from sim2d.profiles import Control, Profile, fact, plain
from sim2d.world import World

GEOMETRY = ONE_ARM
ARM = "arm"
TABLE = "table"
MAX_BLOCKS = 16


def make_world(layout: dict[str, list[list[int]]], seed: int = 0,
               miss_rate: float = 0.0) -> World:
    return World(layout, seed=seed, miss_rate=miss_rate, geometry=GEOMETRY)


def _facts(world: World, s: BlockScene) -> list[Struct]:
    out = [fact("holding", b) for b in s.held.values()]
    for b, what in s.support.items():
        out.append(fact("on_table", b) if isinstance(what, str) else fact("on", b, what))
    return out


def _decode(world: World, a: Struct) -> Control | str:
    match a.name:
        case "pickup":
            return Control(ARM, "pickup", (plain(a.args[0]), TABLE))
        case "put_on_block":
            return Control(ARM, "put", (plain(a.args[0]), TABLE))
        case "put_on_table":
            return Control(ARM, "put", (TABLE, TABLE))
        case _:
            return f"`{term_text(a)}`: no such action in the one-arm world"


TELEOR1 = Profile(
    "one-arm", "teleor1",
    {("holding", 1): "holding(block)", ("on_table", 1): "on_table(block)",
     ("on", 2): "on(block, block)"},
    {("pickup", 1): "pickup(block)", ("put_on_block", 1): "put_on_block(block)",
     ("put_on_table", 0): "put_on_table()"},
    _facts, _decode,
    "TeleoR 1.0's one-arm world: holding/on_table/on, pickup/put_on_block/put_on_table")

PROFILES = {"teleor1": TELEOR1}
DEFAULT_PROFILE = "teleor1"

DEMO_LAYOUT = {"table": [[1], [3, 2], [6, 5, 4]]}
DEMO_TASKS = ("makeTower([1, 2, 3])", "makeTower([4, 5])", "makeTower([6])")
