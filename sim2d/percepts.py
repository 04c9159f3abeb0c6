"""Percept facts read off the physics state, for the two action profiles.

``paper`` (the multi-tasking paper's program): ``on(Block, Loc)`` with ``Loc`` a block or a
table, and ``holding(Arm, Block)``.  ``teleor1`` (TeleoR 1.0's two-arm example):
``holding(Arm, Block)``, ``on(Block, Block)``, ``on_table(Block, Table)``,
``over_home(Arm)`` (the gripper is over its home table) and ``tracking(Arm, Block)`` (the
gripper is right above that block).

A block is *on* what it rests on: it is upright, not held, nearly still, and its bottom is
within a centimetre of a table top (its centre over the table) or of a block's top (the
two overlapping by more than a third of a side).  A tumbling or fallen block is on nothing.

A :class:`Sensor` samples the world at a fixed rate and may add seeded noise (a Gaussian
error on every position), latency (a batch arrives later) and dropout (each fact of a batch
is lost with some probability).
"""

from __future__ import annotations

import random
from collections import deque
from dataclasses import dataclass, field

from sim2d.options import PROFILES
from sim2d.world import BLOCK, HOME, TABLES, World


def _positions(world: World, rng: random.Random | None, noise: float) -> dict[int, tuple[float, float]]:
    out = {}
    for label, b in world.blocks.items():
        x, y = b.x, b.y
        if rng is not None and noise > 0:
            x += rng.gauss(0.0, noise)
            y += rng.gauss(0.0, noise)
        out[label] = (x, y)
    return out


def supports(world: World, rng: random.Random | None = None,
             noise: float = 0.0) -> dict[int, int | str]:
    """What each resting block stands on: a block label or a table name."""
    pos = _positions(world, rng, noise)
    held = {a.held for a in world.arms.values()}
    out: dict[int, int | str] = {}
    for label, b in world.blocks.items():
        if label in held or not b.upright() or b.body.velocity.length > 3.0:
            continue
        x, y = pos[label]
        bottom = y - BLOCK / 2
        for t in TABLES.values():
            if abs(bottom) < 1.0 and t.left <= x <= t.right:
                out[label] = t.name
                break
        else:
            best, overlap = None, BLOCK / 3
            for other, (ox, oy) in pos.items():
                if other == label or other in held:
                    continue
                ov = BLOCK - abs(ox - x)
                if abs(bottom - (oy + BLOCK / 2)) < 1.0 and ov > overlap:
                    best, overlap = other, ov
            if best is not None:
                out[label] = best
    return out


def percepts(world: World, profile: str = "paper", rng: random.Random | None = None,
             noise: float = 0.0) -> list[str]:
    """The percept facts, in program syntax, sorted."""
    if profile not in PROFILES:
        raise ValueError(f"unknown profile {profile!r} (profiles: {', '.join(PROFILES)})")
    facts: list[str] = []
    for arm in world.arms.values():
        if arm.held is not None:
            facts.append(f"holding({arm.name}, {arm.held})")
    sup = supports(world, rng, noise)
    for label, what in sorted(sup.items()):
        if profile == "teleor1" and isinstance(what, str):
            facts.append(f"on_table({label}, {what})")
        else:
            facts.append(f"on({label}, {what})")
    if profile == "teleor1":
        for arm in world.arms.values():
            if arm.over(TABLES[HOME[arm.name]]):
                facts.append(f"over_home({arm.name})")
            if arm.held is None:
                for label, b in world.blocks.items():
                    if abs(b.x - arm.x) < 1.0 and b.top <= arm.y + 0.5 and label in sup \
                            and not any(v == label for v in sup.values()):
                        facts.append(f"tracking({arm.name}, {label})")
    return sorted(facts)


@dataclass
class Sensor:
    """Percept batches at ``rate`` Hz, with optional seeded noise, latency and dropout."""

    world: World
    profile: str = "paper"
    rate: float = 10.0
    noise: float = 0.0        # cm, standard deviation
    latency: float = 0.0      # s
    dropout: float = 0.0      # probability of losing each fact
    seed: int = 0
    rng: random.Random = field(init=False)
    queue: deque[tuple[float, list[str]]] = field(init=False, default_factory=deque)
    next_sample: float = field(init=False, default=0.0)
    samples: int = field(init=False, default=0)

    def __post_init__(self) -> None:
        if self.profile not in PROFILES:
            raise ValueError(f"unknown profile {self.profile!r} "
                             f"(profiles: {', '.join(PROFILES)})")
        self.rng = random.Random(self.seed * 7919 + 1)

    def poll(self) -> list[str] | None:
        """The batch that arrives now, if any (call after every physics step)."""
        now = self.world.time
        if now + 1e-9 >= self.next_sample:
            self.samples += 1
            self.next_sample = self.samples / self.rate
            facts = percepts(self.world, self.profile, self.rng, self.noise)
            if self.dropout > 0:
                facts = [f for f in facts if self.rng.random() >= self.dropout]
            self.queue.append((now + self.latency, facts))
        if self.queue and self.queue[0][0] <= now + 1e-9:
            return self.queue.popleft()[1]
        return None
