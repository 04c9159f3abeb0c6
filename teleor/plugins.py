"""Commands that other packages contribute to the ``teleor`` CLI, found by name.

A package contributes a command through the ``teleor.commands`` entry point group of its
metadata (sim2d: ``run = "sim2d.command:COMMAND"`` in pyproject.toml).  The CLI names the
command and its help itself; the plugin gives its arguments and its runner.  Nothing here
imports a plugin until its command is chosen: :func:`defer_arguments` adds the plugin's
arguments to the command's subparser only when that subparser parses (``teleor run ...``,
``teleor run --help``), so ``teleor --help`` and every other command never load it.
"""

from __future__ import annotations

import argparse
from importlib.metadata import entry_points
from typing import Any, Callable, Protocol, Sequence

GROUP = "teleor.commands"


class Command(Protocol):
    """What a plugin command gives: its arguments, and (loaded only when it runs) the
    function that runs it."""

    def add_arguments(self, parser: argparse.ArgumentParser) -> None: ...

    def runner(self) -> Callable[..., int]: ...


class PluginError(LookupError):
    """No package provides the command (or its entry point does not load)."""


def command(name: str) -> Command:
    """The command ``name`` of the ``teleor.commands`` group (imports its module)."""
    found = list(entry_points(group=GROUP, name=name))
    if not found:
        raise PluginError(f"no installed package provides `teleor {name}` (entry point "
                          f"group {GROUP}; reinstall teleor: `make .venv/.installed`)")
    obj: Command = found[0].load()
    return obj


class _Deferred(argparse.ArgumentParser):
    """A subparser whose arguments come from a plugin, added the first time it parses
    or formats its help."""

    _plugin: str | None = None

    def _load(self) -> None:
        if self._plugin is not None:
            name, self._plugin = self._plugin, None
            try:
                plugin = command(name)
            except (PluginError, ImportError) as err:
                self.error(str(err))
            plugin.add_arguments(self)

    def parse_known_args(self, args: Sequence[str] | None = None,  # type: ignore[override]
                         namespace: argparse.Namespace | None = None
                         ) -> tuple[argparse.Namespace, list[str]]:
        self._load()
        return super().parse_known_args(args, namespace)

    def format_help(self) -> str:
        self._load()
        return super().format_help()

    def format_usage(self) -> str:
        self._load()
        return super().format_usage()


def defer_arguments(parser: argparse.ArgumentParser, name: str) -> None:
    """Give ``parser`` (the subparser of command ``name``) the plugin's arguments when
    it is used, not now."""
    parser.__class__ = _Deferred
    assert isinstance(parser, _Deferred)
    parser._plugin = name
