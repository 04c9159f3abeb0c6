"""The bottles world: a walled arena seen from above, wheeled robots with a gripper and a
forward camera, bottles, and a drop zone (pymunk, no gravity: the floor's friction is a
damping of every body's motion).

Units are centimetres, seconds and radians.  A robot is a 30 x 24 cm box driven by two
controls at once: a forward speed and a turn rate.  Its gripper, at the front, closes on a
standing bottle between its jaws (a funnel up to 16 cm ahead of the front, 5 cm either
side of the centre line at the front, 14 cm at the tips); the grasp can miss (``miss_rate``, or a bottle not between the jaws), and a
bottle held is carried with a pivot and a gear joint.  Bottles are discs that the robots
push; a bottle hit hard (faster than 60 cm/s) falls over, and a fallen bottle can no longer
be gripped or recognised by the camera (its outline is not a bottle's).  The camera sees
60 degrees either side of the robot's heading, up to 400 cm.

Vocabularies (``PROFILES``; with two robots, ``PROFILES2``, every percept and action
carries the robot's id first):

``teleor1`` (TeleoR 1.0's bottle collectors): percepts ``see_at(thing, int, dir)`` with
``thing ::= bottle | drop``, the distance in camera units (10 cm each, from the front of
the robot) and ``dir ::= left | centre | dead_centre | right`` (dead centre within 3
degrees, centre within 10); ``holding()``, ``gripper_open()``, ``over_drop()`` (the robot's
centre is in the drop zone), ``touching(dir)`` (a bumper touches a bottle or another
robot) and ``touching_wall(dir)`` with ``dir ::= left | centre | right``; actions
``move(num)`` (forward at num camera units a second), ``turn(dir, num)`` (num radians a
second), ``open_gripper()``, ``close_gripper()``.

``paper`` (section 1 of the multi-tasking paper, ``examples/bottle.tr``): percepts
``see(bottle, dir, num)`` (``dir ::= left | centre | right``, the distance in metres) and
``holding(bottle)``; actions ``move(num)`` (metres a second), ``turn(dir, num)``,
``grab()``, ``release()``.

Layout files (JSON) place everything; without one, :func:`default_arena` builds a seeded
arena::

    {"arena": [400, 300],
     "robots": [{"id": "robot1", "x": 60, "y": 60, "heading": 0}],
     "bottles": [[300, 200], [250, 80]],
     "drop": [350, 250, 30],
     "walls": [[200, 0, 200, 120]]}

(``walls`` are extra wall segments inside the arena, x1 y1 x2 y2.)
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass, field
from typing import Any, Callable, Literal, assert_never

import pymunk

from teleor.logic.terms import Struct, term_text

from sim2d.geometry import DT
from sim2d.layouts import layout_error, read_layout, span_of
from sim2d.profiles import Control, Profile, Value, fact, plain

# The robots' actions (a profile decodes a program's actions into these).
RobotAction = Literal["move", "turn", "close", "open"]

ROBOT_L, ROBOT_W = 30.0, 24.0
BOTTLE_R = 4.0
JAW_DEPTH, JAW_HALF = 16.0, 5.0
JAW_SPLAY = 0.55             # the jaws open outward: a funnel that centres a bottle
FLOOR_FRICTION = 500.0       # cm/s^2: how fast the floor stops a sliding bottle
FOV = math.radians(60.0)
RANGE = 400.0
UNIT = 10.0                  # cm per camera unit
TOPPLE_SPEED = 60.0
BUMP = 2.5                   # cm: how near a bumper point counts as touching
WALL_CAT, ROBOT_CAT, BOTTLE_CAT = 0b100, 0b1000, 0b10000


class LayoutError(ValueError):
    """A bottles layout that cannot be built."""


@dataclass
class RobotPlace:
    id: str
    x: float
    y: float
    heading: float = 0.0      # degrees


@dataclass
class Arena:
    size: tuple[float, float] = (400.0, 300.0)
    robots: list[RobotPlace] = field(default_factory=list)
    bottles: list[tuple[float, float]] = field(default_factory=list)
    drop: tuple[float, float, float] = (350.0, 250.0, 30.0)
    walls: list[tuple[float, float, float, float]] = field(default_factory=list)


def default_arena(seed: int = 0, robots: int = 1, bottles: int = 3) -> Arena:
    """A 400 x 300 cm arena with the drop zone in a corner and bottles placed at random
    (seeded), clear of the robots, the drop zone and each other."""
    rng = random.Random(seed * 31 + 7)
    places = [RobotPlace("robot1", 60.0, 60.0, 0.0)]
    if robots == 2:
        places.append(RobotPlace("robot2", 340.0, 60.0, 180.0))
    arena = Arena(robots=places, drop=(350.0, 250.0, 30.0))
    while len(arena.bottles) < bottles:
        x, y = rng.uniform(40.0, 360.0), rng.uniform(40.0, 260.0)
        if all(math.hypot(x - r.x, y - r.y) > 50 for r in places) and \
                math.hypot(x - 350.0, y - 250.0) > 60 and \
                all(math.hypot(x - bx, y - by) > 30 for bx, by in arena.bottles):
            arena.bottles.append((round(x, 1), round(y, 1)))
    return arena


def _num(v: object) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def check_arena(obj: object) -> Arena:
    """An arena from a layout file's JSON, or LayoutError saying what is wrong."""
    if not isinstance(obj, dict):
        raise LayoutError('a bottles layout is an object: {"robots": [...], "bottles": '
                          '[[x, y], ...], "drop": [x, y, r]}')
    unknown = sorted(set(obj) - {"arena", "robots", "bottles", "drop", "walls"})
    if unknown:
        raise LayoutError(f"unknown key `{unknown[0]}` (keys: arena, robots, bottles, "
                          f"drop, walls)")
    a = Arena()
    size = obj.get("arena", [400, 300])
    if not (isinstance(size, list) and len(size) == 2 and all(_num(v) and v > 50
                                                               for v in size)):
        raise LayoutError("arena: [width, height] in cm, each more than 50")
    a.size = (float(size[0]), float(size[1]))
    w, h = a.size

    def inside(x: float, y: float, what: str) -> None:
        if not (0 < x < w and 0 < y < h):
            raise LayoutError(f"{what} at ({x:g}, {y:g}) is outside the {w:g} x {h:g} arena")
    robots = obj.get("robots", [{"id": "robot1", "x": 60, "y": 60}])
    if not isinstance(robots, list) or not 1 <= len(robots) <= 2:
        raise LayoutError("robots: a list of one or two {\"id\", \"x\", \"y\", \"heading\"}")
    for r in robots:
        if not isinstance(r, dict) or not _num(r.get("x")) or not _num(r.get("y")) or \
                not _num(r.get("heading", 0)) or not isinstance(r.get("id", ""), str):
            raise LayoutError('each robot is {"id": "robot1", "x": X, "y": Y, '
                              '"heading": DEGREES}')
        rid = str(r.get("id") or f"robot{len(a.robots) + 1}")
        inside(float(r["x"]), float(r["y"]), f"robot {rid}")
        a.robots.append(RobotPlace(rid, float(r["x"]), float(r["y"]),
                                   float(r.get("heading", 0))))
    if len({r.id for r in a.robots}) != len(a.robots):
        raise LayoutError("two robots have the same id")
    bottles = obj.get("bottles", [])
    if not isinstance(bottles, list) or not all(
            isinstance(b, list) and len(b) == 2 and all(_num(v) for v in b) for b in bottles):
        raise LayoutError("bottles: a list of [x, y]")
    for b in bottles:
        inside(float(b[0]), float(b[1]), "a bottle")
        a.bottles.append((float(b[0]), float(b[1])))
    drop = obj.get("drop", [w - 50, h - 50, 30])
    if not (isinstance(drop, list) and len(drop) == 3 and all(_num(v) for v in drop)
            and drop[2] > 0):
        raise LayoutError("drop: [x, y, radius]")
    inside(float(drop[0]), float(drop[1]), "the drop zone")
    a.drop = (float(drop[0]), float(drop[1]), float(drop[2]))
    walls = obj.get("walls", [])
    if not isinstance(walls, list) or not all(
            isinstance(s, list) and len(s) == 4 and all(_num(v) for v in s) for s in walls):
        raise LayoutError("walls: a list of [x1, y1, x2, y2]")
    a.walls = [(float(s[0]), float(s[1]), float(s[2]), float(s[3])) for s in walls]
    return a


