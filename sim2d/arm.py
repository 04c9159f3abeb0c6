"""One planar arm: a kinematic gripper moved over simulated time, and its durative actions.

The gripper is a palm with two fingers.  It moves in straight segments: up to the cruise
height (clear of every stack), across, and down; each physics step sets its velocity toward
the next waypoint, so blocks it meets on the way are pushed, not passed through.  A grasp
is a pivot and a gear joint between gripper and block, made when the palm rests on the
block's top; a release removes them.  The two links are drawn (and checked for contact) by
inverse kinematics from the arm's base to the wrist.

Actions (started, stopped and modified by the agent's controls):

- ``pickup(Block)``: go over the block, down, grasp, and lift to the cruise height.  A grasp
  can miss (the world's ``miss_rate``, or a block that is not where the palm came down); the
  arm then backs off and tries again while the action runs.
- ``put(Loc, Table)``: carry the held block over ``Loc`` (a block, or a free place on a
  table), lower it until it almost touches, release, and lift clear.  After a release over
  ``shared`` the arm swings back over its home side, as the paper assumes; that swing
  finishes even when the action is stopped.  A stopped arm that is out past its home table
  (over ``shared`` or on the way) also swings back: no arm parks where the other may need
  to reach.

A target out of the arm's reach, or a table with no free place, is a *fault*: the arm holds
still and the world notes why.
"""

from __future__ import annotations

import math
import random
from collections.abc import Mapping
from typing import Literal, Protocol, assert_never

import pymunk

from sim2d.geometry import BLOCK, GRIPPER_CAT, Geometry, Table

HALF_W = 5.0            # gripper half width (finger outer edge)
FINGER = 4.0            # finger length below the palm
SPEED = (60.0, 40.0)    # cm/s, horizontal and vertical
SWING = (250.0, 150.0)   # the swing back from shared
EPS = 0.15
CLEARANCE = 10.0        # cruise height above the highest block top


class Body(Protocol):
    """A block as the arm sees it: where it is, and the pymunk body and shape it grasps."""

    @property
    def label(self) -> int: ...
    @property
    def body(self) -> pymunk.Body: ...
    @property
    def shape(self) -> pymunk.Poly: ...
    @property
    def x(self) -> float: ...
    @property
    def y(self) -> float: ...
    @property
    def top(self) -> float: ...


class Workspace(Protocol):
    """What an arm needs of the world it stands in (``sim2d.world.World`` is one): the
    layout, the pymunk space, the blocks, and the questions it asks about them.  The arm
    never imports the world: the world makes its arms and hands itself to them."""

    @property
    def geometry(self) -> Geometry: ...
    @property
    def space(self) -> pymunk.Space: ...
    @property
    def tables(self) -> dict[str, Table]: ...
    @property
    def blocks(self) -> Mapping[int, Body]: ...
    @property
    def rng(self) -> random.Random: ...
    @property
    def miss_rate(self) -> float: ...
    @property
    def landing(self) -> dict[int, int | str]: ...

    def held_by(self, label: int) -> str | None: ...
    def highest_top(self, exclude: int | None = None) -> float: ...
    def stack_top_at(self, x: float, exclude: int | None = None) -> float: ...
    def free_slot(self, table: str, near: float) -> float | None: ...
    def note(self, text: str) -> None: ...


# The arm's durative actions (a profile decodes a program's actions into these).
ArmAction = Literal["pickup", "put"]


