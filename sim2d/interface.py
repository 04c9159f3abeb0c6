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
from typing import Any, Callable, Literal, assert_never

from teleor.logic.terms import Struct, Term, deref, list_items, term_text
from teleor.runtime.evaluator import Program, describe_stack
from teleor.runtime.driver import Driver
from teleor.runtime.trace import TraceSink

from sim2d.goals import goal_text
from sim2d.percepts import Sensor
from sim2d.profiles import Control, Profile
from sim2d.world import TABLE_NAMES, World


def _actions(world: str) -> dict[str, set[tuple[str, int]]]:
    from sim2d.worlds import profiles
    return {n: set(p.actions) for n, p in profiles(world).items()}


# The two-arm world's actions per profile (see sim2d.two_arm for every world's).
ACTIONS = _actions("two-arm")


class SimRobot:
    """Controls to a world's motions, through a profile.  Actions the profile does not
    know are noted, not lost."""

    def __init__(self, world: Any, profile: "str | Profile | None" = None) -> None:
        from sim2d.worlds import profile_of
        self.world = world
        self.vocabulary = profile if isinstance(profile, Profile) else \
            profile_of(world, profile)
        self.profile = self.vocabulary.name
        self.sent: list[str] = []

    def _decode(self, action: Term) -> Control | None:
        c = self.vocabulary.decode_term(self.world, action)
        if isinstance(c, str):
            self.world.note(c)
            return None
        return c

    def start(self, action: Term) -> None:
        self.sent.append(f"start {term_text(action)}")
        c = self._decode(action)
        if c is not None:
            self.world.start(c)

    def stop(self, action: Term) -> None:
        self.sent.append(f"stop {term_text(action)}")
        c = self._decode(action)
        if c is not None:
            self.world.stop(c)

    def modify(self, old: Term, new: Term) -> None:
        self.sent.append(f"modify {term_text(old)} {term_text(new)}")
        c = self._decode(new)
        if c is not None:
            self.world.modify(c)

    def do(self, action: Term) -> None:
        self.sent.append(f"do {term_text(action)}")
        c = self._decode(action)
        if c is not None:
            self.world.do(c)


# ---- disturbances
@dataclass(frozen=True)
class Disturbance:
    time: float
    kind: Literal["move", "knock"]
    block: int
    where: str = ""  # the table for "move"; "left"/"right" for "knock"

    def text(self) -> str:
        match self.kind:
            case "move":
                return f"{self.time:g}: move {self.block} to {self.where}"
            case "knock":
                return f"{self.time:g}: knock {self.block} {self.where}".rstrip()
            case _:
                assert_never(self.kind)

    def apply(self, world: Any) -> str:
        """Do it to ``world``; what happened, in words."""
        match self.kind:
            case "move":
                return str(world.move_block(self.block, self.where))
            case "knock":
                return str(world.knock(self.block, -1.0 if self.where == "left" else 1.0))
            case _:
                assert_never(self.kind)


_MOVE = re.compile(r"^\s*([0-9]+(?:\.[0-9]*)?)\s*:\s*move\s+([0-9]+)\s+to\s+([a-z0-9_]+)\s*$")
_KNOCK = re.compile(r"^\s*([0-9]+(?:\.[0-9]*)?)\s*:\s*knock\s+([0-9]+)(?:\s+(left|right))?\s*$")


def parse_disturbance(text: str, tables: tuple[str, ...] = TABLE_NAMES) -> Disturbance:
    """``"T: move B to TABLE"`` or ``"T: knock B [left|right]"`` (docs/sim.md); ``tables``
    are the world's (the two-arm world's by default)."""
    m = _MOVE.match(text)
    if m:
        if m.group(3) not in tables:
            raise ValueError(f"`{text}`: no table `{m.group(3)}` (tables: "
                             f"{', '.join(tables)})")
        return Disturbance(float(m.group(1)), "move", int(m.group(2)), m.group(3))
    m = _KNOCK.match(text)
    if m:
        return Disturbance(float(m.group(1)), "knock", int(m.group(2)), m.group(3) or "right")
    raise ValueError(f"`{text}` is not a disturbance: write \"T: move B to TABLE\" or "
                     f"\"T: knock B [left|right]\"")