def load_layout(path: str) -> Arena:
    """A bottles layout file, or a DiagnosticError (``bad-layout``)."""
    text, obj = read_layout(path)
    try:
        return check_arena(obj)
    except LayoutError as err:
        key = str(err).split(":")[0].split(" ")[0]
        raise layout_error(path, span_of(text, f'"{key}"'), str(err)) from None


@dataclass
class Bottle:
    index: int
    body: pymunk.Body
    shape: pymunk.Circle
    fallen: bool = False
    collected: bool = False


class Robot:
    def __init__(self, world: "BottleWorld", place: RobotPlace) -> None:
        self.world = world
        self.id = place.id
        mass = 5.0
        self.body = pymunk.Body(mass, pymunk.moment_for_box(mass, (ROBOT_L, ROBOT_W)))
        self.body.position = (place.x, place.y)
        self.body.angle = math.radians(place.heading)
        self.shape = pymunk.Poly.create_box(self.body, (ROBOT_L, ROBOT_W))
        self.shape.friction = 0.6
        self.shape.filter = pymunk.ShapeFilter(categories=ROBOT_CAT)
        # the gripper's two jaws reach forward from the front, either side of the centre
        # line: a bottle pushed by the front stays between them
        f, j, tip = ROBOT_L / 2, JAW_HALF + 1.0, JAW_HALF + 1.0 + JAW_DEPTH * JAW_SPLAY
        self.jaws = [pymunk.Segment(self.body, (f, j), (f + JAW_DEPTH, tip), 0.8),
                     pymunk.Segment(self.body, (f, -j), (f + JAW_DEPTH, -tip), 0.8)]
        for jaw in self.jaws:
            jaw.friction = 0.3
            jaw.filter = pymunk.ShapeFilter(categories=ROBOT_CAT)
        world.space.add(self.body, self.shape, *self.jaws)
        self.speed = 0.0          # cm/s forward
        self.turn = 0.0           # rad/s, positive to the left
        self.gripper_open = True
        self.held: Bottle | None = None
        self.joints: list[pymunk.Constraint] = []

    @property
    def heading(self) -> float:
        return float(self.body.angle)

    def front(self) -> tuple[float, float]:
        x, y = self.body.position
        h = self.heading
        return (x + math.cos(h) * ROBOT_L / 2, y + math.sin(h) * ROBOT_L / 2)

    def local(self, px: float, py: float) -> tuple[float, float]:
        """A point in the robot's frame: (ahead of its front, to its left)."""
        fx, fy = self.front()
        h = self.heading
        dx, dy = px - fx, py - fy
        return (dx * math.cos(h) + dy * math.sin(h), -dx * math.sin(h) + dy * math.cos(h))

    def drive(self) -> None:
        h = self.heading
        speed = self.speed
        if speed > 0 and "wall" in self.world.perception().bumps(self).values():
            speed = 0.0            # the wheels slip against a wall: no pushing through it
        self.body.velocity = (math.cos(h) * speed, math.sin(h) * speed)
        self.body.angular_velocity = self.turn

    def close(self) -> None:
        if not self.gripper_open:
            return
        self.gripper_open = False
        w = self.world
        between = [b for b in w.bottles if not b.fallen and not b.collected and
                   _between_jaws(self.local(*b.body.position)) and w.held_by(b) is None]
        if not between or w.rng.random() < w.miss_rate:
            w.note(f"{self.id}: the gripper closed on nothing")
            return
        b = between[0]
        bx, by = b.body.position
        self.joints = [pymunk.PivotJoint(self.body, b.body, (float(bx), float(by))),
                       pymunk.GearJoint(self.body, b.body, b.body.angle - self.body.angle,
                                        1.0)]
        for j in self.joints:
            j.collide_bodies = False
        w.space.add(*self.joints)
        self.held = b

    def open(self) -> None:
        self.gripper_open = True
        if self.held is not None:
            self.world.space.remove(*self.joints)
            self.joints = []
            b = self.held
            self.held = None
            if self.world.in_drop(*b.body.position):
                b.collected = True
                self.world.collected += 1
                self.world.note(f"{self.id} delivered bottle {b.index}")

    def bumpers(self) -> dict[str, tuple[float, float]]:
        """The front bumpers: the left and right jaw tips and the middle between them,
        the first things a robot driving forward meets."""
        h = self.heading
        fx, fy = self.front()
        dx, dy = math.cos(h) * JAW_DEPTH, math.sin(h) * JAW_DEPTH
        lx, ly = -math.sin(h), math.cos(h)
        side = JAW_HALF + 1.0 + JAW_DEPTH * JAW_SPLAY
        return {"left": (fx + dx + lx * side, fy + dy + ly * side),
                "centre": (fx + dx, fy + dy),
                "right": (fx + dx - lx * side, fy + dy - ly * side)}


