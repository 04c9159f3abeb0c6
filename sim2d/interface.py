"""The simulator as a robot: teleor's RobotInterface over the world, and the run loop.

:class:`SimRobot` turns controls into arm motions: in the ``paper`` profile
``pickup(Arm, Block, Table)`` and ``putdown(Arm, Loc, Table)``; in the ``teleor1`` profile
``pickup(Arm, Block, Table)``, ``put_on_table(Arm, Table)`` and ``put_on_block(Arm, Block,
Table)``.  :class:`SimRun` drives the multi-task agent on the simulated clock: the world
steps at 120 Hz, the sensor delivers a percept batch at its rate, each batch is one
BeliefStore update and one round of every task, and the round's controls go straight to
the arms.  Disturbances happen at their times.  Everything is seeded, so a run is
repeatable event for event.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Any, Callable

from teleor.logic.terms import Atom, Struct, Term, deref, term_text
from teleor.runtime.evaluator import Program
from teleor.runtime.replay import AgentReplay, ScriptLine
from teleor.runtime.trace import TraceSink

from sim2d.percepts import Sensor
from sim2d.world import ARM_NAMES, TABLE_NAMES, World

ACTIONS = {
    "paper": {("pickup", 3), ("putdown", 3)},
    "teleor1": {("pickup", 3), ("put_on_table", 2), ("put_on_block", 3)},
}


def _plain(t: Term) -> object:
    t = deref(t)
    if type(t) is Atom:
        return t.name
    if isinstance(t, int) and not isinstance(t, bool):
        return t
    return term_text(t)


class SimRobot:
    """Controls to arm motions.  Actions the profile does not know are noted, not lost."""

    def __init__(self, world: World, profile: str = "paper") -> None:
        self.world = world
        self.profile = profile
        self.sent: list[str] = []

    def _decode(self, action: Term) -> tuple[str, str, object, str] | None:
        a = deref(action)
        if type(a) is not Struct or (a.name, len(a.args)) not in ACTIONS[self.profile]:
            self.world.note(f"the {self.profile} profile has no action `{term_text(a)}`")
            return None
        args = [_plain(x) for x in a.args]
        arm = args[0]
        if arm not in ARM_NAMES:
            self.world.note(f"`{term_text(a)}`: there is no arm {arm}")
            return None
        if a.name == "pickup":
            return (str(arm), "pickup", args[1], str(args[2]))
        if a.name == "putdown":
            return (str(arm), "put", args[1], str(args[2]))
        if a.name == "put_on_table":
            return (str(arm), "put", args[1], str(args[1]))
        return (str(arm), "put", args[1], str(args[2]))     # put_on_block

    def start(self, action: Term) -> None:
        self.sent.append(f"start {term_text(action)}")
        d = self._decode(action)
        if d is not None:
            self.world.arms[d[0]].start(d[1], d[2], d[3])

    def stop(self, action: Term) -> None:
        self.sent.append(f"stop {term_text(action)}")
        d = self._decode(action)
        if d is not None:
            self.world.arms[d[0]].stop()

    def modify(self, old: Term, new: Term) -> None:
        self.sent.append(f"modify {term_text(old)} {term_text(new)}")
        d = self._decode(new)
        if d is not None:
            self.world.arms[d[0]].modify(d[1], d[2], d[3])

    def do(self, action: Term) -> None:
        self.sent.append(f"do {term_text(action)}")
        self.world.note(f"the {self.profile} profile has no discrete action "
                        f"`{term_text(action)}`")


_FACT = re.compile(r"^([a-z][A-Za-z0-9_]*)\((.*)\)$")
_cache: dict[str, Term] = {}


def fact_term(text: str) -> Term:
    """A percept fact's term (the sensor writes simple facts: atoms and integers)."""
    t = _cache.get(text)
    if t is None:
        m = _FACT.match(text)
        assert m is not None, text
        args: list[Term] = []
        for a in m.group(2).split(","):
            a = a.strip()
            args.append(int(a) if a.lstrip("-").isdigit() else Atom(a))
        t = _cache[text] = Struct(m.group(1), tuple(args))
    return t


