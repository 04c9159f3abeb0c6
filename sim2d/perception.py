"""What the sensors of the arm worlds see: the blocks' coherent perception.

A block is *on* what it rests on.  :class:`BlockPerception` decides that with hysteresis,
so that one batch never contradicts the next without a physical cause:

- a block that is not yet known to rest anywhere is seen to rest on a table or a block only
  when it is upright, not held, nearly still, and its bottom is within a centimetre of the
  table's top (its centre over the table) or of the block's top (overlapping it by more
  than a third of a side);
- once seen resting there, it stays there while it is upright and within 2 cm (a third of
  a side sideways overlap, a sixth once resting) of it, whether it moves or not (a push of
  the gripper, sensor noise); a block that leaves that band is falling or fallen, and is
  on nothing until it rests again;
- a block an arm lets go of over its target is on that target in the very batch where
  the arm no longer holds it (the gripper knows what it put it on); a grasped block is
  held, and on nothing, in the batch of the grasp.

So every batch shows each block held, on a block, on a table, or (only while it is
genuinely falling, or lying on the floor) on nothing.

The sensor that batches a perception for any world is ``sim2d.percepts``.  This module
reads an arm world through the :class:`ArmWorld` protocol (``sim2d.world.World`` is one),
so the world imports it, and not the other way.
"""

from __future__ import annotations

import math
import random
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Protocol

from sim2d.arm import Arm, Body
from sim2d.geometry import BLOCK, Table

STRICT_Z = 1.0          # cm: a block's bottom this near a top starts to rest on it
LOOSE_Z = 2.0           # cm: ... and keeps resting on it this near
STRICT_ANGLE = 0.2      # rad from upright
LOOSE_ANGLE = 0.35
STILL = 3.0             # cm/s


@dataclass
class BlockScene:
    """One batch's view of an arm world: what each arm holds, what each block rests on,
    and each arm's state (over its home table, moving toward a target)."""

    held: dict[str, int]                       # arm -> block
    support: dict[int, int | str]              # block -> block label or table name
    over_home: dict[str, bool]
    tracking: dict[str, bool]


class ArmWorld(Protocol):
    """What the blocks' perception reads of an arm world (``sim2d.world.World`` is one):
    its tables, blocks and arms, and what each arm just put down (``landing``, which the
    sensor's own perception clears once the block has landed)."""

    @property
    def tables(self) -> dict[str, Table]: ...
    @property
    def blocks(self) -> Mapping[int, Body]: ...
    @property
    def arms(self) -> Mapping[str, Arm]: ...
    @property
    def landing(self) -> dict[int, int | str]: ...


def _angle_off(angle: float) -> float:
    a = angle % (math.pi / 2)
    return min(a, math.pi / 2 - a)


class BlockPerception:
    """The arm worlds' perception, with the hysteresis described above."""

    def __init__(self, world: ArmWorld, track: bool = True) -> None:
        self.world = world
        self.track = track        # the sensor's own: it keeps history and sees landings end
        self.last: dict[int, int | str] = {}

    def _positions(self, rng: random.Random | None,
                   noise: float) -> dict[int, tuple[float, float]]:
        out = {}
        for label, b in self.world.blocks.items():
            x, y = b.x, b.y
            if rng is not None and noise > 0:
                x += rng.gauss(0.0, noise)
                y += rng.gauss(0.0, noise)
            out[label] = (x, y)
        return out

    def _rests(self, label: int, what: int | str, pos: dict[int, tuple[float, float]],
               held: set[int], loose: bool) -> bool:
        """Does block ``label`` rest on ``what`` (strictly, to start; loosely, to stay)?"""
        x, y = pos[label]
        bottom = y - BLOCK / 2
        dz = LOOSE_Z if loose else STRICT_Z
        if isinstance(what, str):
            t = self.world.tables.get(what)
            if t is None:
                return False
            margin = 1.0 if loose else 0.0
            return abs(bottom) < dz and t.left - margin <= x <= t.right + margin
        if what not in pos or what in held or what == label:
            return False
        ox, oy = pos[what]
        overlap = BLOCK - abs(ox - x)
        return abs(bottom - (oy + BLOCK / 2)) < dz and \
            overlap > (BLOCK / 6 if loose else BLOCK / 3)

    def _acquire(self, label: int, pos: dict[int, tuple[float, float]],
                 held: set[int]) -> int | str | None:
        for t in self.world.tables:
            if self._rests(label, t, pos, held, loose=False):
                return t
        x, _ = pos[label]
        best: int | None = None
        for other in sorted(pos, key=lambda o: abs(pos[o][0] - x)):
            if self._rests(label, other, pos, held, loose=False):
                best = other
                break
        return best

    def supports(self, rng: random.Random | None = None,
                 noise: float = 0.0) -> dict[int, int | str]:
        w = self.world
        pos = self._positions(rng, noise)
        held = {a.held for a in w.arms.values() if a.held is not None}
        out: dict[int, int | str] = {}
        for label, b in w.blocks.items():
            if label in held:
                if self.track:
                    w.landing.pop(label, None)
                continue
            off = _angle_off(b.body.angle)
            prev = w.landing.get(label, self.last.get(label))
            if prev is not None and off < LOOSE_ANGLE and \
                    self._rests(label, prev, pos, held, loose=True):
                out[label] = prev
                if self.track and label in w.landing and b.body.velocity.length < STILL:
                    del w.landing[label]          # landed
                continue
            if self.track:
                w.landing.pop(label, None)
            if off < STRICT_ANGLE and b.body.velocity.length < STILL:
                what = self._acquire(label, pos, held)
                if what is not None:
                    out[label] = what
        if self.track:
            self.last = out
        return out

    def scene(self, rng: random.Random | None = None, noise: float = 0.0) -> BlockScene:
        w = self.world
        held = {a.name: a.held for a in w.arms.values() if a.held is not None}
        support = self.supports(rng, noise)
        return BlockScene(
            held=held, support=support,
            over_home={a.name: a.over(w.tables[a.home]) for a in w.arms.values()},
            tracking={a.name: a.action is not None and a.fault is None and a.moving
                      for a in w.arms.values()})


def supports(world: ArmWorld, rng: random.Random | None = None,
             noise: float = 0.0) -> dict[int, int | str]:
    """What each resting block stands on now (a block label or a table name), seen afresh
    (no history: the strict test) but for blocks an arm has just put down."""
    return BlockPerception(world, track=False).supports(rng, noise)


