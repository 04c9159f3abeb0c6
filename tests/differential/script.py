"""run1's percept scripts and case arguments, read the way run1.py reads them.

A script (``/work/shared/tools/teleor1/README.md``, "Percept script") is one percept message
per line: the first line answers the agent's ``initialise_`` handshake, each later line is
one step.  Brackets are optional; blank lines and lines starting with ``#`` or ``%`` are
skipped; ``@sleep S`` lets S seconds pass without a message (a step of its own);
``@raw TERM`` sends TERM as written.  Both sides of the harness read a script with
:func:`read_script`, so they consume the same steps.
"""

from __future__ import annotations

import shlex
from dataclasses import dataclass


@dataclass(frozen=True)
class Step:
    """One script step: a percept message (``text``, as run1 sends it) or a sleep."""
    kind: str            # "percepts" or "sleep"
    text: str = ""
    seconds: float = 0.0

    @property
    def label(self) -> str:
        """What run1 writes in a record's ``percepts`` field for this step."""
        return self.text if self.kind == "percepts" else f"@sleep {self.seconds:g}"


class ScriptError(ValueError):
    pass


def read_script(text: str) -> list[Step]:
    """The steps of a run1 script (run1.py's ``read_script``, line for line)."""
    steps: list[Step] = []
    for n, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("#") or line.startswith("%"):
            continue
        if line.startswith("@sleep"):
            parts = line.split()
            try:
                seconds = float(parts[1])
            except (IndexError, ValueError):
                raise ScriptError(f"line {n}: `@sleep` needs a number of seconds: {raw!r}")
            steps.append(Step("sleep", seconds=seconds))
        elif line.startswith("@raw"):
            steps.append(Step("percepts", line[4:].strip()))
        else:
            if not line.startswith("["):
                line = "[" + line
            if not line.endswith("]"):
                line = line + "]"
            steps.append(Step("percepts", line))
    if not steps or steps[0].kind != "percepts":
        raise ScriptError("a script starts with the initial percepts line")
    return steps


@dataclass(frozen=True)
class CaseArgs:
    """run1.sh's arguments after PROGRAM and SCRIPT (the case's ``args`` file)."""
    task: str | None = None
    go: str | None = None
    robot: str = "robo"
    agent: str = "agent"
    convention: str = "all"
    task_name: str = "task1"

    def words(self) -> list[str]:
        out: list[str] = []
        if self.task is not None:
            out += ["--task", self.task]
        if self.go is not None:
            out += ["--go", self.go]
        if self.convention != "all":
            out += ["--convention", self.convention]
        if self.robot != "robo" or self.go is not None:
            out += ["--robot", self.robot]
        if self.task_name != "task1":
            out += ["--task-name", self.task_name]
        if self.agent != "agent":
            out += ["--agent", self.agent]
        return out

    def line(self) -> str:
        return " ".join(shlex.quote(w) for w in self.words())


def read_args(text: str) -> CaseArgs:
    """The arguments of an ``args`` file (one line of shell words)."""
    words = shlex.split(text.strip())
    opts: dict[str, str] = {}
    i = 0
    known = {"--task": "task", "--go": "go", "--robot": "robot", "--agent": "agent",
             "--convention": "convention", "--task-name": "task_name"}
    while i < len(words):
        w = words[i]
        key, eq, val = w.partition("=")
        if key not in known:
            raise ScriptError(f"unknown run1 argument {w!r} (known: {', '.join(known)})")
        if not eq:
            if i + 1 >= len(words):
                raise ScriptError(f"{w} needs a value")
            val = words[i + 1]
            i += 1
        opts[known[key]] = val
        i += 1
    if ("task" in opts) == ("go" in opts):
        raise ScriptError("give --task CALL or --go COMMAND")
    if opts.get("convention", "all") not in ("all", "updates"):
        raise ScriptError("--convention is all or updates")
    return CaseArgs(**opts)