# ---- disturbances
@dataclass(frozen=True)
class Disturbance:
    time: float
    kind: str        # "move" or "knock"
    block: int
    where: str = ""  # the table for "move"; "left"/"right" for "knock"

    def text(self) -> str:
        if self.kind == "move":
            return f"{self.time:g}: move {self.block} to {self.where}"
        return f"{self.time:g}: knock {self.block} {self.where}".rstrip()


_MOVE = re.compile(r"^\s*([0-9]+(?:\.[0-9]*)?)\s*:\s*move\s+([0-9]+)\s+to\s+([a-z0-9_]+)\s*$")
_KNOCK = re.compile(r"^\s*([0-9]+(?:\.[0-9]*)?)\s*:\s*knock\s+([0-9]+)(?:\s+(left|right))?\s*$")


def parse_disturbance(text: str) -> Disturbance:
    """``"T: move B to TABLE"`` or ``"T: knock B [left|right]"`` (docs/sim.md)."""
    m = _MOVE.match(text)
    if m:
        if m.group(3) not in TABLE_NAMES:
            raise ValueError(f"`{text}`: no table `{m.group(3)}` (tables: "
                             f"{', '.join(TABLE_NAMES)})")
        return Disturbance(float(m.group(1)), "move", int(m.group(2)), m.group(3))
    m = _KNOCK.match(text)
    if m:
        return Disturbance(float(m.group(1)), "knock", int(m.group(2)), m.group(3) or "right")
    raise ValueError(f"`{text}` is not a disturbance: write \"T: move B to TABLE\" or "
                     f"\"T: knock B [left|right]\"")


# ---- the run
@dataclass
class Summary:
    sim_time: float
    done: bool
    goals: dict[str, bool]
    failed: dict[str, str]
    waits: dict[str, int]
    safety: list[str]
    notes: list[str]
    towers: dict[str, list[list[int]]]
    wall_time: float = 0.0

    def reason(self) -> str:
        if self.done:
            return "every task's goal holds"
        why = [f"task {t} failed: {r}" for t, r in self.failed.items()]
        why += [f"task {t}'s goal does not hold" for t, ok in self.goals.items()
                if not ok and t not in self.failed]
        return "; ".join(why) or "not finished"