def _touch(a: pymunk.Shape, b: pymunk.Shape) -> bool:
    if not a.bb.intersects(b.bb):
        return False
    try:
        return bool(a.shapes_collide(b).points)
    except AssertionError:     # pymunk 7 asserts on a segment/polygon pair that miss
        return False


def _between_jaws(p: tuple[float, float]) -> bool:
    ahead, left = p
    return -BOTTLE_R <= ahead <= JAW_DEPTH and abs(left) <= JAW_HALF + max(0.0, ahead) * JAW_SPLAY


@dataclass
class SafetyEvent:
    time: float
    kind: str
    detail: str


@dataclass
class BottleScene:
    """One batch's view: per robot, what the camera sees (thing -> (distance in cm, angle
    to the left in radians)), the gripper, the drop zone, the bumpers."""

    robots: dict[str, dict[str, Any]]


class BottleWorld:
    """The arena, its robots and bottles; :meth:`step` advances it by one physics step."""

    def __init__(self, arena: Arena | None = None, seed: int = 0, miss_rate: float = 0.0,
                 robots: int = 1) -> None:
        self.arena = arena if arena is not None else default_arena(seed, robots)
        self.seed = seed
        self.miss_rate = miss_rate
        self.rng = random.Random(seed)
        self.space = pymunk.Space()
        self.space.gravity = (0.0, 0.0)
        self.space.damping = 0.3
        self.time = 0.0
        self.steps = 0
        self.notes: list[tuple[float, str]] = []
        self.safety_events: list[SafetyEvent] = []
        self.marks: list[tuple[float, str]] = []
        self.collected = 0
        w, h = self.arena.size
        static = self.space.static_body
        t = 20.0                # the outer walls: thick boxes outside the arena
        outer = [[(-t, -t), (w + t, -t), (w + t, 0), (-t, 0)],
                 [(w, -t), (w + t, -t), (w + t, h + t), (w, h + t)],
                 [(-t, h), (w + t, h), (w + t, h + t), (-t, h + t)],
                 [(-t, -t), (0, -t), (0, h + t), (-t, h + t)]]
        self.walls: list[pymunk.Shape] = [pymunk.Poly(static, pts) for pts in outer]
        self.walls += [pymunk.Segment(static, (x1, y1), (x2, y2), 3.0)
                       for x1, y1, x2, y2 in self.arena.walls]
        for s in self.walls:
            s.friction = 0.8
            s.filter = pymunk.ShapeFilter(categories=WALL_CAT)
        self.space.add(*self.walls)
        self.robots = {p.id: Robot(self, p) for p in self.arena.robots[:robots]}
        self.bottles: list[Bottle] = []
        for i, (x, y) in enumerate(self.arena.bottles, start=1):
            body = pymunk.Body(0.3, pymunk.moment_for_circle(0.3, 0, BOTTLE_R))
            body.position = (x, y)
            shape = pymunk.Circle(body, BOTTLE_R)
            shape.friction = 0.5
            shape.filter = pymunk.ShapeFilter(categories=BOTTLE_CAT)
            self.space.add(body, shape)
            self.bottles.append(Bottle(i, body, shape))
        self._contact = False


    @property
    def kind(self) -> str:
        return "bottles" if len(self.robots) == 1 else "bottles2"

    # -- geometry
    def held_by(self, b: Bottle) -> str | None:
        for r in self.robots.values():
            if r.held is b:
                return r.id
        return None

    def in_drop(self, x: float, y: float) -> bool:
        dx, dy, dr = self.arena.drop
        return math.hypot(x - dx, y - dy) <= dr

    # -- stepping
    def step(self) -> None:
        for r in self.robots.values():
            r.drive()
        for b in self.bottles:
            if self.held_by(b) is not None:
                continue
            v = b.body.velocity
            speed = v.length
            slower = max(0.0, speed - FLOOR_FRICTION * DT)
            b.body.velocity = (v.x * slower / speed, v.y * slower / speed) if speed > 0 \
                else (0.0, 0.0)
            b.body.angular_velocity *= 0.9
        self.space.step(DT)
        self.steps += 1
        self.time = self.steps * DT
        for b in self.bottles:
            if not b.fallen and self.held_by(b) is None and \
                    b.body.velocity.length > TOPPLE_SPEED:
                b.fallen = True
                self.note(f"bottle {b.index} was knocked over")
        self._monitor()

    def run_for(self, seconds: float) -> None:
        for _ in range(max(0, round(seconds / DT))):
            self.step()

    def _monitor(self) -> None:
        rs = list(self.robots.values())
        if len(rs) < 2:
            return
        now = any(_touch(a, b) for a in [rs[0].shape, *rs[0].jaws]
                  for b in [rs[1].shape, *rs[1].jaws])
        if now and not self._contact:
            self.safety_events.append(SafetyEvent(self.time, "contact",
                                                  f"{rs[0].id} and {rs[1].id} collide"))
        self._contact = now

    def note(self, text: str) -> None:
        self.notes.append((self.time, text))

    # -- perception
    def perception(self, track: bool = True) -> "BottlePerception":
        return BottlePerception(self)

    def still(self) -> bool:
        return not self.moving()

    def moving(self) -> bool:
        return any(abs(r.speed) > 1e-6 or abs(r.turn) > 1e-6 for r in self.robots.values()) \
            or any(b.body.velocity.length > 1.0 for b in self.bottles)

    def explain(self, labels: list[int]) -> list[str]:
        out = []
        left = [b for b in self.bottles if not b.collected and not b.fallen]
        if not left and not any(r.held for r in self.robots.values()):
            out.append("no standing bottle is left in the arena"
                       + (" (the others fell over)" if any(b.fallen for b in self.bottles)
                          else ""))
        for r in self.robots.values():
            touching = [k for k, v in self.perception().bumps(r).items() if v == "wall"]
            if touching:
                out.append(f"{r.id} is against a wall ({', '.join(touching)})")
        return out

    # -- controls
    def _action(self, c: Control) -> tuple[Robot, RobotAction] | None:
        """The robot and the action a control names (the profiles decode into these)."""
        match c.kind:
            case "move" | "turn" | "close" | "open" as kind:
                return self.robots[c.actor], kind
            case _:
                self.note(f"{c.actor}: no action `{c.kind}` in this world")
                return None

    def start(self, c: Control) -> None:
        """Start (or modify, or do once) an action: move and turn are durative, closing
        and opening the gripper discrete."""
        match self._action(c):
            case None:
                pass
            case (r, "move"):
                r.speed = float(c.args[0])      # type: ignore[arg-type]
            case (r, "turn"):
                r.turn = float(c.args[0])       # type: ignore[arg-type]
            case (r, "close"):
                r.close()
            case (r, "open"):
                r.open()
            case (_, kind):
                assert_never(kind)

    modify = start
    do = start

    def stop(self, c: Control) -> None:
        got = self._action(c)
        if got is None:
            return
        r, kind = got
        match kind:
            case "move":
                r.speed = 0.0
            case "turn":
                r.turn = 0.0
            case "close" | "open":
                pass                            # discrete: nothing goes on to stop
            case _:
                assert_never(kind)

    def snapshot(self) -> dict[str, object]:
        return {"time": round(self.time, 6),
                "robots": {r.id: [round(r.body.position.x, 1), round(r.body.position.y, 1),
                                  round(r.heading, 3)] for r in self.robots.values()},
                "bottles": [[round(b.body.position.x, 1), round(b.body.position.y, 1),
                             b.fallen, b.collected] for b in self.bottles]}


