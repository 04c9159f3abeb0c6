"""The fixed geometry of the arm-and-blocks worlds: tables, arms, bases and reach.

Both arm worlds (``sim2d.two_arm`` and ``sim2d.one_arm``) are the same physics
(``sim2d.world``: blocks, tables and kinematic grippers in a pymunk space) laid out by a
:class:`Geometry`.  Nothing here imports the physics, so ``world`` and ``arm`` both import
this module and not each other.
"""

from __future__ import annotations

from dataclasses import dataclass

BLOCK = 6.0                 # block side, cm
GRAVITY = -981.0
DT = 1.0 / 120.0            # physics step, s
FLOOR_Y = -40.0
TABLE_THICK = 4.0
SLOT = 10.0                 # distance between stack positions on a table
SETTLE_STEPS = 60

BLOCK_CAT = 0b01
GRIPPER_CAT = 0b10


@dataclass(frozen=True)
class Table:
    name: str
    x: float          # centre
    width: float

    @property
    def left(self) -> float:
        return self.x - self.width / 2

    @property
    def right(self) -> float:
        return self.x + self.width / 2

    def slots(self) -> list[float]:
        """Stack positions, left to right, SLOT apart."""
        n = int((self.width - BLOCK) // SLOT) + 1
        first = self.x - (n - 1) * SLOT / 2
        return [first + i * SLOT for i in range(n)]


@dataclass(frozen=True)
class Geometry:
    """Where the tables and arms of one arm world stand.

    ``shared`` is the table every arm reaches (None with one arm); each arm reaches its
    home table and ``shared``.  ``link`` is the length of each of an arm's two links."""

    name: str
    tables: dict[str, Table]
    home: dict[str, str]                       # arm -> its home table
    base: dict[str, tuple[float, float]]       # arm -> where its first link is fixed
    shared: str | None
    link: tuple[float, float] = (108.0, 108.0)
    view: tuple[float, float] = (-200.0, 200.0)   # the x range a picture shows

    @property
    def arms(self) -> tuple[str, ...]:
        return tuple(self.home)

    def reach(self, arm: str) -> tuple[float, float]:
        """The x range arm ``arm`` reaches: its home table and the shared one."""
        tabs = [self.tables[self.home[arm]]]
        if self.shared is not None:
            tabs.append(self.tables[self.shared])
        return (min(t.left for t in tabs), max(t.right for t in tabs))

    def reaches(self, arm: str, table: str) -> bool:
        return table == self.home[arm] or table == self.shared


TWO_ARM = Geometry(
    "two-arm",
    {"table1": Table("table1", -117.0, 84.0),
     "shared": Table("shared", 0.0, 62.0),
     "table2": Table("table2", 117.0, 84.0)},
    {"arm1": "table1", "arm2": "table2"},
    {"arm1": (-185.0, 45.0), "arm2": (185.0, 45.0)},
    "shared",
    view=(-165.0, 165.0),
)

# One arm based at the left over one long table of 16 stack places.
ONE_ARM = Geometry(
    "one-arm",
    {"table": Table("table", 0.0, 166.0)},
    {"arm": "table"},
    {"arm": (-125.0, 60.0)},
    None,
    link=(114.0, 114.0),
    view=(-135.0, 100.0),
)
