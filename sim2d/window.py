"""A live window onto a run (``teleor run --view``): pygame, the optional ``view`` extra.

The window shows the same frames as ``--record`` and paces the run to real time (``--speed
X``: X times real time).  Closing
it ends the run's display, not the run.
"""

from __future__ import annotations

import time as wall
from typing import TYPE_CHECKING

import pygame

from sim2d.render import View, frame, view_for

if TYPE_CHECKING:
    from sim2d.interface import SimRun


class Window:
    def __init__(self, speed: float = 1.0) -> None:
        pygame.init()
        self.speed = speed
        self.view: View | None = None
        self.screen: pygame.Surface | None = None
        self.open = True
        self.start_wall = wall.perf_counter()
        self.start_sim: float | None = None

    def show(self, run: "SimRun") -> None:
        if not self.open:
            return
        from sim2d.interface import state_json
        for ev in pygame.event.get():
            if ev.type == pygame.QUIT:
                self.close()
                return
        if self.start_sim is None:
            self.start_sim = run.world.time
        ahead = (run.world.time - self.start_sim) / self.speed - (wall.perf_counter()
                                                                   - self.start_wall)
        if ahead > 0:
            wall.sleep(ahead)
        if self.view is None or self.screen is None:
            self.view = view_for(run.world, len(run.tasks))
            self.screen = pygame.display.set_mode(self.view.size)
            pygame.display.set_caption(f"teleor: {run.world.kind} world")
        img = frame(run.world, state_json(run), self.view)
        surf = pygame.image.fromstring(img.tobytes(), img.size, "RGB")
        self.screen.blit(surf, (0, 0))
        pygame.display.flip()

    def close(self) -> None:
        if self.open:
            self.open = False
            pygame.quit()
