"""The arm worlds' physics: tables, labelled blocks and planar arms in a pymunk space.

Units are centimetres and seconds; gravity is -981 cm/s^2.  A :class:`~sim2d.geometry.
Geometry` says where the tables and arms stand: the two-arm world (the default,
``sim2d.two_arm``) has ``table1``, ``shared`` and ``table2`` left to right with their tops
at y = 0 and a floor below them, ``arm1`` based on the left reaching ``table1`` and
``shared``, ``arm2`` on the right reaching ``table2`` and ``shared``; the one-arm world
(``sim2d.one_arm``) has one arm over one table.  Blocks are dynamic 6 cm cubes with mass
and friction: they stack, topple and collide.  Each arm ends in a kinematic gripper (a
palm and two fingers) that grasps with a pivot and a gear joint while closed
(``sim2d.arm``).

The world also keeps the safety record: every moment the two arms (grippers, links or held
blocks) touch, and every moment both grippers are over ``shared`` (:meth:`World._monitor`).
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import pymunk

from sim2d.arm import Arm, ArmAction
from sim2d.geometry import (BLOCK, BLOCK_CAT, DT, FLOOR_Y, GRAVITY, GRIPPER_CAT, SETTLE_STEPS,
                            SLOT, TABLE_THICK, TWO_ARM, Geometry, Table)

from sim2d.perception import BlockPerception, supports

if TYPE_CHECKING:
    from sim2d.profiles import Control

__all__ = ["ARM_NAMES", "BASE", "BLOCK", "BLOCK_CAT", "DT", "FLOOR_Y", "GRIPPER_CAT", "HOME",
           "LINK", "SLOT", "TABLES", "TABLE_NAMES", "TABLE_THICK", "Block", "Geometry",
           "LayoutError", "SafetyEvent", "Table", "World"]

# The two-arm world's geometry under its old names (sim2d.geometry.TWO_ARM).
ARM_NAMES = TWO_ARM.arms
TABLE_NAMES = tuple(TWO_ARM.tables)
TABLES = TWO_ARM.tables
HOME = TWO_ARM.home
BASE = TWO_ARM.base
LINK = TWO_ARM.link


class LayoutError(ValueError):
    """A layout that cannot be built (unknown table, repeated block, too many stacks)."""


@dataclass
class Block:
    label: int
    body: pymunk.Body
    shape: pymunk.Poly

    @property
    def x(self) -> float:
        return float(self.body.position.x)

    @property
    def y(self) -> float:
        return float(self.body.position.y)

    @property
    def top(self) -> float:
        return self.y + BLOCK / 2

    @property
    def bottom(self) -> float:
        return self.y - BLOCK / 2

    def upright(self) -> bool:
        a = self.body.angle % (math.pi / 2)
        return min(a, math.pi / 2 - a) < 0.2


@dataclass
class SafetyEvent:
    time: float
    kind: str          # "contact" or "both-over-shared"
    detail: str


@dataclass
class World:
    """A pymunk space holding the tables, blocks and arms; :meth:`step` advances it."""

    layout: dict[str, list[list[int]]]
    seed: int = 0
    miss_rate: float = 0.0      # probability that a grasp misses
    geometry: Geometry = TWO_ARM
    space: pymunk.Space = field(init=False)
    blocks: dict[int, Block] = field(init=False, default_factory=dict)
    arms: dict[str, Arm] = field(init=False, default_factory=dict)
    time: float = field(init=False, default=0.0)
    steps: int = field(init=False, default=0)
    rng: random.Random = field(init=False)
    safety_events: list[SafetyEvent] = field(init=False, default_factory=list)
    notes: list[tuple[float, str]] = field(init=False, default_factory=list)
    _in_violation: dict[str, bool] = field(init=False, default_factory=dict)
    # block -> what an arm just put it on, until the sensor has seen it land (sim2d.percepts)
    landing: dict[int, int | str] = field(init=False, default_factory=dict)
    marks: list[tuple[float, str]] = field(init=False, default_factory=list)  # disturbances

    def __post_init__(self) -> None:
        self.rng = random.Random(self.seed)
        self.space = pymunk.Space()
        self.space.gravity = (0.0, GRAVITY)
        self.space.iterations = 30
        self.space.collision_slop = 0.05
        static = self.space.static_body
        for t in self.tables.values():
            box = pymunk.Poly(static, [(t.left, -TABLE_THICK), (t.right, -TABLE_THICK),
                                       (t.right, 0.0), (t.left, 0.0)])
            box.friction = 0.9
            self.space.add(box)
        floor = pymunk.Segment(static, (-300.0, FLOOR_Y), (300.0, FLOOR_Y), 1.0)
        floor.friction = 0.9
        self.space.add(floor)
        self._build(self.layout)
        for name in self.geometry.arms:
            self.arms[name] = Arm(self, name)
        for _ in range(SETTLE_STEPS):        # let the stacks settle before time 0
            self.space.step(DT)

    # -- layout
    def _build(self, layout: dict[str, list[list[int]]]) -> None:
        seen: set[int] = set()
        for table, stacks in layout.items():
            if table not in self.tables:
                raise LayoutError(f"unknown table `{table}` (tables: {', '.join(self.tables)})")
            slots = self.tables[table].slots()
            if len(stacks) > len(slots):
                raise LayoutError(f"{table} holds at most {len(slots)} stacks, not {len(stacks)}")
            for stack, x in zip(stacks, slots):
                for level, label in enumerate(stack):
                    if not isinstance(label, int) or isinstance(label, bool) or label < 1:
                        raise LayoutError(f"block labels are positive integers, not {label!r}")
                    if label in seen:
                        raise LayoutError(f"block {label} appears twice in the layout")
                    seen.add(label)
                    self.add_block(label, x, BLOCK / 2 + level * BLOCK)

    def add_block(self, label: int, x: float, y: float) -> Block:
        mass = 0.1
        body = pymunk.Body(mass, pymunk.moment_for_box(mass, (BLOCK, BLOCK)))
        body.position = (x, y)
        shape = pymunk.Poly.create_box(body, (BLOCK - 0.02, BLOCK - 0.02), radius=0.01)
        shape.friction = 0.8
        shape.elasticity = 0.0
        shape.filter = pymunk.ShapeFilter(categories=BLOCK_CAT)
        self.space.add(body, shape)
        b = Block(label, body, shape)
        self.blocks[label] = b
        return b

    @property
    def tables(self) -> dict[str, Table]:
        return self.geometry.tables

    @property
    def kind(self) -> str:
        """The world's name: ``two-arm`` or ``one-arm``."""
        return self.geometry.name

    # -- stepping
    def step(self) -> None:
        for arm in self.arms.values():
            arm.update(DT)
        self.space.step(DT)
        self.steps += 1
        self.time = self.steps * DT
        for arm in self.arms.values():
            arm.after_step()
        self._monitor()

    def run_for(self, seconds: float) -> None:
        for _ in range(max(0, round(seconds / DT))):
            self.step()

    # -- geometry helpers
    def held_by(self, label: int) -> str | None:
        for arm in self.arms.values():
            if arm.held == label:
                return arm.name
        return None

    def highest_top(self, exclude: int | None = None) -> float:
        tops = [b.top for b in self.blocks.values() if b.label != exclude and
                self.held_by(b.label) is None and b.y > FLOOR_Y + BLOCK]
        return max(tops, default=0.0)

    def stack_top_at(self, x: float, exclude: int | None = None) -> float:
        """The top of what stands at x (a table top is 0): blocks within a block's width."""
        tops = [b.top for b in self.blocks.values() if abs(b.x - x) < BLOCK * 0.9
                and b.label != exclude and self.held_by(b.label) is None]
        return max(tops, default=0.0)

    def free_slot(self, table: str, near: float) -> float | None:
        """The free stack position of ``table`` nearest to x = near."""
        t = self.tables[table]
        free = [x for x in t.slots()
                if all(abs(b.x - x) > BLOCK or self.held_by(b.label) is not None
                       or b.y < -1.0 for b in self.blocks.values())]
        return min(free, key=lambda x: abs(x - near)) if free else None

    def table_under(self, x: float) -> str | None:
        for t in self.tables.values():
            if t.left <= x <= t.right:
                return t.name
        return None

    # -- disturbances
    def move_block(self, label: int, table: str) -> str:
        """A hand moves block ``label`` to a free place on ``table`` (what stood on it falls)."""
        if label not in self.blocks:
            return f"no block {label}"
        if table not in self.tables:
            return f"no table {table}"
        holder = self.held_by(label)
        if holder is not None:
            self.arms[holder].drop()
        x = self.free_slot(table, self.tables[table].x)
        if x is None:
            return f"{table} has no free place for block {label}"
        body = self.blocks[label].body
        body.position = (x, BLOCK / 2 + 0.05)
        body.velocity = (0.0, 0.0)
        body.angle = 0.0
        body.angular_velocity = 0.0
        self.space.reindex_shapes_for_body(body)
        return f"block {label} moved to {table}"

    def knock(self, label: int, dx: float = 1.0) -> str:
        """Push block ``label`` sideways (an impulse of 60 cm/s)."""
        if label not in self.blocks:
            return f"no block {label}"
        b = self.blocks[label].body
        b.apply_impulse_at_local_point((60.0 * b.mass * dx, 0.0))
        return f"block {label} knocked"

    # -- safety
    def _monitor(self) -> None:
        arms = list(self.arms.values())
        if len(arms) < 2:
            return
        a1, a2 = arms[0], arms[1]
        contact = a1.touches(a2)
        both = False
        if self.geometry.shared is not None:
            shared = self.tables[self.geometry.shared]
            both = a1.over(shared) and a2.over(shared)
        for kind, now, detail in (
                ("contact", contact, f"{a1.name} and {a2.name} touch"),
                ("both-over-shared", both, f"both arms are over {self.geometry.shared}")):
            if now and not self._in_violation.get(kind):
                self.safety_events.append(SafetyEvent(self.time, kind, detail))
            self._in_violation[kind] = now

    # -- what a run asks of its world (sim2d.interface)
    def still(self) -> bool:
        """No arm moves or holds a block, and every block is at rest."""
        return not any(a.held is not None or a.moving or a.swing for a in self.arms.values()) \
            and all(b.body.velocity.length < 3.0 and abs(b.body.angular_velocity) < 0.5
                    for b in self.blocks.values())

    def moving(self) -> bool:
        """Something moves: an arm, or a block (falling, pushed, carried)."""
        return any(a.moving for a in self.arms.values()) or \
            any(b.body.velocity.length >= 3.0 or abs(b.body.angular_velocity) >= 0.5
                for b in self.blocks.values())

    def on_floor(self) -> list[int]:
        """The blocks lying below the table tops (fallen to the floor)."""
        return sorted(b.label for b in self.blocks.values()
                      if b.top < -TABLE_THICK and self.held_by(b.label) is None)

    def reachable(self, label: int) -> list[str]:
        """The arms that can reach block ``label`` where it lies now (none on the floor)."""
        b = self.blocks[label]
        if b.top < -TABLE_THICK:
            return []
        return [a.name for a in self.arms.values() if a.reach[0] <= b.x <= a.reach[1]]

    def perception(self, track: bool = True) -> "BlockPerception":
        """What the world's sensors see (sim2d.percepts); ``track``: the sensor's own,
        which keeps the history its hysteresis needs."""
        return BlockPerception(self, track)

    # -- controls (decoded by a profile, sim2d.profiles)
    def _arm_action(self, c: "Control") -> ArmAction | None:
        """The arm action a control names (the profiles decode into these only)."""
        match c.kind:
            case "pickup":
                return "pickup"
            case "put":
                return "put"
            case _:
                self.note(f"{c.actor}: no durative action `{c.kind}` in this world")
                return None

    def start(self, c: "Control") -> None:
        kind = self._arm_action(c)
        if kind is not None:
            self.arms[c.actor].start(kind, c.args[0], str(c.args[1]))

    def modify(self, c: "Control") -> None:
        kind = self._arm_action(c)
        if kind is not None:
            self.arms[c.actor].modify(kind, c.args[0], str(c.args[1]))

    def stop(self, c: "Control") -> None:
        self.arms[c.actor].stop()

    def do(self, c: "Control") -> None:
        self.note(f"{c.actor}: no discrete action `{c.kind}` in this world")

    def explain(self, labels: list[int]) -> list[str]:
        """Why blocks ``labels`` (those a stuck task names) may be beyond its reach: on
        the floor, out of every arm's reach, resting on nothing; and each arm's fault."""
        sup = supports(self)
        out = []
        for b in labels:
            if b not in self.blocks:
                continue
            holder = self.held_by(b)
            if holder is not None:
                if self.arms[holder].action is None:
                    out.append(f"block {b} is held by {holder}, which has no action to go on "
                               f"with")
                continue
            if self.blocks[b].top < -TABLE_THICK:
                out.append(f"block {b} is on the floor, out of every arm's reach")
            elif not self.reachable(b):
                out.append(f"block {b} is out of every arm's reach")
            elif b not in sup:
                out.append(f"block {b} rests on nothing the sensors recognise "
                           f"(tilted or leaning)")
        for a in self.arms.values():
            if a.fault:
                out.append(f"{a.name}: {a.fault}")
        return out

    def snapshot(self) -> dict[str, object]:
        """A plain description of the world now (for traces, status views and tests)."""
        return {"time": round(self.time, 6),
                "blocks": {str(k): [round(b.x, 2), round(b.y, 2), round(b.body.angle, 3)]
                           for k, b in sorted(self.blocks.items())},
                "arms": {n: {"x": round(a.x, 2), "y": round(a.y, 2), "held": a.held,
                             "moving": a.moving} for n, a in self.arms.items()}}

    def note(self, text: str) -> None:
        self.notes.append((self.time, text))

