"""Named block layouts with their tower tasks, random layouts, and layout files.

A layout maps each table to its stacks, each stack listed bottom to top:
``{"table1": [[3, 2]], "shared": [], "table2": [[1], [6, 5, 4]]}`` (docs/sim.md).
"""

from __future__ import annotations

import json
import random
from dataclasses import dataclass

from teleor.diagnostics import DiagnosticError, Span

from sim2d.geometry import TWO_ARM, Table
from sim2d.layouts import layout_error, read_layout, span_of
from sim2d.options import SCENARIO_NAMES
from sim2d.world import TABLES, LayoutError

Layout = dict[str, list[list[int]]]


@dataclass(frozen=True)
class Scenario:
    name: str
    layout: Layout
    tasks: tuple[str, ...]         # task calls, in program syntax
    about: str


DEMO = Scenario(
    "demo",
    {"table1": [[3, 2], [7]], "shared": [], "table2": [[1], [6, 5, 4], [9, 8]]},
    ("makeTower(arm1, [1, 2, 3], table1)",
     "makeTower(arm2, [7, 4, 5, 6], table2)",
     "makeTower(arm1, [8, 9], table1)"),
    "three towers; blocks 1, 8 and 9 start on table2 and block 7 on table1, so each must "
    "be handed over through shared",
)

PAPER = Scenario(
    "paper",
    {"table1": [[3, 2]], "shared": [], "table2": [[1], [6, 5, 4]]},
    ("makeTower(arm1, [1, 2, 3], table1)",
     "makeTower(arm2, [4, 5, 6], table2)"),
    "two towers over the issue's example layout: block 1 must cross to table1",
)

SCENARIOS = {s.name: s for s in (DEMO, PAPER)}
assert tuple(SCENARIOS) == SCENARIO_NAMES


def random_scenario(seed: int, blocks: int = 9, tasks: int = 3) -> Scenario:
    """A random layout of blocks 1..N over the three tables and ``tasks`` tower tasks on
    the two home tables, whose blocks partition the N blocks."""
    rng = random.Random(seed)
    labels = list(range(1, blocks + 1))
    rng.shuffle(labels)
    layout: Layout = {"table1": [], "shared": [], "table2": []}
    room = {t: len(TABLES[t].slots()) for t in layout}
    i = 0
    while i < len(labels):
        # at most one stack starts on shared: it is where blocks change hands
        table = rng.choice([t for t in ("table1", "table2", "table1", "table2", "shared")
                            if len(layout[t]) < room[t] and (t != "shared" or not layout[t])])
        height = rng.randint(1, 3)
        layout[table].append(labels[i:i + height])
        i += height
    order = list(range(1, blocks + 1))
    rng.shuffle(order)
    size, extra = divmod(blocks, tasks)
    calls = []
    start = 0
    for k in range(tasks):
        n = size + (1 if k < extra else 0)
        part = order[start:start + n]
        start += n
        arm, table = (("arm1", "table1"), ("arm2", "table2"))[k % 2 if k < 2 else rng.randint(0, 1)]
        calls.append(f"makeTower({arm}, [{', '.join(map(str, part))}], {table})")
    return Scenario(f"random-{seed}", layout, tuple(calls), f"random layout, seed {seed}")


def check_layout(obj: object, tables: dict[str, Table] = TWO_ARM.tables) -> Layout:
    """A layout from JSON, or LayoutError saying what is wrong (``tables``: the world's)."""
    TABLES = tables
    if not isinstance(obj, dict):
        raise LayoutError('a layout is an object: {"table1": [[3, 2]], "shared": [], ...}')
    out: Layout = {}
    for table, stacks in obj.items():
        if table not in TABLES:
            raise LayoutError(f"unknown table `{table}` (tables: {', '.join(TABLES)})")
        if not isinstance(stacks, list) or not all(isinstance(s, list) for s in stacks):
            raise LayoutError(f"{table}: a list of stacks, each a list of blocks bottom to top")
        for s in stacks:
            for b in s:
                if not isinstance(b, int) or isinstance(b, bool) or b < 1:
                    raise LayoutError(f"{table}: block labels are positive integers, not "
                                      f"{json.dumps(b)}")
        out[table] = [list(s) for s in stacks if s]
    return out


def load_layout(path: str, tables: dict[str, Table] = TWO_ARM.tables) -> Layout:
    """A layout file, or a DiagnosticError (code ``bad-layout``) pointing at
    what is wrong: unreadable, not JSON, an unknown table, a bad or repeated block, or
    more stacks than a table holds."""
    TABLES = tables

    def fail(span: Span, msg: str) -> DiagnosticError:
        return layout_error(path, span, msg)
    text, obj = read_layout(path)
    try:
        layout = check_layout(obj, tables)
    except LayoutError as err:
        keys = list(obj) if isinstance(obj, dict) else []
        table = next((t for t in keys if t not in TABLES), "") or next(
            (t for t in keys if str(err).startswith(f"{t}:")), "")
        raise fail(span_of(text, f'"{table}"') if table else Span(0, 0, 0, 1),
                   str(err)) from None
    seen: set[int] = set()
    for table, stacks in layout.items():
        if len(stacks) > len(TABLES[table].slots()):
            raise fail(span_of(text, f'"{table}"'), f"{table} holds at most "
                       f"{len(TABLES[table].slots())} stacks, not {len(stacks)}")
        for block in (b for st in stacks for b in st):
            if block in seen:
                raise fail(span_of(text, f'"{table}"'),
                           f"block {block} appears twice in the layout")
            seen.add(block)
    return layout
