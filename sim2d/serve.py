"""The two-arm world as a robot on an MQTT broker: ``python -m sim2d.serve``.

The world runs in its own process at ``--speed`` simulated seconds per wall second (1 =
real time), publishes percept batches (``{"t": ..., "percepts": [...]}``, the percept
script shape) on ``teleor/robot/ROBOT/percepts`` at the sensor's rate, and obeys the
controls (``start(A)``, ``stop(A)``, ``modify(Old, New)``, ``do(A)``) that arrive on
``teleor/robot/ROBOT/controls`` through the same :class:`~sim2d.interface.SimRobot` that
``teleor run`` uses.  With ``--lockstep`` (and ``--agent``) it waits, after each batch,
for every agent's answer (its controls, then an ``ack``), so the run is ``teleor run``'s
run, step for step, as fast as the agents answer.  Its retained ``state`` topic carries the stacks, the arms and the
safety record, updated twice a simulated second and at exit.

**Fail-safe**: the robot follows the presence records of the agents that control it (those
given with ``--agent``, otherwise every agent that has sent it a control); when one goes
offline (its last will: the process died or lost the network, or a clean shutdown) the
action of every arm whose last control came from that agent is stopped at once (two agents
may drive one arm each).  With ``--agent``, controls from any other sender are
refused.  docs/messaging.md describes the topics.
"""

from __future__ import annotations

import argparse
import json
import queue
import signal
import sys
import threading
import time
from typing import Any, assert_never

from teleor.logic.terms import Atom, Struct, deref, term_text
from teleor.net.address import Address, AddressError, Topics, robot_name
from teleor.net.mqtt import Broker, BrokerError, Link, Presence, presence_record
from teleor.net.wire import (Seen, WireAck, WireControl, WireError, bare_parser, decode_control,
                             encode_percepts)
from teleor.runtime.controls import ControlKind

from sim2d.interface import SimRobot, towers
from sim2d.options import PROFILES
from sim2d.percepts import Sensor
from sim2d.scenarios import SCENARIOS, load_layout
from sim2d.world import DT, LayoutError, World


