"""A sim2d world as a robot on a Pedro router: ``sim2d serve --broker pedro://HOST:PORT``.

It speaks TeleoR 1.0's robot-interface protocol (:mod:`teleor.net.robot1`), so TeleoR 1.0
itself, or a teleor agent with ``--robot pedro:NAME``, can run a program in the world:

- it registers the robot's name with the router;
- an agent's ``initialise_`` (from its ``percepts`` thread) makes it a percept target: it
  is sent the world's percepts at once and then at the sensor's rate, in the convention
  ``--convention`` names (``all``: the whole set each time it changes; ``updates``: the
  changes, ``f_(Old)`` and ``r_(New)``);
- ``actions(Task, List)`` from an agent is that task's whole action list: compared with
  the task's last one it is the stops, modifications and starts of
  :func:`teleor.runtime.controls.compute_controls` (an action is the same action while its
  name and arm stay), applied through the same :class:`~sim2d.interface.SimRobot` as
  ``teleor run``;
- ``finish`` from an agent, its ``teleor_presence(..., offline)``, or its silence after
  announcing itself, is the fail-safe: every arm whose last control came from that agent
  stops (a world note, the state's ``failsafes``);
- anything else an agent sends (a TeleoR 1.0 program's ``locked_resources(...)``,
  ``task_data(...)``) is a note, once per kind, and is otherwise ignored.

The world's state (stacks, arms, the safety record, notes, fail-safes) is written to
``--state-file`` as JSON twice a simulated second and at exit; the summary line at exit
is the MQTT robot's.
"""

from __future__ import annotations

import argparse
import json
import os
import queue
import signal
import sys
import threading
import time
from typing import Any

from teleor.logic import prolog_text as P
from teleor.logic.terms import Atom, Struct, Term, deref, term_text
from teleor.net import robot1
from teleor.net.address import Address
from teleor.net.pedro import (HEARTBEAT, LAPSE, PRESENCE, PRESENCE_ROCK, PRESENCE_THREAD,
                              Closed, Connection, Router)
from teleor.net.transport import TransportError
from teleor.runtime.controls import ControlKind, action_key, compute_controls

from sim2d.interface import SimRobot, towers
from sim2d.percepts import Sensor
from sim2d.world import DT


