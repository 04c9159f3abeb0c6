"""Running programs in the sim2d worlds from tests."""

from __future__ import annotations

from typing import Any

from sim2d.interface import SimRun, Summary, parse_disturbance
from sim2d.percepts import Sensor
from teleor.facts import term_of
from teleor.lang.parser import parse_file, parse_query
from teleor.runtime.evaluator import Program
from teleor.runtime.trace import ListSink
from tests.conftest import ROOT


def program(name: str) -> Program:
    return Program(parse_file(str(ROOT / "examples" / name)).program)


def tasks_of(prog: Program, calls: tuple[str, ...] | list[str]) -> list[tuple[str, Any]]:
    return [(f"task{i}", term_of(parse_query(c), prog.db))  # type: ignore[arg-type]
            for i, c in enumerate(calls, start=1)]


def run_in(world: Any, prog: Program, calls: tuple[str, ...] | list[str],
           profile: str | None = None, disturb: tuple[str, ...] = (), seed: int = 0,
           max_time: float = 300.0, stuck_after: float = 30.0, until_done: bool = True,
           monitor: bool = True, **sensor: float) -> tuple[Summary, list[dict], SimRun]:
    sink = ListSink()
    tables = tuple(getattr(world, "tables", {})) or ("table1",)
    run = SimRun(prog, tasks_of(prog, calls), world,
                 Sensor(world, profile, seed=seed, **sensor), sink,
                 [parse_disturbance(d, tables) for d in disturb], stuck_after=stuck_after,
                 monitor=monitor)
    return run.run(max_time, until_done=until_done), sink.events, run


def batches(events: list[dict]) -> list[dict]:
    return [e for e in events if e["event"] == "percepts"]
