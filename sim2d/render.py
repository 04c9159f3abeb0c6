"""Frames of the world (Pillow): tables, blocks, arms, and who holds which resource.

:class:`Recorder` takes a frame every ``1/fps`` simulated seconds and writes an animated GIF.
Each arm and table is labelled with the task that holds it (in that task's colour) and
the tasks waiting for it.  Renderers only read the world and the agent's state.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import IO, Any, Iterator

from PIL import Image, ImageDraw, ImageFont

from sim2d.arm import FINGER, HALF_W
from sim2d.world import BASE, FLOOR_Y, TABLE_THICK, TABLES, World

TASK_COLOURS = [(214, 39, 40), (31, 119, 180), (44, 160, 44), (148, 103, 189),
                (255, 127, 14), (140, 86, 75)]
BLOCK_COLOURS = [(238, 200, 120), (170, 210, 230), (200, 230, 170), (235, 180, 200),
                 (210, 200, 240), (240, 220, 160), (190, 220, 210), (230, 190, 160),
                 (200, 200, 200), (250, 240, 190)]


@dataclass
class View:
    scale: float = 2.0
    x0: float = -200.0
    x1: float = 200.0
    y0: float = FLOOR_Y - 6.0
    y1: float = 160.0
    header: int = 44

    @property
    def size(self) -> tuple[int, int]:
        return (int((self.x1 - self.x0) * self.scale),
                int((self.y1 - self.y0) * self.scale) + self.header)

    def px(self, x: float, y: float) -> tuple[float, float]:
        return ((x - self.x0) * self.scale, self.header + (self.y1 - y) * self.scale)


def frame(world: World, state: dict[str, Any] | None = None, view: View | None = None) -> Image.Image:
    """One picture of the world; ``state`` is :func:`sim2d.interface.state_json`."""
    v = view or View()
    img = Image.new("RGB", v.size, (250, 250, 247))
    d = ImageDraw.Draw(img)
    font = ImageFont.load_default()
    tasks = sorted((state or {}).get("tasks", {}))
    colour = {t: TASK_COLOURS[i % len(TASK_COLOURS)] for i, t in enumerate(tasks)}
    holder: dict[str, str] = {}
    waiters: dict[str, list[str]] = {}
    for t, s in (state or {}).get("tasks", {}).items():
        for r in s["holds"]:
            holder[r] = t
        if s["status"] == "waiting":
            for r in s["need"]:
                waiters.setdefault(r, []).append(t)

    def label(r: str) -> tuple[str, tuple[int, int, int]]:
        who = holder.get(r)
        text = f"{r}: {who}" if who else r
        if waiters.get(r):
            text += " (" + ", ".join(waiters[r]) + " wait)"
        return text, colour.get(who, (90, 90, 90)) if who else (90, 90, 90)

    # floor and tables
    d.line([v.px(v.x0, FLOOR_Y), v.px(v.x1, FLOOR_Y)], fill=(120, 120, 120), width=2)
    for t in TABLES.values():
        a, b = v.px(t.left, 0.0), v.px(t.right, -TABLE_THICK)
        d.rectangle([a, b], fill=(160, 120, 80))
        for lx in (t.left + 2, t.right - 3):
            d.rectangle([v.px(lx, -TABLE_THICK), v.px(lx + 1, FLOOR_Y)], fill=(130, 95, 60))
        text, col = label(t.name)
        d.text(v.px(t.x - len(text) * 1.5, FLOOR_Y + 10), text, fill=col, font=font)
    # blocks
    for lab, blk in sorted(world.blocks.items()):
        pts = [v.px(p.x, p.y) for p in
               (blk.body.local_to_world(c) for c in blk.shape.get_vertices())]
        d.polygon(pts, fill=BLOCK_COLOURS[(lab - 1) % len(BLOCK_COLOURS)], outline=(60, 60, 60))
        cx, cy = v.px(blk.x, blk.y)
        d.text((cx - 3 * len(str(lab)), cy - 6), str(lab), fill=(0, 0, 0), font=font)
    # arms
    for name, arm in world.arms.items():
        who = holder.get(name)
        col = colour.get(who, (110, 110, 110)) if who else (110, 110, 110)
        for p, q in arm.links():
            d.line([v.px(*p), v.px(*q)], fill=col, width=5)
        bx, by = BASE[name]
        d.rectangle([v.px(bx - 5, by), v.px(bx + 5, FLOOR_Y)], fill=(150, 150, 150))
        d.ellipse([v.px(bx - 4, by + 4), v.px(bx + 4, by - 4)], fill=(60, 60, 60))
        x, y = arm.x, arm.y
        d.rectangle([v.px(x - HALF_W, y + 2), v.px(x + HALF_W, y)], fill=col)
        d.rectangle([v.px(x - HALF_W, y), v.px(x - HALF_W + 1, y - FINGER)], fill=col)
        d.rectangle([v.px(x + HALF_W - 1, y), v.px(x + HALF_W, y - FINGER)], fill=col)
        text, tcol = label(name)
        d.text(v.px(bx - 5 if bx < 0 else bx + 5 - len(text) * 2.4, by + 16), text,
               fill=tcol, font=font)
    # header: time and each task's status
    d.text((6, 4), f"t = {world.time:6.1f} s", fill=(0, 0, 0), font=font)
    goals = (state or {}).get("goals", {})
    for i, t in enumerate(tasks):
        s = state["tasks"][t] if state else {}
        mark = "goal holds" if goals.get(t) else s.get("status", "")
        if s.get("status") == "running":
            mark += " with " + ", ".join(s["holds"])
        elif s.get("status") == "waiting":
            mark += " for " + ", ".join(s["need"])
        d.text((110 + (i // 3) * 300, 4 + (i % 3) * 13), f"{t}: {mark}", fill=colour[t],
               font=font)
    for i, ev in enumerate(world.safety_events[-1:]):
        d.text((420, 4 + 13 * i), f"SAFETY: {ev.detail} at {ev.time:.2f}s", fill=(200, 0, 0),
               font=font)
    return img


@dataclass
class Recorder:
    """Frames every 1/fps simulated seconds; :meth:`save` writes the GIF played at
    ``speed`` times real time."""

    fps: float = 5.0
    speed: float = 2.0
    view: View = field(default_factory=View)
    frames: list[Image.Image] = field(default_factory=list)
    next_time: float = 0.0

    def maybe(self, world: World, state: dict[str, Any]) -> None:
        if world.time + 1e-9 >= self.next_time:
            self.next_time += 1.0 / self.fps
            self.frames.append(frame(world, state, self.view).quantize(64))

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
