"""Frames of a world (Pillow) and the animated GIF of a run.

Arm worlds: tables, labelled blocks, arms; each arm and table is labelled with the task
that holds it (in that task's colour) and the tasks waiting for it.  Bottles world: the
arena from above, the robots with their jaws and camera field, bottles (a fallen one is
drawn lying down, grey) and the drop zone.  The header gives the time and, per task, its
call, its goal and its state.  A disturbance is marked on the frames of the second after
it happens.  Block labels and every caption are drawn last, on a light box, so no arm
hides them; the default picture is 800 pixels wide and its text 13-15 px high.

:class:`Recorder` takes a frame every ``1/fps`` simulated seconds and writes an animated
GIF, telling a terminal how far it has got.  Renderers only read the world and the
agent's state.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache
from typing import IO, Any, Iterator

import pymunk
from PIL import Image, ImageDraw, ImageFont

from teleor import palette

from sim2d.arm import FINGER, HALF_W
from sim2d.geometry import FLOOR_Y, TABLE_THICK

BLOCK_COLOURS = [(238, 200, 120), (170, 210, 230), (200, 230, 170), (235, 180, 200),
                 (210, 200, 240), (240, 220, 160), (190, 220, 210), (230, 190, 160),
                 (200, 200, 200), (250, 240, 190)]
WIDTH = 800
LINE = 17          # header line height, px
MARK_FOR = 1.0     # s: how long a disturbance stays marked


@lru_cache(maxsize=8)
def font(size: int) -> ImageFont.FreeTypeFont | ImageFont.ImageFont:
    try:
        return ImageFont.load_default(size=size)
    except (TypeError, OSError):          # an old Pillow, or no FreeType
        return ImageFont.load_default()


@dataclass
class View:
    scale: float = 2.0
    x0: float = -200.0
    x1: float = 200.0
    y0: float = FLOOR_Y - 6.0
    y1: float = 140.0
    header: int = 60

    @property
    def size(self) -> tuple[int, int]:
        return (int((self.x1 - self.x0) * self.scale),
                int((self.y1 - self.y0) * self.scale) + self.header)

    def px(self, x: float, y: float) -> tuple[float, float]:
        return ((x - self.x0) * self.scale, self.header + (self.y1 - y) * self.scale)


def view_for(world: Any, tasks: int = 3) -> View:
    """An 800-px-wide view of ``world`` with a header line per task."""
    header = 8 + LINE * (1 + max(1, tasks))
    if hasattr(world, "arena"):
        w, h = world.arena.size
        return View(scale=WIDTH / (w + 20), x0=-10.0, x1=w + 10, y0=-10.0, y1=h + 10,
                    header=header)
    lo, hi = world.geometry.view
    return View(scale=WIDTH / (hi - lo), x0=lo, x1=hi, header=header)


def _text(d: ImageDraw.ImageDraw, xy: tuple[float, float], text: str,
          fill: tuple[int, int, int], size: int = 13, box: bool = True,
          anchor: str = "la") -> None:
    """Text on a light box (so lines drawn earlier never hide it)."""
    f = font(size)
    if box:
        l, t, r, b = d.textbbox(xy, text, font=f, anchor=anchor)
        d.rectangle([l - 2, t - 1, r + 2, b + 1], fill=(255, 255, 250))
    d.text(xy, text, fill=fill, font=f, anchor=anchor)


def _holders(state: dict[str, Any] | None) -> tuple[dict[str, str], dict[str, list[str]]]:
    holder: dict[str, str] = {}
    waiters: dict[str, list[str]] = {}
    for t, s in (state or {}).get("tasks", {}).items():
        for r in s["holds"]:
            holder[r] = t
        if s["status"] == "waiting":
            for r in s["need"]:
                waiters.setdefault(r, []).append(t)
    return holder, waiters


def colours(state: dict[str, object] | None) -> dict[str, palette.RGB]:
    """Each task's colour (teleor.palette): its place in the run's start order (the
    state's ``calls``, then any other task of its arbiter state), so a task keeps its
    colour when another one ends."""
    st = state or {}

    def names(x: object) -> list[str]:
        return [str(k) for k in x] if isinstance(x, dict) else []
    return palette.task_colours([*names(st.get("calls")), *names(st.get("tasks"))])


def frame(world: Any, state: dict[str, Any] | None = None,
          view: View | None = None) -> Image.Image:
    """One picture of the world; ``state`` is :func:`sim2d.interface.state_json`."""
    colour = colours(state)
    tasks = [t for t in colour if t in (state or {}).get("tasks", {})]
    v = view or view_for(world, len(tasks))
    img = Image.new("RGB", v.size, palette.PAPER)
    d = ImageDraw.Draw(img)
    if hasattr(world, "arena"):
        _bottles(d, v, world)
    else:
        _arms(d, v, world, state, colour)
    _header(d, v, world, state, tasks, colour)
    return img


def _arms(d: ImageDraw.ImageDraw, v: View, world: Any, state: dict[str, Any] | None,
          colour: dict[str, tuple[int, int, int]]) -> None:
    holder, waiters = _holders(state)
    if len(world.arms) == 1 and LOCK in holder:      # the agent-wide lock is the one arm's
        for r in (*world.arms, *world.tables):
            holder.setdefault(r, holder[LOCK])
            waiters.setdefault(r, waiters.get(LOCK, []))

    def label(r: str) -> tuple[str, tuple[int, int, int]]:
        who = holder.get(r)
        text = f"{r}: {who}" if who else r
        if waiters.get(r):
            text += " (" + ", ".join(waiters[r]) + " wait)"
        return text, colour.get(who, palette.FREE) if who else palette.FREE

    labels: list[tuple[tuple[float, float], str, tuple[int, int, int], int, str]] = []
    d.line([v.px(v.x0, FLOOR_Y), v.px(v.x1, FLOOR_Y)], fill=(120, 120, 120), width=2)
    for t in world.tables.values():
        a, b = v.px(t.left, 0.0), v.px(t.right, -TABLE_THICK)
        d.rectangle([a, b], fill=(160, 120, 80))
        for lx in (t.left + 2, t.right - 3):
            d.rectangle([v.px(lx, -TABLE_THICK), v.px(lx + 1, FLOOR_Y)], fill=(130, 95, 60))
        text, col = label(t.name)
        labels.append((v.px(t.x, FLOOR_Y + 18), text, col, 13, "mm"))
    for lab, blk in sorted(world.blocks.items()):
        pts = [v.px(p.x, p.y) for p in
               (blk.body.local_to_world(c) for c in blk.shape.get_vertices())]
        d.polygon(pts, fill=BLOCK_COLOURS[(lab - 1) % len(BLOCK_COLOURS)], outline=(60, 60, 60))
    for name, arm in world.arms.items():
        who = holder.get(name)
        col = colour.get(who, palette.FREE) if who else palette.FREE
        for p, q in arm.links():
            d.line([v.px(*p), v.px(*q)], fill=col, width=4)
        bx, by = world.geometry.base[name]
        d.rectangle([v.px(bx - 5, by), v.px(bx + 5, FLOOR_Y)], fill=(150, 150, 150))
        d.ellipse([v.px(bx - 4, by + 4), v.px(bx + 4, by - 4)], fill=(60, 60, 60))
        x, y = arm.x, arm.y
        d.rectangle([v.px(x - HALF_W, y + 2), v.px(x + HALF_W, y)], fill=col)
        d.rectangle([v.px(x - HALF_W, y), v.px(x - HALF_W + 1, y - FINGER)], fill=col)
        d.rectangle([v.px(x + HALF_W - 1, y), v.px(x + HALF_W, y - FINGER)], fill=col)
        text, tcol = label(name)
        lx = min(max(bx, v.x0 + 2), v.x1 - 2)       # a base may stand outside the view
        labels.append((v.px(lx, by + 12), text, tcol, 13, "lm" if bx < 0 else "rm"))
    for xy, text, col, size, anchor in labels:
        _text(d, xy, text, col, size, anchor=anchor)
    # block labels last, outlined, over everything an arm may have drawn
    for lab, blk in sorted(world.blocks.items()):
        d.text(v.px(blk.x, blk.y), str(lab), fill=(0, 0, 0), font=font(13), anchor="mm",
               stroke_width=2, stroke_fill=(255, 255, 255))


def _bottles(d: ImageDraw.ImageDraw, v: View, world: Any) -> None:
    w, h = world.arena.size
    d.rectangle([v.px(0, h), v.px(w, 0)], fill=(236, 236, 228), outline=(60, 60, 60), width=3)
    for s in world.walls[4:]:
        if isinstance(s, pymunk.Segment):
            d.line([v.px(*s.a), v.px(*s.b)], fill=(60, 60, 60), width=4)
    dx, dy, dr = world.arena.drop
    d.ellipse([v.px(dx - dr, dy + dr), v.px(dx + dr, dy - dr)], fill=(210, 235, 210),
              outline=(60, 140, 60), width=2)
    _text(d, v.px(dx, dy), "drop", (40, 110, 40), 13, anchor="mm")
    for b in world.bottles:
        x, y = b.body.position
        r = 4.0 * v.scale / 2 + 3
        cx, cy = v.px(x, y)
        if b.fallen:
            d.rectangle([cx - 2 * r, cy - r / 2, cx + 2 * r, cy + r / 2], fill=(150, 150, 150))
        else:
            d.ellipse([cx - r, cy - r, cx + r, cy + r],
                      fill=(120, 180, 90) if not b.collected else (200, 220, 190),
                      outline=(40, 80, 30))
    for i, r in enumerate(world.robots.values()):
        col = palette.task_colour(i)
        body = r.body
        pts = [v.px(*body.local_to_world(p)) for p in r.shape.get_vertices()]
        d.polygon(pts, fill=col, outline=(30, 30, 30))
        for jaw in r.jaws:
            d.line([v.px(*body.local_to_world(jaw.a)), v.px(*body.local_to_world(jaw.b))],
                   fill=(30, 30, 30), width=3)
        x, y = body.position
        for a in (r.heading - math.radians(60), r.heading + math.radians(60)):
            d.line([v.px(x, y), v.px(x + 60 * math.cos(a), y + 60 * math.sin(a))],
                   fill=(180, 180, 180), width=1)
        state = "holding" if r.held is not None else "open" if r.gripper_open else "closed"
        _text(d, v.px(x, y - 24), f"{r.id} ({state})", col, 13, anchor="mm")
    _text(d, (8, v.size[1] - 20), f"delivered: {world.collected}", (40, 40, 40), 13)


def _header(d: ImageDraw.ImageDraw, v: View, world: Any, state: dict[str, Any] | None,
            tasks: list[str], colour: dict[str, tuple[int, int, int]]) -> None:
    d.rectangle([0, 0, v.size[0], v.header - 4], fill=(255, 255, 250))
    d.line([0, v.header - 4, v.size[0], v.header - 4], fill=(200, 200, 200))
    top = f"t = {world.time:6.1f} s"
    marks = [text for t, text in getattr(world, "marks", []) if 0 <= world.time - t < MARK_FOR]
    _text(d, (8, 4), top, (0, 0, 0), 15, box=False)
    if marks:
        _text(d, (130, 4), "DISTURBANCE: " + "; ".join(marks), palette.ALERT, 15)
    for ev in world.safety_events[-1:]:
        _text(d, (480, 4), f"SAFETY: {ev.detail} at {ev.time:.2f}s", palette.SAFETY, 13)
    goals = (state or {}).get("goals", {})
    calls = (state or {}).get("calls", {})
    goal_texts = (state or {}).get("goal_texts", {})
    for i, t in enumerate(tasks):
        s = state["tasks"][t] if state else {}
        status = str(s.get("status", ""))
        mark = "done" if goals.get(t) else "running" if status == "idle" else status
        if s.get("status") == "running" and not goals.get(t) and s.get("holds"):
            mark += " with " + ", ".join(_resource(r) for r in s["holds"])
        elif s.get("status") == "waiting":
            mark += " for " + ", ".join(_resource(r) for r in s["need"])
        goal = goal_texts.get(t, "")
        line = f"{t} {calls.get(t, '')}: {mark}" + (f"   goal: {goal}" if goal else "")
        _text(d, (8, 4 + LINE * (i + 1)), line, colour[t], 13, box=False)
    if marks:
        d.rectangle([1, 1, v.size[0] - 2, v.size[1] - 2], outline=palette.ALERT, width=3)


LOCK = "'$agent'"          # the agent-wide lock of programs with no resource types


def _resource(r: str) -> str:
    return "the agent-wide lock" if r == LOCK else r


@dataclass
class Recorder:
    """Frames every 1/fps simulated seconds; :meth:`save` writes the GIF played at
    ``speed`` times real time."""

    fps: float = 5.0
    speed: float = 2.0
    view: View | None = None
    frames: list[Image.Image] = field(default_factory=list)
    next_time: float = 0.0

    def maybe(self, world: Any, state: dict[str, Any]) -> None:
        if world.time + 1e-9 >= self.next_time:
            self.next_time += 1.0 / self.fps
            if self.view is None:
                self.view = view_for(world, len(state.get("tasks", {})))
            self.frames.append(frame(world, state, self.view).quantize(
                64, method=Image.Quantize.FASTOCTREE))

    def save(self, path: str, progress: IO[str] | None = None) -> None:
        """Write the GIF; ``progress`` (a terminal) is told how far it has got."""
        if not self.frames:
            return
        ms = int(round(1000.0 / (self.fps * self.speed)))
        total = len(self.frames)

        def rest() -> Iterator[Image.Image]:
            for i, f in enumerate(self.frames[1:], start=2):
                if progress is not None and (i % 25 == 0 or i == total):
                    progress.write(f"\rwriting {path}: frame {i}/{total}")
                    progress.flush()
                yield f
            if progress is not None:
                progress.write("\n")
        self.frames[0].save(path, save_all=True, append_images=rest(), duration=ms,
                            loop=0, optimize=False)