# ---- the run
OUTCOMES = ("done", "stuck", "failed", "out of time", "stopped")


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
    outcome: str = "done"              # one of OUTCOMES
    stuck: dict[str, str] = field(default_factory=dict)   # task -> where and why
    world: str = "two-arm"
    max_time: float = 0.0
    killed: dict[str, float] = field(default_factory=dict)   # task -> when it was killed

    def task_outcome(self, name: str) -> str:
        """``done``, ``failed: why``, ``stuck: why`` or ``not done``."""
        if name in self.failed:
            return f"failed: {self.failed[name]}"
        if self.goals.get(name):
            return "done"
        if name in self.stuck:
            return f"stuck: {self.stuck[name]}"
        return "not done"

    def reason(self) -> str:
        if self.done:
            return "every task's goal holds"
        why = [f"task {t} failed: {r}" for t, r in self.failed.items()]
        why += [f"task {t} is stuck: {r}" for t, r in self.stuck.items()
                if t not in self.failed]
        rest = [t for t, ok in self.goals.items()
                if not ok and t not in self.failed and t not in self.stuck]
        if self.outcome == "out of time":
            why += [f"task {t}'s goal does not hold after {self.sim_time:.0f} s "
                    f"(--max-sim-time)" for t in rest]
        else:
            why += [f"task {t}'s goal does not hold" for t in rest]
        if self.outcome == "stopped" and not rest:
            why.append("every task was killed")
        return "; ".join(why) or "not finished"


def _ints(t: Term, out: list[int]) -> None:
    t = deref(t)
    if isinstance(t, int) and not isinstance(t, bool):
        out.append(t)
    elif type(t) is Struct:
        items = list_items(t)
        for a in (items if items is not None else t.args):
            _ints(a, out)


