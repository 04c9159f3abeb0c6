"""What the agent does when something it did not expect goes wrong in a round.

The evaluator turns the faults it expects (``EvalError``, ``TaskError``, runaway
recursion) into a failed round.  Anything else raised while a task evaluates (a bug, an
exception out of a user's Python hook, ``MemoryError``) must not leave the arbiter half-way
through an update: :func:`fault_round` fails that task the same way (its robot actions
stopped, ``task-fault`` with the exception and the rule being evaluated), and the agent
releases its resources through the arbiter and goes on with the others.

:class:`ErrorLog` keeps the errors a long-running agent reports: the most recent
``limit`` entries, and counts of all of them, so a fault repeated every round cannot grow
memory without bound.
"""

from __future__ import annotations

from collections import Counter
from types import TracebackType
from typing import TYPE_CHECKING, Any, Iterable

if TYPE_CHECKING:
    from teleor.runtime.evaluator import Evaluator, Round

TASK_FAULT = "task-fault"
"""The code of a task failed by an unexpected exception in its round."""

ERROR_WINDOW = 1000
"""Errors kept (the most recent) by an :class:`ErrorLog`; older ones are only counted."""


def rule_at_fault(tb: TracebackType | None) -> str:
    """``rule N of name/arity`` (the innermost rule the evaluator was working on when the
    exception was raised), or ``""`` if the traceback does not say."""
    found = ""
    key = None
    while tb is not None:
        local: dict[str, Any] = tb.tb_frame.f_locals
        rule = local.get("rule")
        proc = local.get("proc")
        if isinstance(getattr(proc, "key", None), tuple):
            key = getattr(proc, "key")
        if rule is not None and hasattr(rule, "index") and hasattr(rule, "span"):
            line = getattr(getattr(rule, "span", None), "line", None)
            where = f" (line {line + 1})" if isinstance(line, int) else ""
            name = f" of {key[0]}/{key[1]}" if key else ""
            found = f"rule {rule.index + 1}{name}{where}"
        tb = tb.tb_next
    return found


def fault_round(ev: Evaluator, err: BaseException) -> Round:
    """The failed round of a task whose evaluation raised ``err``: its robot actions are
    stopped and it is marked failed with ``task-fault``."""
    from teleor.runtime.evaluator import TaskError
    where = rule_at_fault(err.__traceback__)
    if not where and ev.stack:       # raised outside any rule: the rule it fired last
        top = ev.stack[-1]
        key = top.proc.key
        where = f"{key[0]}/{key[1]}, whose rule {top.firing.rule + 1} fired last"
    msg = (f"internal fault{' in ' + where if where else ''}: "
           f"{type(err).__name__}: {err}")
    return ev._fail(TaskError(TASK_FAULT, msg, ev.root))


class ErrorLog(list[str]):
    """A list of error texts holding only the most recent ``limit``; ``total`` counts every
    error ever appended and ``counts`` counts them by kind (the text before the first
    colon)."""

    def __init__(self, items: Iterable[str] = (), limit: int = ERROR_WINDOW) -> None:
        super().__init__()
        self.limit = limit
        self.total = 0
        self.counts: Counter[str] = Counter()
        for item in items:
            self.append(item)

    def append(self, item: str) -> None:
        self.total += 1
        self.counts[item.split(":", 1)[0]] += 1
        super().append(item)
        if len(self) > self.limit:
            del self[:len(self) - self.limit]

    @property
    def dropped(self) -> int:
        """Errors no longer held (only counted)."""
        return self.total - len(self)