class BottlePerception:
    def __init__(self, world: BottleWorld) -> None:
        self.world = world

    def bumps(self, r: Robot) -> dict[str, str]:
        """Each bumper touching something: ``wall`` or ``thing``."""
        out: dict[str, str] = {}
        for side, p in r.bumpers().items():
            q = self.world.space.point_query(p, BUMP, pymunk.ShapeFilter())
            for hit in q:
                if hit.shape is r.shape or hit.shape in r.jaws or \
                        (r.held is not None and hit.shape is r.held.shape):
                    continue
                if hit.shape in self.world.walls:
                    out[side] = "wall"
                    break
                out.setdefault(side, "thing")
        return out

    def scene(self, rng: random.Random | None = None, noise: float = 0.0) -> BottleScene:
        w = self.world
        out: dict[str, dict[str, Any]] = {}
        for r in w.robots.values():
            seen: dict[str, tuple[float, float]] = {}
            things: list[tuple[str, float, float]] = []
            for b in w.bottles:
                if b.fallen or b.collected or w.held_by(b) is not None:
                    continue
                things.append(("bottle", float(b.body.position.x), float(b.body.position.y)))
            things.append(("drop", w.arena.drop[0], w.arena.drop[1]))
            for name, x, y in things:
                if rng is not None and noise > 0:
                    x += rng.gauss(0.0, noise)
                    y += rng.gauss(0.0, noise)
                ahead, left = r.local(x, y)
                dist = max(0.0, math.hypot(ahead + ROBOT_L / 2, left) - ROBOT_L / 2)
                angle = math.atan2(left, ahead + ROBOT_L / 2)   # the camera is mid-robot
                if dist > RANGE or abs(angle) > FOV or not self._clear(r, x, y):
                    continue
                if name not in seen or dist < seen[name][0]:
                    seen[name] = (dist, angle)
            x, y = r.body.position
            out[r.id] = {"see": seen, "holding": r.held is not None,
                         "open": r.gripper_open, "over_drop": w.in_drop(x, y),
                         "bumps": self.bumps(r)}
        return BottleScene(out)

    def _clear(self, r: Robot, x: float, y: float) -> bool:
        """No wall between the camera and (x, y)."""
        f = r.front()
        for s in self.world.walls[4:]:
            hit = s.segment_query(f, (x, y))
            if hit is not None and hit.shape is not None:
                return False
        return True


