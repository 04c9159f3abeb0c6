"""teleor: the TeleoR teleo-reactive robot-agent language -- parser, analyser, runtime.

The public API (imported on first use, so ``import teleor`` stays light)::

    import teleor
    program = teleor.load("examples/towers_two_arm.tr")     # parse and check names
    agent = teleor.Agent(program)                             # deterministic stepping
    rt = teleor.RealTimeAgent(program, robot, tasks)          # threads, wall clock

``RobotInterface`` is what a robot must accept (start, stop, modify, do); ``SimClock``
and ``WallClock`` are the two clocks.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

if TYPE_CHECKING:
    from teleor.runtime.agent import Agent
    from teleor.runtime.controls import RobotInterface
    from teleor.runtime.evaluator import Program
    from teleor.runtime.realtime import RealTimeAgent
    from teleor.runtime.timers import SimClock, WallClock

_LAZY = {
    "Agent": ("teleor.runtime.agent", "Agent"),
    "RealTimeAgent": ("teleor.runtime.realtime", "RealTimeAgent"),
    "RobotInterface": ("teleor.runtime.controls", "RobotInterface"),
    "Program": ("teleor.runtime.evaluator", "Program"),
    "SimClock": ("teleor.runtime.timers", "SimClock"),
    "WallClock": ("teleor.runtime.timers", "WallClock"),
}

__all__ = ["load", "__version__", *_LAZY]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        import importlib
        module, attr = _LAZY[name]
        return getattr(importlib.import_module(module), attr)
    raise AttributeError(f"module 'teleor' has no attribute {name!r}")


def load(path: str) -> "Program":
    """Parse a program (either dialect), check its names, and compile it for running.
    Raises :class:`teleor.diagnostics.DiagnosticError` carrying every error found."""
    from teleor.check.symbols import check_names
    from teleor.diagnostics import DiagnosticError
    from teleor.lang import parser
    from teleor.runtime.evaluator import Program

    result = parser.parse_file(path)
    errors = [d for d in result.diagnostics if d.is_error]
    if not errors:
        errors = [d for d in check_names(result.program, path) if d.is_error]
    if errors:
        raise DiagnosticError(errors)
    return Program(result.program)