@dataclass
class SimRun:
    """A program's tasks in a world.  The run stops when every goal holds and the world is
    still (``until_done``), when it is stuck (nothing changed for ``stuck_after``
    simulated seconds: no task's fired rules, no control, no motion in the world), or at
    the time limit."""

    program: Program
    tasks: list[tuple[str, Term]]
    world: Any
    sensor: Sensor
    sink: TraceSink
    disturbances: list[Disturbance] = field(default_factory=list)
    step7: bool = True
    monitor: bool = True
    on_percepts: Callable[["SimRun"], None] | None = None
    stuck_after: float = 30.0          # simulated seconds; 0: never stop as stuck
    source: str = "the program"        # how notes name the program (its path)
    replay: Driver = field(init=False)
    robot: SimRobot = field(init=False)
    waits: dict[str, int] = field(init=False, default_factory=dict)
    stuck: dict[str, str] = field(init=False, default_factory=dict)
    _status: dict[str, str] = field(init=False, default_factory=dict)
    _pending: list[Disturbance] = field(init=False)
    _notes_sent: int = field(init=False, default=0)
    _safety_sent: int = field(init=False, default=0)
    _verdicts: dict[Struct, bool] = field(init=False, default_factory=dict)
    _rejected_keys: set[tuple[str, int]] = field(init=False, default_factory=set)
    _seen: dict[object, float] = field(init=False, default_factory=dict)
    _changed_at: float = field(init=False, default=0.0)
    _batch: bool = field(init=False, default=False)
    killed: dict[str, float] = field(init=False, default_factory=dict)  # task -> when

    def __post_init__(self) -> None:
        from sim2d.checks import vocabulary_notes
        self.robot = SimRobot(self.world, self.sensor.vocabulary)
        self.replay = Driver(self.program, self.tasks, self.sink, step7=self.step7,
                             robot=self.robot, monitor=self.monitor)
        self._pending = sorted(self.disturbances, key=lambda d: d.time)
        for note in vocabulary_notes(self.program, self.sensor.vocabulary, self.source):
            self.world.note(note)

    # -- what a user sees
    def goal_texts(self) -> dict[str, str]:
        """Each task's goal, in program syntax with the task's arguments."""
        if not hasattr(self, "_goal_texts"):
            self._goal_texts = {n: goal_text(self.program.ast, c) for n, c in self.tasks}
        return self._goal_texts

    def live_tasks(self) -> list[str]:
        """The tasks not killed (in start order)."""
        return [n for n, _ in self.tasks if n not in self.killed]

    def start_task(self, name: str, call: Term) -> None:
        """Start another task now (ValueError if a task of that name runs)."""
        self.replay.start_task(name, call)
        self.killed.pop(name, None)
        self.tasks = [(n, c) for n, c in self.tasks if n != name] + [(name, call)]
        self.__dict__.pop("_goal_texts", None)
        self._changed_at = self.world.time

    def kill_task(self, name: str) -> None:
        """Kill a task now: its robot actions stop, its resources are released, and the
        run no longer waits for its goal (ValueError if no task has that name)."""
        self.replay.kill_task(name)
        self.killed[name] = self.world.time
        self._changed_at = self.world.time

    def goals(self) -> dict[str, bool]:
        """Each task's goal (its first rule) held in its last round (killed tasks left
        out)."""
        out = {}
        for name, _ in self.tasks:
            if name in self.killed:
                continue
            r = self.replay.last.get(name)
            out[name] = bool(r is not None and r.error is None and r.stack
                             and r.stack[0].firing.rule == 0)
        return out

    def all_done(self) -> bool:
        goals = self.goals()
        return bool(goals) and all(goals.values()) and self.world.still()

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

    def _check_batch(self, batch: list[Struct]) -> None:
        """Note, once per percept name/arity, a fact the program's declarations reject."""
        store = self.replay.agent.store
        for t in batch:
            ok = self._verdicts.get(t)
            if ok is None:
                if len(self._verdicts) > 50_000:     # numbers in facts (bottles) make many
                    self._verdicts.clear()
                why = store.check_percept(t)
                ok = self._verdicts[t] = why is None
                key = (t.name, len(t.args))
                if why is not None and key not in self._rejected_keys:
                    self._rejected_keys.add(key)
                    self.world.note(f"percept `{term_text(t)}` is rejected: {why} (further "
                                    f"{key[0]}/{key[1]} facts rejected are not noted)")

    def perceive(self, batch: list[Struct]) -> None:
        """Hand a percept batch (ground terms) to the agent: one BeliefStore update and
        one round of every task.  The one place the run meets the agent's input side."""
        self.replay.percepts(batch, self.world.time)

    def _fired(self) -> object:
        out = []
        for name, _ in self.tasks:
            r = self.replay.last.get(name)
            out.append((name, tuple((c, rule) for c, rule, _ in describe_stack(r.stack))
                        if r is not None else ()))
        return tuple(out)

    def _new(self, what: object, now: float) -> bool:
        """Is ``what`` (a task's fired rules, a control) one not seen within the last
        ``stuck_after`` seconds?  Rules that only flicker between the same few states,
        and the same controls sent again and again, are no progress."""
        last = self._seen.get(what)
        self._seen[what] = now
        if len(self._seen) > 10_000:
            horizon = now - max(self.stuck_after, 1.0)
            self._seen = {k: t for k, t in self._seen.items() if t >= horizon}
        return last is None or now - last >= self.stuck_after

    def step(self) -> None:
        w = self.world
        while self._pending and self._pending[0].time <= w.time + 1e-9:
            d = self._pending.pop(0)
            what = d.apply(w)
            self.sink.emit({"event": "disturbance", "time": round(w.time, 6),
                            "disturbance": d.text(), "result": what})
            if hasattr(w, "marks"):
                w.marks.append((w.time, d.text()))
            self._changed_at = w.time
        w.step()
        batch = self.sensor.poll()
        self._batch = batch is not None
        if batch is not None:
            self._check_batch(batch)
            sent = len(self.robot.sent)
            self.perceive(batch)
            self._count_waits()
            fired = self._fired()
            if w.moving() or self._new(fired, w.time) or any(
                    self._new(c.split(" ", 1)[-1], w.time) for c in self.robot.sent[sent:]):
                self._changed_at = w.time
            if self.on_percepts is not None:
                self.on_percepts(self)
        self._emit_world_events()

    # -- stuck
    def explain_stuck(self) -> dict[str, str]:
        """For each task whose goal does not hold: where it stands and why it cannot go
        on (the world's account of the blocks, bottles or arms it needs)."""
        st = self.replay.agent.state()
        goals = self.goals()
        holders = self.holders()
        out: dict[str, str] = {}
        for name, call in self.tasks:
            if goals.get(name, True) or name in self.replay.failed:
                continue
            r = self.replay.last.get(name)
            where = ""
            labels: list[int] = []
            _ints(call, labels)
            if r is not None and r.stack:
                desc = describe_stack(r.stack)
                c, rule, _ = desc[-1]
                where = f"in rule {rule} of {c}"
                for e in r.stack:
                    _ints(e.call, labels)
                if not r.controls and not r.actions:
                    where += " (which does nothing)"
            s = st.get(name, {})
            why: list[str] = []
            if s.get("status") == "waiting":
                need = list(s.get("need", []))  # type: ignore[call-overload]
                held = [f"{x} (held by {holders[x]})" for x in need if x in holders]
                why.append("waiting for " + ", ".join(held or need))
            explain = getattr(self.world, "explain", None)
            if explain is not None:
                why += explain(sorted(set(labels)))
            out[name] = (where + (": " + "; ".join(why) if why else
                                  ": nothing it can do changes the world")).strip(": ")
        return out

    def run(self, max_time: float, until_done: bool = True, settle: float = 1.0) -> Summary:
        import time as wall
        t0 = wall.perf_counter()
        done_since: float | None = None
        outcome = "out of time"
        while self.world.time < max_time:
            self.step()
            if not self._batch:
                continue
            if until_done and self.replay.failed and all(
                    n in self.replay.failed or ok for n, ok in self.goals().items()):
                outcome = "failed"            # nothing that is left can change
                break
            if until_done and self.killed and not self.live_tasks():
                outcome = "stopped"           # every task was killed
                break
            if until_done and not self._pending:
                if self.all_done():
                    done_since = self.world.time if done_since is None else done_since
                    if self.world.time - done_since >= settle:
                        outcome = "done"
                        break
                else:
                    done_since = None
            if self.stuck_after > 0 and not self._pending and \
                    self.world.time - self._changed_at >= self.stuck_after and \
                    not all(self.goals().values()):
                self.stuck = self.explain_stuck()
                outcome = "stuck"
                break
        goals = self.goals()
        failed = dict(self.replay.failed)
        done = all(goals.values()) and not failed and bool(goals or not self.killed)
        if done:
            outcome = "done"
        elif failed and outcome != "stuck":
            outcome = "failed"
        summary = Summary(
            sim_time=self.world.time, done=done, goals=goals,
            failed=failed, waits=dict(sorted(self.waits.items())),
            safety=[f"t={e.time:.2f}s {e.kind}: {e.detail}" for e in self.world.safety_events],
            notes=[f"t={t:.2f}s {n}" for t, n in self.world.notes],
            towers=towers(self.world), wall_time=wall.perf_counter() - t0,
            outcome=outcome, stuck=dict(self.stuck), world=str(self.world.kind),
            max_time=max_time, killed=dict(self.killed))
        self.sink.emit({"event": "summary", "time": round(self.world.time, 6),
                        "done": summary.done, "outcome": outcome, "goals": goals,
                        "failed": failed, "stuck": summary.stuck,
                        "waits": summary.waits, "safety": summary.safety,
                        "towers": summary.towers, "killed": summary.killed})
        return summary