def _dir1(angle: float) -> str:
    a = math.degrees(angle)
    if abs(a) <= 3.0:
        return "dead_centre"
    if abs(a) <= 10.0:
        return "centre"
    return "left" if a > 0 else "right"


def _dir_paper(angle: float) -> str:
    a = math.degrees(angle)
    if abs(a) <= 8.0:
        return "centre"
    return "left" if a > 0 else "right"


def _teleor1_robot(s: dict[str, Any], who: tuple[Value, ...]) -> list[Struct]:
    """One robot's facts; ``who`` is its id with two robots, () with one."""
    out = []
    for thing, (dist, angle) in s["see"].items():
        out.append(fact("see_at", *who, thing, int(round(dist / UNIT)), _dir1(angle)))
    for flag, name in (("holding", "holding"), ("open", "gripper_open"),
                       ("over_drop", "over_drop")):
        if s[flag]:
            out.append(fact(name, *who))
    for side, what in s["bumps"].items():
        out.append(fact("touching_wall" if what == "wall" else "touching", *who, side))
    return out


def _teleor1_facts(world: BottleWorld, scene: BottleScene) -> list[Struct]:
    two = len(world.robots) > 1
    out = []
    for rid, s in scene.robots.items():
        out += _teleor1_robot(s, (rid,) if two else ())
    return out