class PedroServed:
    """The world, its sensor and robot interface, and the Pedro connection."""

    def __init__(self, world: Any, sensor: Sensor, name: str, router: Router,
                 convention: str = "all", speed: float = 1.0, log: Any = sys.stderr,
                 state_file: str | None = None) -> None:
        self.world = world
        self.sensor = sensor
        self.sim = SimRobot(world, sensor.profile)
        self.name = name
        self.router = router
        self.convention = convention
        self.speed = speed
        self.log = log
        self.state_file = state_file
        self.stop = threading.Event()
        self.inbox: queue.Queue[tuple[str, str, Term]] = queue.Queue()
        self.targets: dict[str, list[Term] | None] = {}   # percepts thread -> last sent
        self.lists: dict[tuple[str, str], list[Term]] = {}   # (agent, task) -> its actions
        self.owner: dict[str, str] = {}      # arm -> the agent whose control it obeys
        self.peers: dict[str, float] = {}    # agents that announced themselves -> last seen
        self.applied = 0
        self.failsafes: list[str] = []
        self.ignored: set[str] = set()
        self.facts: list[Term] = []
        self.conn: Connection | None = None
        self.me = name

    def say(self, text: str) -> None:
        print(f"sim2d serve {self.name}: {text}", file=self.log, flush=True)

    # -- the connection (the reader's thread: queue for the world's)
    def connect(self, timeout: float = 10.0) -> None:
        conn = Connection(self.router, self._line, self._fault, self._lost, 1 << 20, timeout)
        if conn.ask(f"register({P.write(Atom(self.name))})", timeout) != 1:
            conn.close()
            raise TransportError(f"the Pedro router at {self.router.url()} refused the name "
                                 f"`{self.name}`: another process on this host has it")
        self.me = str(Address(self.name, conn.local_ip))
        conn.ask(f"subscribe({PRESENCE}(_, _), true, {PRESENCE_ROCK})", timeout)
        self.conn = conn
        self._announce("online")

    def _announce(self, state: str) -> None:
        if self.conn is not None:
            try:
                self.conn.request(P.write(Struct(PRESENCE, (Atom(self.me), Atom(state)))),
                                  lambda n: None)
            except Closed:
                pass

    def _fault(self, code: str, message: str) -> None:
        self.say(f"warning: pedro: {message} [{code}]")

    def _lost(self, why: str) -> None:
        self.say(f"the router went away ({why}); stopping")
        self.stop.set()

    def _line(self, rock: int, text: str) -> None:
        try:
            t = P.from_wire(P.read(text))
        except P.PrologSyntaxError as err:
            self._fault("net-unparsable", f"`{text[:80]}` is not a term: {err}")
            return
        t = deref(t)
        if rock == PRESENCE_ROCK:
            if isinstance(t, Struct) and t.name == PRESENCE and len(t.args) == 2:
                who, state = deref(t.args[0]), deref(t.args[1])
                if isinstance(who, Atom) and isinstance(state, Atom) and who.name != self.me:
                    self.inbox.put(("presence", who.name, state))
            return
        if rock != 0 or not isinstance(t, Struct) or t.name != "p2pmsg" or len(t.args) != 3:
            return
        sender = deref(t.args[1])
        if not isinstance(sender, Atom) or P.handle_parts(sender.name) is None:
            self._fault("net-bad-field", f"`{text[:80]}`: the sender is not an address")
            return
        to = deref(t.args[0])
        parts = P.handle_parts(to.name) if isinstance(to, Atom) else None
        if parts is not None and parts[0] == PRESENCE_THREAD:   # a teleor agent's answer
            self.inbox.put(("presence", self._agent_of(sender.name), Atom("online")))
            return
        self.inbox.put(("message", sender.name, deref(t.args[2])))

    def send(self, to: str, msg: Term) -> None:
        if self.conn is None:
            return
        try:
            self.conn.request(f"p2pmsg({P.write(Atom(to))}, {P.write(Atom(self.me))}, "
                              f"{P.write(msg)})", lambda n: None)
        except (Closed, P.NotWritable):
            pass

    # -- the world's thread
    def _agent_of(self, handle: str) -> str:
        parts = P.handle_parts(handle)
        return handle if parts is None else f"{parts[1]}@{parts[2]}"

    def _take(self, kind: str, who: str, msg: Term) -> None:
        if kind == "presence":
            state = msg.name if isinstance(msg, Atom) else ""
            if state == "online":
                self.peers[who] = time.monotonic()
            else:
                self.peers.pop(who, None)
                self._failsafe(who, "went offline")
            return
        agent = self._agent_of(who)
        if agent in self.peers:
            self.peers[agent] = time.monotonic()
        m = deref(msg)
        if isinstance(m, Atom) and m.name == robot1.INITIALISE:
            parts = P.handle_parts(who)
            target = who if parts is not None and parts[0] is not None else \
                f"{robot1.PERCEPTS_THREAD}:{who}"
            self.targets[target] = None
            self._send_percepts(target)
            return
        if isinstance(m, Atom) and m.name == robot1.FINISH:
            self._failsafe(agent, "finished (its finish message)")
            return
        got = robot1.read_actions(m)
        if got is not None:
            self._actions(agent, got[0], got[1])
            return
        kind_of = f"{m.name}/{len(m.args)}" if isinstance(m, Struct) else term_text(m)
        if kind_of not in self.ignored:
            self.ignored.add(kind_of)
            note = (f"ignored `{term_text(m)}` from {agent}: this robot takes initialise_, "
                    f"actions(Task, List) and finish (messages like it are not noted again)")
            self.world.note(note)
            self.say(note)

    def _actions(self, agent: str, task: str, actions: list[Term]) -> None:
        key = (agent, task)
        old = self.lists.get(key, [])
        self.lists[key] = actions
        arms = set(self.world.arms) if hasattr(self.world, "arms") else set()
        res: dict[tuple[str, int], tuple[int, ...]] = {}
        for a in old + actions:
            d = deref(a)
            if isinstance(d, Struct) and d.args and isinstance(deref(d.args[0]), Atom) \
                    and deref(d.args[0]).name in arms:  # type: ignore[union-attr]
                res[action_key(d)] = (0,)
        for c in compute_controls(old, actions, resource_args=res):
            self.applied += 1
            act = deref(c.action)
            if isinstance(act, Struct) and act.args:
                arm = deref(act.args[0])
                if isinstance(arm, Atom) and arm.name in arms:
                    self.owner[arm.name] = agent
            match c.kind:
                case ControlKind.START | ControlKind.REDO:
                    self.sim.start(c.action)
                case ControlKind.STOP:
                    self.sim.stop(c.action)
                case ControlKind.MODIFY:
                    assert c.old is not None
                    self.sim.modify(c.old, c.action)
                case ControlKind.DO:
                    self.sim.do(c.action)

    def _failsafe(self, agent: str, why: str) -> None:
        for key in [k for k in self.lists if k[0] == agent]:
            del self.lists[key]
        self.targets = {t: v for t, v in self.targets.items() if self._agent_of(t) != agent}
        arms = sorted(a for a, o in self.owner.items() if o == agent)
        w = self.world
        busy = [a for a in arms if w.arms[a].action is not None or w.arms[a].moving]
        for a in arms:
            w.arms[a].stop()
            del self.owner[a]
        if busy:
            text = f"fail-safe: agent {agent} {why}; every action of {', '.join(arms)} stopped"
            w.note(text)
            self.failsafes.append(text)
            self.say(text)
        elif arms:
            self.failsafes.append(f"fail-safe: agent {agent} {why} (arms idle)")

    def _send_percepts(self, target: str) -> None:
        last = self.targets.get(target)
        msg: Term | None
        if self.convention == "all":
            same = last is not None and \
                [term_text(f) for f in last] == [term_text(f) for f in self.facts]
            msg = None if same else robot1.encode_all(self.facts)
        elif last is None:         # the first message: every percept, remembered
            msg = robot1.encode_updates([], self.facts) or robot1.encode_all([])
        else:
            msg = robot1.encode_updates(last, self.facts)
        self.targets[target] = list(self.facts)
        if msg is not None:
            self.send(target, msg)

    def state(self) -> dict[str, Any]:
        w = self.world
        return {"t": round(w.time, 3), "towers": towers(w),
                "arms": {n: {"held": a.held, "action": None if a.action is None else
                             list(map(str, a.action))}
                         for n, a in getattr(w, "arms", {}).items()},
                "safety": [f"t={e.time:.2f}s {e.kind}: {e.detail}" for e in w.safety_events],
                "notes": [f"t={t:.2f}s {n}" for t, n in w.notes],
                "controls": self.applied, "failsafes": list(self.failsafes),
                "agents": sorted({self._agent_of(t) for t in self.targets})}

    def write_state(self) -> None:
        if self.state_file is None:
            return
        tmp = f"{self.state_file}.tmp"
        with open(tmp, "w", encoding="utf-8") as f:
            json.dump(self.state(), f)
        os.replace(tmp, self.state_file)

    def run(self, max_sim_time: float | None = None) -> None:
        t0 = time.monotonic()
        next_state = 0.0
        next_beat = time.monotonic() + HEARTBEAT
        w = self.world
        while not self.stop.is_set():
            if max_sim_time is not None and w.time >= max_sim_time:
                break
            while True:
                try:
                    self._take(*self.inbox.get_nowait())
                except queue.Empty:
                    break
            now = time.monotonic()
            if now >= next_beat:
                next_beat = now + HEARTBEAT
                self._announce("online")
                for agent, seen in list(self.peers.items()):
                    if now - seen > LAPSE:
                        del self.peers[agent]
                        self._failsafe(agent, f"was silent for {LAPSE:g} s")
            target = (now - t0) * self.speed
            n = 0
            while w.time + DT <= target and n < 240:
                w.step()
                n += 1
                batch = self.sensor.poll()
                if batch is not None:
                    self.facts = list(batch)
                    for tgt in list(self.targets):
                        self._send_percepts(tgt)
                if w.time >= next_state:
                    self.write_state()
                    next_state = w.time + 0.5
            ahead = (w.time + DT - (time.monotonic() - t0) * self.speed) / self.speed
            if ahead > 0:
                self.stop.wait(min(ahead, 0.02))
        self.write_state()

    def close(self) -> None:
        if self.conn is not None:
            self._announce("offline")
            try:
                self.conn.ask(f"deregister({P.write(Atom(self.name))})", 2.0)
            except Closed:
                pass
            self.conn.close()


