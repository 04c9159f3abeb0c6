"""``teleor run`` as sim2d contributes it to the CLI: the ``teleor.commands`` entry point
``run`` (pyproject.toml) names :data:`COMMAND`, which teleor.plugins loads only when
``teleor run`` is chosen.  Nothing in sim2d imports this module."""

from __future__ import annotations

import argparse
from typing import Callable

from sim2d.options import add_arguments


class RunCommand:
    """``teleor run``, as sim2d contributes it to the CLI (the ``teleor.commands`` entry
    point ``run`` in pyproject.toml; teleor.plugins): its arguments, and its runner,
    which loads the simulator (pymunk) only when a run starts."""

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        add_arguments(parser)

    def runner(self) -> Callable[..., int]:
        from sim2d.runner import run_command
        return run_command


COMMAND = RunCommand()
