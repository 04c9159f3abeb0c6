"""teleor: the TeleoR teleo-reactive robot-agent language -- parser, analyser, runtime.

The public API (imported on first use, so ``import teleor`` stays light)::

    import teleor
    program = teleor.load("examples/towers_two_arm.tr")     # parse and check names
    agent = teleor.Agent(program, robot, tasks)               # simulated clock, stepped by hand
    rt = teleor.RealTimeAgent(program, robot, tasks)          # threads, wall clock

Percepts, task calls and messages may be program text (``"on(1, table1)"``) or terms; a
bad one raises ValueError naming it and the reason.  ``Robot`` is what a robot must accept
(start, stop, modify, do), each with ``Action`` objects (``.name``, ``.args``, ``str()``);
``Agent`` returns the controls it sent as ``Command``s.  ``SimClock`` and ``WallClock`` are
the two clocks.  The facade is :mod:`teleor.api`; the engine behind it :mod:`teleor.runtime`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

if TYPE_CHECKING:
    from teleor.api import Action, Agent, Command, Compound, RealTimeAgent, Robot
    from teleor.api import Robot as RobotInterface
    from teleor.runtime.evaluator import Program
    from teleor.runtime.timers import SimClock, WallClock

_LAZY = {
    "Agent": ("teleor.api", "Agent"),
    "RealTimeAgent": ("teleor.api", "RealTimeAgent"),
    "Robot": ("teleor.api", "Robot"),
    "RobotInterface": ("teleor.api", "Robot"),
    "Action": ("teleor.api", "Action"),
    "Compound": ("teleor.api", "Compound"),
    "Command": ("teleor.api", "Command"),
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
    from teleor.lang import consult
    from teleor.runtime.evaluator import Program

    result = consult.load_file(path)  # with the files it consults and its `default` forms
    errors = [d for d in result.diagnostics if d.is_error]
    if not errors:
        errors = [d for d in check_names(result.program, path) if d.is_error]
    if errors:
        raise DiagnosticError(errors)
    return Program(result.program)