class Arm:
    def __init__(self, world: Workspace, name: str) -> None:
        self.world = world
        self.name = name
        geo = world.geometry
        self.index = geo.arms.index(name) + 1
        self.home = geo.home[name]
        home = geo.tables[self.home]
        self.reach = geo.reach(name)
        # the home table's edge toward the shared table (no swing back without one)
        self.shared = geo.shared
        self.exit_x: float | None = None
        if geo.shared is not None:
            self.exit_x = home.right if home.x < geo.tables[geo.shared].x else home.left
        self.body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        self.body.position = (home.x, 40.0)
        flt = pymunk.ShapeFilter(group=self.index, categories=GRIPPER_CAT)
        self.shapes = [
            pymunk.Poly(self.body, [(-HALF_W, 0), (HALF_W, 0), (HALF_W, 2), (-HALF_W, 2)]),
            pymunk.Poly(self.body, [(-HALF_W, -FINGER), (-HALF_W + 1, -FINGER),
                                    (-HALF_W + 1, 0), (-HALF_W, 0)]),
            pymunk.Poly(self.body, [(HALF_W - 1, -FINGER), (HALF_W, -FINGER),
                                    (HALF_W, 0), (HALF_W - 1, 0)]),
        ]
        for s in self.shapes:
            s.filter = flt
            s.friction = 0.5
        world.space.add(self.body, *self.shapes)
        self.held: int | None = None
        self.joints: list[pymunk.Constraint] = []
        self.released: int | None = None      # a block just let go, until the fingers clear it
        self.action: tuple[ArmAction, object, str] | None = None  # (kind, target, table)
        self.phase = ""
        self.backoff_to: float | None = None
        self.slot: float | None = None
        self.swing = False
        self.fault: str | None = None
        self.moving = False

    # -- geometry
    @property
    def x(self) -> float:
        return float(self.body.position.x)

    @property
    def y(self) -> float:
        return float(self.body.position.y)

    def over(self, table: Table) -> bool:
        return self.x + HALF_W > table.left and self.x - HALF_W < table.right

    def links(self) -> list[tuple[tuple[float, float], tuple[float, float]]]:
        """The two links, base to elbow to wrist (elbow up)."""
        bx, by = self.world.geometry.base[self.name]
        wx, wy = self.x, self.y + 2.0
        l1, l2 = self.world.geometry.link
        dx, dy = wx - bx, wy - by
        d = max(1e-6, math.hypot(dx, dy))
        if d >= l1 + l2:
            ex, ey = bx + dx / d * l1, by + dy / d * l1
        else:
            a = (l1 * l1 - l2 * l2 + d * d) / (2 * d)
            h = math.sqrt(max(0.0, l1 * l1 - a * a))
            mx, my = bx + dx * a / d, by + dy * a / d
            # the elbow on the upper side of the base-wrist line
            ex1, ey1 = mx - h * dy / d, my + h * dx / d
            ex2, ey2 = mx + h * dy / d, my - h * dx / d
            ex, ey = (ex1, ey1) if ey1 >= ey2 else (ex2, ey2)
        return [((bx, by), (ex, ey)), ((ex, ey), (wx, wy))]

    def touches(self, other: "Arm") -> bool:
        mine = self.shapes + self._held_shapes()
        theirs = other.shapes + other._held_shapes()
        for a in mine:
            for b in theirs:
                if a.bb.intersects(b.bb) and a.shapes_collide(b).points:
                    return True
        return any(_segments_cross(p, q) for p in self.links() for q in other.links())

    def _held_shapes(self) -> list[pymunk.Shape]:
        return [] if self.held is None else [self.world.blocks[self.held].shape]

    def cruise(self) -> float:
        return max(14.0, self.world.highest_top(exclude=self.held) + CLEARANCE)

    # -- controls
    def start(self, kind: ArmAction, target: object, table: str) -> None:
        self.action = (kind, target, table)
        self.phase = ""
        self.slot = None
        self.fault = None
        self.backoff_to = None

    def modify(self, kind: ArmAction, target: object, table: str) -> None:
        if self.action is None or self.action[1] != target:
            self.slot = None
        self.action = (kind, target, table)
        self.fault = None

    def beyond_home(self) -> bool:
        """Is the gripper out past its home table's near edge (toward or over shared)?"""
        if self.exit_x is None:
            return False
        home = self.world.tables[self.home]
        return self.x > self.exit_x + EPS if home.x < self.exit_x else self.x < self.exit_x - EPS

    def stop(self) -> None:
        self.action = None
        if self.beyond_home():
            self.swing = True

    def drop(self) -> None:
        """Let go of the held block where it is (a disturbance, or a fault)."""
        if self.held is not None:
            self._release()

    # -- per physics step
    def update(self, dt: float) -> None:
        vx = vy = 0.0
        target = self._target()
        if target is not None:
            tx, ty, (sx, sy) = target
            vx = max(-sx, min(sx, (tx - self.x) / dt))
            vy = max(-sy, min(sy, (ty - self.y) / dt))
        self.body.velocity = (vx, vy)
        self.moving = abs(vx) + abs(vy) > 1e-6

    def after_step(self) -> None:
        if self.released is not None:
            b = self.world.blocks[self.released]
            if self.y - FINGER > b.top + 0.5 or abs(self.x - b.x) > BLOCK + HALF_W:
                b.shape.filter = pymunk.ShapeFilter(categories=b.shape.filter.categories)
                self.released = None

    def _target(self) -> tuple[float, float, tuple[float, float]] | None:
        if self.swing and self.exit_x is not None:
            if not self.beyond_home():
                self.swing = False
            else:
                c = self.cruise()
                if self.y < c - 0.5 and not self._clear_below():
                    return (self.x, c, SWING)       # up clear of the stacks first
                return (self.exit_x, max(self.y, c), SWING)
        if self.action is None or self.fault is not None:
            return None
        kind, target, table = self.action
        match kind:
            case "pickup":
                assert isinstance(target, int)
                return self._pickup(target)
            case "put":
                return self._put(target, table)
            case _:
                assert_never(kind)

    def _clear_below(self) -> bool:
        """Nothing stands between the gripper and its swing exit that the fingers could hit."""
        assert self.exit_x is not None
        lo, hi = sorted((self.x, self.exit_x))
        return all(b.top < self.y - FINGER - 1.0 for b in self.world.blocks.values()
                   if lo - HALF_W - BLOCK < b.x < hi + HALF_W + BLOCK
                   and self.world.held_by(b.label) != self.name)

    def _path(self, x: float, y: float) -> tuple[float, float, tuple[float, float]] | None:
        """The next waypoint toward (x, y): up to cruise, across, down.  None when there."""
        if abs(self.x - x) > 0.3:
            c = self.cruise()
            if self.y < c - 0.5 and abs(self.x - x) > 0.3:
                return (self.x, c, SPEED)
            return (x, c, SPEED)
        if abs(self.y - y) > EPS:
            return (x, y, SPEED)
        return None

    def _reachable(self, x: float) -> bool:
        return self.reach[0] <= x <= self.reach[1]

    def _fault(self, why: str) -> None:
        self.fault = why
        self.world.note(f"{self.name}: {why}")

    def _pickup(self, label: int) -> tuple[float, float, tuple[float, float]] | None:
        if self.held == label:
            return (self.x, self.cruise(), SPEED)
        if self.held is not None:
            self._fault(f"cannot pick up block {label}: holding block {self.held}")
            return None
        if label not in self.world.blocks:
            self._fault(f"there is no block {label}")
            return None
        b = self.world.blocks[label]
        if not self._reachable(b.x):
            self._fault(f"block {label} is out of reach")
            return None
        if self.backoff_to is not None:
            if self.y < self.backoff_to - EPS:
                return (self.x, self.backoff_to, SPEED)
            self.backoff_to = None
        top = self.world.stack_top_at(b.x)
        step = self._path(b.x, top)
        if step is not None:
            return step
        self._grasp(label)
        return (self.x, self.y, SPEED)

    def _grasp(self, label: int) -> None:
        w = self.world
        under = [b for b in w.blocks.values() if abs(b.x - self.x) < 1.5
                 and abs(b.top - self.y) < 0.8 and w.held_by(b.label) is None]
        if not under or under[0].label != label or w.rng.random() < w.miss_rate:
            w.note(f"{self.name}: missed its grasp of block {label}")
            self.backoff_to = self.y + 3.0
            return
        b = under[0]
        self.joints = [pymunk.PivotJoint(self.body, b.body, (self.x, self.y - BLOCK / 2)),
                       pymunk.GearJoint(self.body, b.body, -b.body.angle, 1.0)]
        for j in self.joints:
            j.collide_bodies = False
        w.space.add(*self.joints)
        b.shape.filter = pymunk.ShapeFilter(group=self.index, categories=b.shape.filter.categories)
        self.held = label

    def _release(self, onto: int | str | None = None) -> None:
        assert self.held is not None
        if onto is not None:
            self.world.landing[self.held] = onto
        self.world.space.remove(*self.joints)
        self.joints = []
        self.released = self.held
        self.held = None

    def _put(self, loc: object, table: str) -> tuple[float, float, tuple[float, float]] | None:
        w = self.world
        if self.held is None:
            if self.phase == "released":
                return (self.x, self.release_y + 3.0, SPEED)
            return None                      # nothing to put down: hold still
        if isinstance(loc, int):
            if loc not in w.blocks:
                self._fault(f"there is no block {loc}")
                return None
            x = w.blocks[loc].x
            top = w.stack_top_at(x, exclude=self.held)
        else:
            assert isinstance(loc, str)
            if loc not in w.tables:
                self._fault(f"there is no table {loc}")
                return None
            if self.slot is None or w.stack_top_at(self.slot, exclude=self.held) > 0.5:
                self.slot = w.free_slot(loc, self.x)
            if self.slot is None:
                self._fault(f"{loc} has no free place")
                return None
            x, top = self.slot, 0.0
        if not self._reachable(x):
            self._fault(f"{loc} is out of reach")
            return None
        y = top + BLOCK + 0.3
        step = self._path(x, y)
        if step is not None:
            return step
        self._release(loc if isinstance(loc, int) else str(loc))
        self.phase = "released"
        self.release_y = self.y
        if self.shared is not None and (table == self.shared
                                        or self.over(w.tables[self.shared])):
            self.swing = True
        return (self.x, self.y, SPEED)

    release_y = 0.0


def _segments_cross(p: tuple[tuple[float, float], tuple[float, float]],
                    q: tuple[tuple[float, float], tuple[float, float]]) -> bool:
    def orient(a: tuple[float, float], b: tuple[float, float], c: tuple[float, float]) -> float:
        return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
    (a, b), (c, e) = p, q
    d1, d2 = orient(c, e, a), orient(c, e, b)
    d3, d4 = orient(a, b, c), orient(a, b, e)
    return (d1 * d2 < 0) and (d3 * d4 < 0)