def _paper_facts(world: BottleWorld, scene: BottleScene) -> list[Struct]:
    two = len(world.robots) > 1
    out = []
    for rid, s in scene.robots.items():
        who: tuple[Value, ...] = (rid,) if two else ()
        if "bottle" in s["see"]:
            dist, angle = s["see"]["bottle"]
            out.append(fact("see", *who, "bottle", _dir_paper(angle), round(dist / 100.0, 3)))
        if s["holding"]:
            out.append(fact("holding", *who, "bottle"))
    return out


def _actor(world: BottleWorld, a: Struct, two: bool) -> tuple[str, list[object]] | str:
    args = [plain(x) for x in a.args]
    if two:
        rid = args[0]
        if rid not in world.robots:
            return f"`{term_text(a)}`: there is no robot {rid}"
        return str(rid), args[1:]
    return next(iter(world.robots)), args


def _sign(d: object) -> float:
    return 1.0 if d == "left" else -1.0 if d == "right" else 0.0


def _decoder(unit: float, gripper: dict[str, RobotAction]
             ) -> Callable[[BottleWorld, Struct], Control | str]:
    """A profile's decode: ``move(D)`` (D in ``unit``), ``turn(Dir, Degrees)``, and the
    profile's gripper actions (``gripper``: action name -> close or open)."""
    def decode(world: BottleWorld, a: Struct) -> Control | str:
        got = _actor(world, a, len(world.robots) > 1)
        if isinstance(got, str):
            return got
        rid, args = got
        match a.name:
            case "move":
                return Control(rid, "move", (float(args[0]) * unit,))  # type: ignore[arg-type]
            case "turn":
                return Control(rid, "turn",
                               (_sign(args[0]) * float(args[1]),))  # type: ignore[arg-type]
            case name if name in gripper:
                return Control(rid, gripper[name])
            case _:
                return f"`{term_text(a)}`: no such action in the bottles world"
    return decode