def towers(world: Any) -> dict[str, list[list[int]]]:
    """The stacks standing on each table, each listed top to bottom (an arm world; other
    worlds have none)."""
    if not isinstance(world, World):
        return {}
    from sim2d.perception import supports
    sup = supports(world)
    above: dict[object, int] = {v: k for k, v in sup.items() if isinstance(v, int)}
    out: dict[str, list[list[int]]] = {t: [] for t in world.tables}
    for label, what in sorted(sup.items(), key=lambda kv: world.blocks[kv[0]].x):
        if isinstance(what, str):
            stack = [label]
            while stack[-1] in above:
                stack.append(above[stack[-1]])
            out[what].append(list(reversed(stack)))
    return out


def stacks_text(towers: dict[str, list[list[int]]]) -> str:
    """The stacks of :func:`towers`, each table's in one line part."""
    return "   ".join(f"{table}: " + (" ".join("[" + ", ".join(map(str, s)) + "]" for s in st)
                                      or "-") for table, st in towers.items())


def state_json(run: SimRun) -> dict[str, Any]:
    """A plain snapshot for status displays and renderers (read only)."""
    st = run.replay.agent.state()
    return {"time": run.world.time, "tasks": st, "goals": run.goals(),
            "calls": {n: term_text(c) for n, c in run.tasks}, "goal_texts": run.goal_texts()}