class Served:
    """The world, its sensor and robot interface, and the broker link."""

    def __init__(self, world: World, sensor: Sensor, robot: str, link_broker: Broker,
                 topics: Topics, agents: list[str] | None = None, speed: float = 1.0,
                 log: Any = sys.stderr, lockstep: bool = False,
                 lockstep_timeout: float = 5.0) -> None:
        self.world = world
        self.sensor = sensor
        self.sim = SimRobot(world, sensor.profile)
        self.name = robot
        self.topics = topics
        self.speed = speed
        self.log = log
        self.fixed = agents is not None
        self.controllers: set[str] = set(agents or [])
        self.owner: dict[str, str] = {}     # arm -> the agent whose control it obeys
        self.lockstep = lockstep
        self.lockstep_timeout = lockstep_timeout
        self._awaiting: set[str] = set()
        self._await_t = 0.0
        self.late = 0
        self.parse = bare_parser()
        self.seen = Seen()
        self.controls: queue.Queue[WireControl | WireAck | str] = queue.Queue()
        self.applied = 0
        self.refused = 0
        self.failsafes: list[str] = []
        self.stop = threading.Event()
        self.presence = Presence(topics)
        self.presence.listeners.append(self._presence)
        me = topics.robot(robot, "presence")
        self.link = Link(f"robot:{robot}", link_broker,
                         will=(me, presence_record(f"robot:{robot}", False, "connection lost")),
                         online=(me, presence_record(f"robot:{robot}", True)))
        self.link.subscribe(topics.robot(robot, "controls"), self._control)
        self.link.subscribe(topics.all_presence(), self.presence.on_record)

    def say(self, text: str) -> None:
        print(f"sim2d serve {self.name}: {text}", file=self.log, flush=True)

    # -- network thread: queue for the world's thread
    def _control(self, topic: str, payload: bytes) -> None:
        try:
            c = decode_control(payload, self.parse)
        except WireError as err:
            self.say(f"warning: {topic}: {err.message} [{err.code}]")
            return
        if not self.seen.first(c.id):
            return
        self.controls.put(c)

    def _presence(self, address: str, online: bool, reason: str) -> None:
        if not online:
            self.controls.put(address)      # a fail-safe check, in the world's thread

    # -- the world's thread
    def _apply(self, item: WireControl | WireAck | str) -> None:
        w = self.world
        if isinstance(item, str):
            arms = sorted(a for a, owner in self.owner.items() if owner == item)
            if item in self.controllers and any(w.arms[a].action is not None or w.arms[a].moving
                                                for a in arms):
                for a in arms:
                    w.arms[a].stop()
                why = (f"fail-safe: agent {item} went offline; every action of "
                       f"{', '.join(arms)} stopped")
                w.note(why)
                self.failsafes.append(why)
                self.say(why)
            elif item in self.controllers:
                self.failsafes.append(f"fail-safe: agent {item} went offline (arms idle)")
            return
        sender = str(item.sender)
        if isinstance(item, WireAck):
            if item.t >= self._await_t - 1e-9:
                self._awaiting.discard(sender)
            return
        if self.fixed and sender not in self.controllers:
            self.refused += 1
            self.say(f"warning: control from {sender} refused: it is not one of --agent "
                     f"{', '.join(sorted(self.controllers))}")
            return
        self.controllers.add(sender)
        self.applied += 1
        act = deref(item.action)
        if type(act) is Struct and act.args and type(deref(act.args[0])) is Atom:
            arm = deref(act.args[0]).name      # type: ignore[union-attr]
            if arm in w.arms:
                self.owner[arm] = sender
        match item.kind:                    # the wire's control kinds (teleor.net.wire)
            case ControlKind.START:
                self.sim.start(item.action)
            case ControlKind.STOP:
                self.sim.stop(item.action)
            case ControlKind.MODIFY:
                assert item.old is not None
                self.sim.modify(item.old, item.action)
            case ControlKind.DO:
                self.sim.do(item.action)
            case ControlKind.REDO:          # not on the wire: a redo is sent as stop, start
                self.sim.stop(item.action)
                self.sim.start(item.action)
            case _:
                assert_never(item.kind)

    def state(self) -> dict[str, Any]:
        w = self.world
        return {"t": round(w.time, 3), "towers": towers(w),
                "arms": {n: {"held": a.held, "action": None if a.action is None else
                             list(map(str, a.action))} for n, a in w.arms.items()},
                "safety": [f"t={e.time:.2f}s {e.kind}: {e.detail}" for e in w.safety_events],
                "notes": [f"t={t:.2f}s {n}" for t, n in w.notes],
                "controls": self.applied, "refused": self.refused,
                "failsafes": list(self.failsafes)}

    def publish_state(self) -> None:
        self.link.publish(self.topics.robot(self.name, "state"),
                          json.dumps(self.state()).encode(), retain=True)

    def _await_answers(self) -> None:
        """Lockstep: wait until every agent of --agent has acknowledged the batch just
        published (its controls arrive before its ack), applying what arrives."""
        self._awaiting = {a for a in self.controllers if self.presence.online(a) is True}
        self._await_t = round(self.world.time, 6)     # as the batch says it
        end = time.monotonic() + self.lockstep_timeout
        while self._awaiting and not self.stop.is_set():
            left = end - time.monotonic()
            if left <= 0:
                self.late += 1
                if self.late <= 3:
                    self.say(f"warning: no answer from {', '.join(sorted(self._awaiting))} "
                             f"to the batch of t={self._await_t:.2f} s within "
                             f"{self.lockstep_timeout:g} s; going on")
                self._awaiting.clear()
                break
            try:
                self._apply(self.controls.get(timeout=min(left, 0.05)))
            except queue.Empty:
                pass

    def _step(self) -> None:
        while True:
            try:
                self._apply(self.controls.get_nowait())
            except queue.Empty:
                break
        w = self.world
        w.step()
        batch = self.sensor.poll()
        if batch is not None:
            self.link.publish(self.topics.robot(self.name, "percepts"),
                              encode_percepts(w.time, [term_text(f) for f in batch]))
            if self.lockstep:
                self._await_answers()

    def run(self, max_sim_time: float | None = None) -> None:
        """Real time times --speed; or, in lockstep, as fast as the agents answer."""
        if self.lockstep:
            waiting = sorted(self.controllers)
            self.say(f"lockstep: waiting for {', '.join(waiting)} to be online")
            while not self.stop.is_set() and any(self.presence.online(a) is not True
                                                 for a in waiting):
                self.stop.wait(0.02)
        t0 = time.monotonic()
        next_state = 0.0
        w = self.world
        while not self.stop.is_set():
            if max_sim_time is not None and w.time >= max_sim_time:
                break
            target = float("inf") if self.lockstep else (time.monotonic() - t0) * self.speed
            n = 0
            while w.time + DT <= target and not self.stop.is_set() and n < 240:
                self._step()
                n += 1
                if w.time >= next_state:
                    self.publish_state()
                    next_state = w.time + 0.5
            if not self.lockstep:
                ahead = (w.time + DT - (time.monotonic() - t0) * self.speed) / self.speed
                if ahead > 0:
                    self.stop.wait(min(ahead, 0.02))
        self.publish_state()


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--broker", default="mqtt://127.0.0.1:1883", metavar="URL")
    p.add_argument("--robot", required=True, metavar="NAME",
                   help="the robot's name: its topics are teleor/robot/NAME/...")
    p.add_argument("--layout", metavar="FILE.json", help="the blocks (docs/sim.md)")
    p.add_argument("--scenario", choices=sorted(SCENARIOS), default="demo",
                   help="the named layout used without --layout (default demo)")
    p.add_argument("--profile", choices=PROFILES, default="paper")
    p.add_argument("--rate", type=float, default=10.0, help="percept batches per simulated s")
    p.add_argument("--speed", type=float, default=1.0,
                   help="simulated seconds per wall second (default 1: real time)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--agent", action="append", metavar="NAME@HOST",
                   help="the agent(s) allowed to control this robot (default: any; each "
                        "one that sends a control is watched for the fail-safe)")
    p.add_argument("--lockstep", action="store_true",
                   help="after each percept batch, wait until every --agent has answered it "
                        "(its controls, then an ack) before the world steps on: the run is "
                        "then the same as `teleor run`'s, as fast as the agents answer")
    p.add_argument("--lockstep-timeout", type=float, default=5.0, metavar="S",
                   help="in lockstep, go on after S wall seconds without an answer")
    p.add_argument("--max-sim-time", type=float, metavar="S")
    p.add_argument("--convention", choices=("all", "updates"), default="all",
                   help="with --broker pedro://: the percept convention of TeleoR 1.0's "
                        "robot interface the agents asked for (start_agent(Robot, all | "
                        "updates)); default all")
    p.add_argument("--state-file", metavar="FILE.json",
                   help="with --broker pedro://: keep the world's state (stacks, arms, the "
                        "safety record) in FILE.json")
    p.add_argument("--topic-root", default="teleor")
    p.add_argument("--username")
    p.add_argument("--password")
    p.add_argument("--cafile")
    p.add_argument("--certfile")
    p.add_argument("--keyfile")
    p.add_argument("--tls-insecure", action="store_true")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m sim2d.serve",
                                 description="Run the two-arm world as robot NAME on an MQTT "
                                             "broker (docs/messaging.md).")
    add_arguments(ap)
    args = ap.parse_args(argv)

    def fail(msg: str) -> int:
        print(f"sim2d serve: error: {msg}", file=sys.stderr)
        return 2
    try:
        name = robot_name(args.robot)
        agents = [str(Address.parse(a)) for a in args.agent] if args.agent else None
        pedro = args.broker.startswith("pedro://")   # TeleoR 1.0's robot interface
        broker = None if pedro else Broker.parse(args.broker, args.username, args.password,
                                                 args.cafile, args.certfile, args.keyfile,
                                                 args.tls_insecure)
        layout = load_layout(args.layout) if args.layout else SCENARIOS[args.scenario].layout
        world = World(layout, seed=args.seed)
    except (AddressError, BrokerError, LayoutError, ValueError) as err:
        return fail(str(err))
    except Exception as err:   # a DiagnosticError from the layout file
        from teleor.diagnostics import DiagnosticError, render_text
        if not isinstance(err, DiagnosticError):
            raise
        for diag in err.diagnostics:
            print(render_text(diag, None), file=sys.stderr)
        return 2
    if args.speed <= 0 or args.rate <= 0:
        return fail("--speed and --rate must be positive")
    if args.lockstep and not agents:
        return fail("--lockstep needs --agent: the agents whose answers to wait for")
    sensor = Sensor(world, args.profile, rate=args.rate, seed=args.seed)
    if broker is None:
        from sim2d import pedro_robot
        return pedro_robot.serve(args, world, sensor, name)
    served = Served(world, sensor, name, broker, Topics(args.topic_root), agents, args.speed,
                    lockstep=args.lockstep, lockstep_timeout=args.lockstep_timeout)
    try:
        served.link.start()
    except BrokerError as err:
        return fail(str(err))
    signal.signal(signal.SIGTERM, lambda *_: served.stop.set())
    signal.signal(signal.SIGINT, lambda *_: served.stop.set())
    print(f"sim2d serve {name}: online at {broker.url()} ({args.profile} profile, "
          + ("lockstep with " + ", ".join(agents or []) if args.lockstep else
             f"speed {args.speed:g}") + ")", flush=True)
    served.run(args.max_sim_time)
    st = served.state()
    served.link.stop(last=(Topics(args.topic_root).robot(name, "presence"),
                           presence_record(f"robot:{name}", False, "shut down")))
    stacks = "   ".join(f"{t}: " + (" ".join(str(s) for s in st_) or "-")
                        for t, st_ in st["towers"].items())
    print(f"sim2d serve {name}: stopped at t={st['t']:.1f} s; {st['controls']} controls; "
          f"stacks (top first): {stacks}; "
          f"{'SAFETY: ' + str(len(st['safety'])) + ' violation(s)' if st['safety'] else 'safe'}",
          flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