def serve(args: argparse.Namespace, world: Any, sensor: Sensor, name: str) -> int:
    """``sim2d serve`` with ``--broker pedro://...`` (called by sim2d.serve.main)."""
    def fail(msg: str) -> int:
        print(f"sim2d serve: error: {msg}", file=sys.stderr)
        return 2
    try:
        router = Router.parse(args.broker)
    except TransportError as err:
        return fail(str(err))
    if getattr(args, "lockstep", False):
        return fail("--lockstep needs an MQTT broker: TeleoR 1.0's robot-interface protocol "
                    "has no acknowledgements")
    served = PedroServed(world, sensor, name, router, getattr(args, "convention", "all"),
                         args.speed, state_file=getattr(args, "state_file", None))
    try:
        served.connect()
    except (OSError, TransportError) as err:
        return fail(str(err) if isinstance(err, TransportError) else
                    f"cannot connect to the Pedro router at {router.url()}: {err}")
    signal.signal(signal.SIGTERM, lambda *_: served.stop.set())
    signal.signal(signal.SIGINT, lambda *_: served.stop.set())
    print(f"sim2d serve {name}: online at {router.url()} as {served.me} ({sensor.profile} "
          f"profile, TeleoR 1.0's robot interface, `{served.convention}` percepts, speed "
          f"{args.speed:g})", flush=True)
    served.run(args.max_sim_time)
    st = served.state()
    served.close()
    stacks = "   ".join(f"{t}: " + (" ".join(str(s) for s in st_) or "-")
                        for t, st_ in st["towers"].items())
    print(f"sim2d serve {name}: stopped at t={st['t']:.1f} s; {st['controls']} controls; "
          f"stacks (top first): {stacks}; "
          f"{'SAFETY: ' + str(len(st['safety'])) + ' violation(s)' if st['safety'] else 'safe'}",
          flush=True)
    return 0

