"""The two-arm world: three tables (``table1``, ``shared``, ``table2``) and two arms, and
its two vocabularies.

``paper`` (the multi-tasking paper's program): percepts ``on(block, loc)`` (``loc`` a
block or a table) and ``holding(arm, block)``; actions ``pickup(arm, block, table)`` and
``putdown(arm, loc, table)``.

``teleor1`` (the authors' TeleoR 1.0 two-arm world): percepts ``holding(arm, block)``,
``on(block, block)``, ``on_table(block, table)``, ``over_home(arm)`` (the gripper is over
its home table) and ``tracking(arm)`` (the arm is moving toward the target of its current
action); actions ``pickup(arm, block, table)``, ``put_on_table(arm, table)`` and
``put_on_block(arm, block, table)``.
"""

from __future__ import annotations

from typing import Callable

from teleor.logic.terms import Struct, term_text

from sim2d.geometry import TWO_ARM
from sim2d.perception import BlockScene
from sim2d.profiles import Control, Profile, fact, plain
from sim2d.world import World

GEOMETRY = TWO_ARM


def make_world(layout: dict[str, list[list[int]]], seed: int = 0,
               miss_rate: float = 0.0) -> World:
    return World(layout, seed=seed, miss_rate=miss_rate, geometry=GEOMETRY)


def _arm(world: World, a: Struct) -> str | None:
    arm = plain(a.args[0])
    return arm if isinstance(arm, str) and arm in world.arms else None


def _paper_facts(world: World, s: BlockScene) -> list[Struct]:
    out = [fact("holding", arm, b) for arm, b in s.held.items()]
    out += [fact("on", b, what) for b, what in s.support.items()]
    return out


def _decoder(puts: dict[str, tuple[int, int]]) -> Callable[[World, Struct], Control | str]:
    """A profile's decode: ``pickup(Arm, Block, Table)``, and its put actions, each
    with the positions of its target (a block or a table) and its table argument."""
    def decode(world: World, a: Struct) -> Control | str:
        arm = _arm(world, a)
        if arm is None:
            return f"`{term_text(a)}`: there is no arm {term_text(a.args[0])}"
        args = [plain(x) for x in a.args]
        match a.name:
            case "pickup":
                return Control(arm, "pickup", (args[1], args[2]))
            case name if name in puts:
                loc, table = puts[name]
                return Control(arm, "put", (args[loc], args[table]))
            case _:
                return f"`{term_text(a)}`: no such action in the two-arm world"
    return decode


# putdown(Arm, Loc, Table)
_paper_decode = _decoder({"putdown": (1, 2)})


def _teleor1_facts(world: World, s: BlockScene) -> list[Struct]:
    out = [fact("holding", arm, b) for arm, b in s.held.items()]
    for b, what in s.support.items():
        out.append(fact("on_table" if isinstance(what, str) else "on", b, what))
    out += [fact("over_home", arm) for arm, yes in s.over_home.items() if yes]
    out += [fact("tracking", arm) for arm, yes in s.tracking.items() if yes]
    return out


# put_on_table(Arm, Table), put_on_block(Arm, Block, Table)
_teleor1_decode = _decoder({"put_on_table": (1, 1), "put_on_block": (1, 2)})


PAPER = Profile(
    "two-arm", "paper",
    {("on", 2): "on(block, loc)", ("holding", 2): "holding(arm, block)"},
    {("pickup", 3): "pickup(arm, block, table)", ("putdown", 3): "putdown(arm, loc, table)"},
    _paper_facts, _paper_decode,
    "the paper's section 4 vocabulary: on/holding, pickup/putdown")

TELEOR1 = Profile(
    "two-arm", "teleor1",
    {("holding", 2): "holding(arm, block)", ("on", 2): "on(block, block)",
     ("on_table", 2): "on_table(block, table)", ("over_home", 1): "over_home(arm)",
     ("tracking", 1): "tracking(arm)"},
    {("pickup", 3): "pickup(arm, block, table)", ("put_on_table", 2): "put_on_table(arm, table)",
     ("put_on_block", 3): "put_on_block(arm, block, table)"},
    _teleor1_facts, _teleor1_decode,
    "TeleoR 1.0's two-arm world: holding/on/on_table/over_home/tracking, "
    "pickup/put_on_table/put_on_block")

PROFILES = {"paper": PAPER, "teleor1": TELEOR1}
DEFAULT_PROFILE = "paper"