_teleor1_decode = _decoder(UNIT, {"close_gripper": "close", "open_gripper": "open"})
_paper_decode = _decoder(100.0, {"grab": "close", "release": "open"})


def _profiles(two: bool) -> dict[str, Profile]:
    r, rr = ("robot, ", "robot") if two else ("", "")
    t1 = Profile(
        "bottles", "teleor1",
        {("see_at", 3 + two): f"see_at({r}thing, int, dir)", ("holding", int(two)): f"holding({rr})",
         ("gripper_open", int(two)): f"gripper_open({rr})",
         ("over_drop", int(two)): f"over_drop({rr})",
         ("touching", 1 + two): f"touching({r}dir)",
         ("touching_wall", 1 + two): f"touching_wall({r}dir)"},
        {("move", 1 + two): f"move({r}num)", ("turn", 2 + two): f"turn({r}dir, num)",
         ("open_gripper", int(two)): f"open_gripper({rr})",
         ("close_gripper", int(two)): f"close_gripper({rr})"},
        _teleor1_facts, _teleor1_decode,
        "TeleoR 1.0's bottle collectors: see_at/holding/gripper_open/over_drop/touching/"
        "touching_wall, move/turn/open_gripper/close_gripper")
    paper = Profile(
        "bottles", "paper",
        {("see", 3 + two): f"see({r}thing, dir, num)", ("holding", 1 + two): f"holding({r}thing)"},
        {("move", 1 + two): f"move({r}num)", ("turn", 2 + two): f"turn({r}dir, num)",
         ("grab", int(two)): f"grab({rr})", ("release", int(two)): f"release({rr})"},
        _paper_facts, _paper_decode,
        "the paper's section 1 bottle vocabulary: see/holding, move/turn/grab/release")
    return {"teleor1": t1, "paper": paper}


PROFILES = _profiles(False)
PROFILES2 = _profiles(True)
DEFAULT_PROFILE = "teleor1"
