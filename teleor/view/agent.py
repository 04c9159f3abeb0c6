"""``teleor agent --web``: the browser view of an agent process (teleor.net.process).

:class:`AgentWeb` is the process's watcher: its hub takes every trace event the agent
writes, its server serves the page, and with ``--web-control`` the page's requests go to
the agent's own queue (the real-time agent's thread carries them out): start and kill a
task, deliver a message.  An agent process has no simulated world to pause.
"""

from __future__ import annotations

from concurrent.futures import Future
from typing import TYPE_CHECKING

from teleor.logic.terms import term_text
from teleor.view.controls import Refused, Request
from teleor.view.fold import JSON
from teleor.view.hub import Hub
from teleor.view.server import ViewServer

if TYPE_CHECKING:
    from teleor.net.process import AgentProcess


class AgentController:
    """The page's requests, handed to the agent's queue."""

    def __init__(self, path: str) -> None:
        self.path = path
        self.proc: AgentProcess | None = None

    def submit(self, request: Request) -> "Future[str]":
        future: Future[str] = Future()
        try:
            future.set_result(self._do(request))
        except Refused as err:
            future.set_exception(err)
        return future

    def _do(self, r: Request) -> str:
        from teleor.tasks import TaskSpecError, parse_message, parse_task
        proc = self.proc
        if proc is None:
            raise Refused("the agent has not started yet")
        agent = proc.agent
        names = list(agent.state())
        try:
            if r.op == "start":
                name, call = parse_task(proc.program, r.text, f"task{len(names) + 1}",
                                        self.path, names)
                agent.start_task(name, call)
                return f"started {name}: {term_text(call)}"
            if r.op == "kill":
                if r.text not in names:
                    raise Refused(f"no task named {r.text} is running (tasks: "
                                  f"{', '.join(names) or 'none'})")
                agent.kill_task(r.text)
                return f"killed {r.text}"
            if r.op == "message":
                msg = parse_message(proc.program, r.text)
                sender = parse_message(proc.program, r.sender, "the sender")
                agent.message(msg, sender)
                return f"delivered {term_text(msg)} from {term_text(sender)}"
        except TaskSpecError as err:
            raise Refused(err.message) from None
        raise Refused("an agent process drives no simulated world here: there is nothing "
                      "to pause or resume")


class AgentWeb:
    """The watcher of ``teleor agent --web`` (teleor.net.process.Watcher)."""

    def __init__(self, address: tuple[str, int], control: bool, info: JSON) -> None:
        self.controller = AgentController(str(info.get("program", ""))) if control else None
        self.hub = Hub("live", info, self.controller)
        self.server = ViewServer(self.hub, *address)

    def emit(self, event: JSON) -> None:
        self.hub.publish(event)

    def attach(self, proc: "AgentProcess") -> str:
        if self.controller is not None:
            self.controller.proc = proc
        try:
            url = self.server.start()
        except OSError as err:
            raise OSError(f"--web {self.server.host}:{self.server.port}: cannot serve the "
                          f"page there: {err}") from None
        return f"the live view is at {url}" + (
            " (controls on: --web-control)" if self.controller is not None else "")

    def close(self) -> None:
        self.hub.end()
        self.server.stop()
