"""``teleor run --web``: a run in the simulator watched (and, with ``--web-control``,
steered) from a browser.

:class:`WebRun` hooks a :class:`~sim2d.interface.SimRun`'s percept callback: it paces the
world to ``speed`` times real time (:class:`Pacer`), sends the hub a picture of the world
(the frame the GIF would hold, at most ``fps`` a second and only while a page watches), and
carries out the page's control requests between two steps of the world, on the run's own
thread (start and kill a task, deliver a message, pause and resume).  The trace events
reach the page through the hub, a sink of the run's driver (teleor.view.hub).
"""

from __future__ import annotations

import io
import queue
import time as wall
from concurrent.futures import Future
from typing import TYPE_CHECKING

from teleor.logic.terms import Term, term_text
from teleor.view.controls import Refused, Request
from teleor.view.hub import Hub

if TYPE_CHECKING:
    from sim2d.interface import SimRun
    from sim2d.render import View


class Pacer:
    """Keeps a run at ``speed`` times real time: :meth:`pace` sleeps while the world is
    ahead of the wall clock (a pause is left out of the reckoning)."""

    def __init__(self, speed: float) -> None:
        self.speed = speed
        self._start_wall: float | None = None
        self._start_sim = 0.0

    def pace(self, sim_time: float) -> None:
        if self._start_wall is None:
            self._start_wall, self._start_sim = wall.perf_counter(), sim_time
            return
        ahead = (sim_time - self._start_sim) / self.speed - (wall.perf_counter() - self._start_wall)
        if ahead > 0:
            wall.sleep(ahead)

    def restart(self, sim_time: float) -> None:
        """Pace from now on as if the run started here (after a pause)."""
        self._start_wall, self._start_sim = wall.perf_counter(), sim_time


class SimController:
    """The page's control requests, queued for the run's thread (teleor.view.controls)."""

    def __init__(self) -> None:
        self.requests: queue.Queue[tuple[Request, Future[str]]] = queue.Queue(maxsize=100)
        self.over = False               # the run has ended: nothing more can be done

    def submit(self, request: Request) -> "Future[str]":
        future: Future[str] = Future()
        if self.over:
            future.set_exception(Refused("the run is over"))
            return future
        try:
            self.requests.put_nowait((request, future))
        except queue.Full:
            future.set_exception(Refused("too many control requests are waiting; try again"))
        return future


class WebRun:
    """See the module's text."""

    def __init__(self, run: "SimRun", hub: Hub, speed: float, fps: float = 5.0,
                 controller: SimController | None = None) -> None:
        self.run = run
        self.hub = hub
        self.pacer = Pacer(speed)
        self.fps = fps
        self.controller = controller
        self.paused = False
        self._view: View | None = None
        self._last_frame = -1.0

    # -- the percept callback
    def on_percepts(self, run: "SimRun") -> None:
        self.service()
        while self.paused:
            wall.sleep(0.05)
            self.service()
        self.frame()
        self.pacer.pace(run.world.time)

    def frame(self, force: bool = False) -> None:
        """A picture of the world for the pages, if one watches and it is time."""
        now = wall.perf_counter()
        if not force and (self.hub.clients == 0 or now - self._last_frame < 1.0 / self.fps):
            return
        from sim2d.interface import state_json
        from sim2d.render import frame, view_for
        self._last_frame = now
        state = state_json(self.run)
        if self._view is None:
            self._view = view_for(self.run.world, len(state.get("calls", {})))
        img = frame(self.run.world, state, self._view)
        out = io.BytesIO()
        img.save(out, format="PNG", compress_level=1)
        self.hub.publish_frame(out.getvalue(), float(self.run.world.time), img.size)

    # -- controls
    def service(self) -> None:
        """Carry out the control requests waiting (on the run's thread)."""
        if self.controller is None:
            return
        while True:
            try:
                request, future = self.controller.requests.get_nowait()
            except queue.Empty:
                return
            try:
                future.set_result(self.do(request))
            except Refused as err:
                future.set_exception(err)

    def do(self, r: Request) -> str:
        from teleor.tasks import TaskSpecError, parse_message, parse_task
        run = self.run
        program = run.program
        t = f"at t = {run.world.time:.2f} s"
        try:
            if r.op == "start":
                taken = [n for n, _ in run.tasks]
                name, call = parse_task(program, r.text, f"task{len(taken) + 1}", run.source,
                                        taken)
                run.start_task(name, call)
                return f"started {name}: {term_text(call)} {t}"
            if r.op == "kill":
                if r.text not in run.live_tasks():
                    names = ", ".join(run.live_tasks()) or "none"
                    raise Refused(f"no task named {r.text} is running (tasks: {names})")
                run.kill_task(r.text)
                return f"killed {r.text} {t}"
            if r.op == "message":
                msg: Term = parse_message(program, r.text)
                sender: Term = parse_message(program, r.sender, "the sender")
                run.replay.message(msg, sender, run.world.time)
                return f"delivered {term_text(msg)} from {term_text(sender)} {t}"
            if r.op == "pause":
                self.paused = True
                self.frame(force=True)
                return f"the world is paused {t}"
            if r.op == "resume":
                if not self.paused:
                    raise Refused("the world is not paused")
                self.paused = False
                self.pacer.restart(run.world.time)
                return f"the world resumed {t}"
        except TaskSpecError as err:
            raise Refused(err.message) from None
        except ValueError as err:          # the driver's own refusals
            raise Refused(str(err)) from None
        raise Refused(f"unknown control `{r.op}`")


class WebSession:
    """``--web`` of ``teleor run``: the hub (a sink of the run's trace events), the server
    and, once the run exists, its :class:`WebRun`."""

    def __init__(self, address: tuple[str, int], control: bool, info: dict[str, object]) -> None:
        self.address = address
        self.controller = SimController() if control else None
        self.hub = Hub("live", info, self.controller)
        self.web: WebRun | None = None
        from teleor.view.server import ViewServer
        self.server = ViewServer(self.hub, *address)

    def start(self, run: "SimRun", speed: float) -> str:
        """Serve the page (OSError if the address cannot be had); the URL."""
        self.web = WebRun(run, self.hub, speed, controller=self.controller)
        return self.server.start()

    def wait_for_page(self) -> None:
        """Until a page has opened the view (``--web-wait``)."""
        while self.hub.clients == 0:
            wall.sleep(0.05)

    def on_percepts(self, run: "SimRun") -> None:
        if self.web is not None:
            self.web.on_percepts(run)

    def ended(self, linger: float | None, out: "io.TextIOBase | None" = None) -> None:
        """The run is over: the pages are told, and shown the last picture; serve them
        ``linger`` seconds more (None: until Ctrl-C), then stop."""
        import sys
        if self.web is not None:
            self.web.frame(force=True)
        if self.controller is not None:
            self.controller.over = True
            while not self.controller.requests.empty():
                _r, future = self.controller.requests.get_nowait()
                future.set_exception(Refused("the run is over"))
        self.hub.end()
        say = out if out is not None else sys.stdout
        try:
            if linger is None:
                print(f"the run is over; its page is still at {self.server.url} (Ctrl-C to "
                      f"stop)", file=say, flush=True)
                while True:
                    wall.sleep(3600)
            elif linger > 0:
                wall.sleep(linger)
        except KeyboardInterrupt:
            pass
        finally:
            self.server.stop()