@dataclass
class SimRun:
    program: Program
    tasks: list[tuple[str, Term]]
    world: World
    sensor: Sensor
    sink: TraceSink
    disturbances: list[Disturbance] = field(default_factory=list)
    step7: bool = True
    monitor: bool = True
    on_percepts: Callable[["SimRun"], None] | None = None
    replay: AgentReplay = field(init=False)
    robot: SimRobot = field(init=False)
    waits: dict[str, int] = field(init=False, default_factory=dict)
    _status: dict[str, str] = field(init=False, default_factory=dict)
    _pending: list[Disturbance] = field(init=False)
    _notes_sent: int = field(init=False, default=0)
    _safety_sent: int = field(init=False, default=0)
    _line: int = field(init=False, default=0)

    def __post_init__(self) -> None:
        self.robot = SimRobot(self.world, self.sensor.profile)
        self.replay = AgentReplay(self.program, self.tasks, self.sink, step7=self.step7,
                                  robot=self.robot, monitor=self.monitor)
        self._pending = sorted(self.disturbances, key=lambda d: d.time)

    # -- what a user sees
    def goals(self) -> dict[str, bool]:
        """Each task's goal (its first rule) held in its last round."""
        out = {}
        for name, _ in self.tasks:
            r = self.replay.last.get(name)
            out[name] = bool(r is not None and r.error is None and r.stack
                             and r.stack[0].firing.rule == 0)
        return out

    def all_done(self) -> bool:
        goals = self.goals()
        return bool(goals) and all(goals.values()) and not any(
            a.held is not None or a.moving for a in self.world.arms.values())

    def holders(self) -> dict[str, str]:
        """resource -> the task holding it."""
        st = self.replay.agent.state()
        return {r: t for t, s in st.items() for r in s["holds"]}  # type: ignore[attr-defined]

    def awaited(self) -> dict[str, list[str]]:
        st = self.replay.agent.state()
        out: dict[str, list[str]] = {}
        for t, s in st.items():
            if s["status"] == "waiting":
                for r in s["need"]:  # type: ignore[attr-defined]
                    out.setdefault(r, []).append(t)
        return out

    # -- stepping
    def _emit_world_events(self) -> None:
        w = self.world
        for t, text in w.notes[self._notes_sent:]:
            self.sink.emit({"event": "world", "time": round(t, 6), "note": text})
        self._notes_sent = len(w.notes)
        for ev in w.safety_events[self._safety_sent:]:
            self.sink.emit({"event": "safety", "time": round(ev.time, 6), "kind": ev.kind,
                            "detail": ev.detail})
        self._safety_sent = len(w.safety_events)

    def _count_waits(self) -> None:
        for t, s in self.replay.agent.state().items():
            if s["status"] == "waiting" and self._status.get(t) != "waiting":
                for r in s["need"]:  # type: ignore[attr-defined]
                    self.waits[r] = self.waits.get(r, 0) + 1
            self._status[t] = str(s["status"])

    def step(self) -> None:
        w = self.world
        while self._pending and self._pending[0].time <= w.time + 1e-9:
            d = self._pending.pop(0)
            what = (w.move_block(d.block, d.where) if d.kind == "move" else
                    w.knock(d.block, -1.0 if d.where == "left" else 1.0))
            self.sink.emit({"event": "disturbance", "time": round(w.time, 6),
                            "disturbance": d.text(), "result": what})
        w.step()
        batch = self.sensor.poll()
        if batch is not None:
            self._line += 1
            self.replay.feed(ScriptLine(self._line, w.time, "percepts",
                                        [fact_term(f) for f in batch]))
            self._count_waits()
            if self.on_percepts is not None:
                self.on_percepts(self)
        self._emit_world_events()

    def run(self, max_time: float, until_done: bool = True, settle: float = 1.0) -> Summary:
        import time as wall
        t0 = wall.perf_counter()
        done_since: float | None = None
        while self.world.time < max_time:
            self.step()
            if until_done and not self._pending:
                if self.all_done():
                    done_since = self.world.time if done_since is None else done_since
                    if self.world.time - done_since >= settle:
                        break
                else:
                    done_since = None
        goals = self.goals()
        failed = dict(self.replay.failed)
        summary = Summary(
            sim_time=self.world.time, done=all(goals.values()) and not failed, goals=goals,
            failed=failed, waits=dict(sorted(self.waits.items())),
            safety=[f"t={e.time:.2f}s {e.kind}: {e.detail}" for e in self.world.safety_events],
            notes=[f"t={t:.2f}s {n}" for t, n in self.world.notes],
            towers=towers(self.world), wall_time=wall.perf_counter() - t0)
        self.sink.emit({"event": "summary", "time": round(self.world.time, 6),
                        "done": summary.done, "goals": goals, "failed": failed,
                        "waits": summary.waits, "safety": summary.safety,
                        "towers": summary.towers})
        return summary


def towers(world: World) -> dict[str, list[list[int]]]:
    """The stacks standing on each table, each listed top to bottom."""
    from sim2d.percepts import supports
    sup = supports(world)
    above: dict[object, int] = {v: k for k, v in sup.items() if isinstance(v, int)}
    out: dict[str, list[list[int]]] = {t: [] for t in TABLE_NAMES}
    for label, what in sorted(sup.items(), key=lambda kv: world.blocks[kv[0]].x):
        if isinstance(what, str):
            stack = [label]
            while stack[-1] in above:
                stack.append(above[stack[-1]])
            out[what].append(list(reversed(stack)))
    return out


def state_json(run: SimRun) -> dict[str, Any]:
    """A plain snapshot for status displays and renderers (read only)."""
    st = run.replay.agent.state()
    return {"time": run.world.time, "tasks": st, "goals": run.goals()}
