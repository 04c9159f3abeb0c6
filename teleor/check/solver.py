"""The one Z3 context of a check: every solver the checker makes comes from here.

``teleor check --no-z3`` makes a context that is off: :meth:`Z3.solver` then raises
:class:`Z3Off`, so no pass can reach Z3 behind the option's back (the resources pass, which
asks Z3 whether a guard makes an argument equal to a parameter, then reports what it cannot
prove syntactically).  ``--z3-timeout MS`` is the time limit of every solver and optimiser
made here.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import z3

TIMEOUT_MS = 2000
"""The time limit of each Z3 query unless ``--z3-timeout`` says otherwise."""


class Z3Off(Exception):
    """The check runs without Z3 (``--no-z3``): nothing may make a solver."""


@dataclass(frozen=True)
class Z3:
    """Whether the check may use Z3, and the time limit of each query (milliseconds)."""

    enabled: bool = True
    timeout_ms: int = TIMEOUT_MS

    def _need(self) -> None:
        if not self.enabled:
            raise Z3Off("the check runs without Z3 (--no-z3)")

    def solver(self) -> "z3.Solver":
        """A fresh solver with the time limit set."""
        self._need()
        import z3
        z3.set_param("warning", False)     # (Z3 would print to the terminal on its own)
        s = z3.Solver()
        s.set("timeout", self.timeout_ms)
        return s

    def optimize(self, rlimit: int | None = None) -> "z3.Optimize":
        """A fresh optimiser with the time limit set (and a resource limit, a count of
        steps that is the same on every machine, when ``rlimit`` is given)."""
        self._need()
        import z3
        o = z3.Optimize()
        if rlimit is not None:
            o.set("rlimit", rlimit)
        o.set("timeout", self.timeout_ms)
        return o


OFF = Z3(enabled=False)
