"""Reading a percept script and replaying it through the driver (``teleor trace``).

A script is JSON lines (docs/percepts.md): ``{"t": 0.0, "percepts": [...]}`` replaces all
percepts, ``{"t": 1.0, "add": [...], "remove": [...]}`` changes some, ``{"t": 2.0,
"message": "...", "from": "..."}`` delivers a message to ``handle_message``, and
``{"t": 3.0}`` lets time pass.  Facts are written in program syntax.  Between lines, the
task also runs at every timer it asks for (a ``min`` time, a timed step, a ``wait``).
Belief updates that a round makes (``++ remember/forget``) form the next update, at the
same time.  The same program and script give the same events, byte for byte.  The rounds are the
driver's (:class:`teleor.runtime.driver.Driver`, one task or many): this module reads the
script into terms and hands each line to it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from teleor import diagnostics as d
from teleor.diagnostics import Diagnostic, DiagnosticError, Span
from teleor.logic.builtins import EvalError
from teleor.logic.ground import parse_term, term_of
from teleor.logic.terms import Term, is_ground
from teleor.runtime.beliefs import Update
from teleor.runtime.driver import MAX_CHAINED, MAX_TIMER_ROUNDS, ROUND_WINDOW, Driver
from teleor.runtime.evaluator import Evaluator, Program
from teleor.runtime.messages import Router
from teleor.runtime.trace import TraceSink
from teleor.validate import JsonError, loads

__all__ = ["MAX_CHAINED", "MAX_TIMER_ROUNDS", "ROUND_WINDOW", "AgentReplay", "Replay",
           "ScriptLine", "percept_update", "read_script"]


@dataclass
class ScriptLine:
    line: int
    t: float
    kind: str                      # "percepts", "delta", "message", "time"
    facts: list[Term] = field(default_factory=list)
    remove: list[Term] = field(default_factory=list)
    message: Term | None = None
    sender: Term | None = None


def read_script(path: str, program: Program) -> list[ScriptLine]:
    """Read and check a percept script; raise DiagnosticError on any bad line."""
    diags: list[Diagnostic] = []
    out: list[ScriptLine] = []
    try:
        text = open(path, encoding="utf-8").read()
    except (OSError, UnicodeDecodeError) as err:
        raise DiagnosticError([Diagnostic.error(d.FILE_UNREADABLE, Span(0, 0, 0, 1),
                                                f"cannot read `{path}`: {err}", path)]) from None
    last_t = None
    for n, raw in enumerate(text.splitlines()):
        if not raw.strip():
            continue
        span = Span(n, 0, n, max(1, len(raw)))

        def bad(msg: str) -> None:
            diags.append(Diagnostic.error(d.BAD_SCRIPT, span, msg, path))
        try:
            obj = loads(raw)
        except JsonError as err:
            diags.append(Diagnostic.error(d.BAD_SCRIPT, Span(n, err.column - 1, n, err.column),
                                          f"not JSON: {err.message}", path))
            continue
        if not isinstance(obj, dict) or not isinstance(obj.get("t"), (int, float)) \
                or isinstance(obj.get("t"), bool):
            bad('each line is an object with a time: {"t": 1.5, ...}')
            continue
        try:
            t = float(obj["t"])
        except OverflowError:
            t = math.inf
        if not math.isfinite(t) or t < 0:
            bad(f"the time must be a finite number of seconds, 0 or more, not {obj['t']}")
            continue
        if last_t is not None and t < last_t:
            bad(f"time goes back: {t} after {last_t}")
            continue
        last_t = t
        unknown = set(obj) - {"t", "percepts", "add", "remove", "message", "from"}
        if unknown:
            bad(f"unknown field(s) {', '.join(sorted(unknown))}")
            continue

        def facts_of(key: str, ground: bool = True) -> list[Term]:
            items = obj.get(key, [])
            if not isinstance(items, list) or not all(isinstance(x, str) for x in items):
                bad(f'"{key}" must be a list of facts written as strings')
                return []
            terms = []
            for item in items:
                try:
                    term = term_of(parse_term(item), program.db)
                except DiagnosticError as err:
                    bad(f"`{item}`: {err.diagnostics[0].message}")
                    continue
                except EvalError as err:  # an evaluation fault in the fact
                    bad(f"`{item}`: {err.message}")
                    continue
                if ground and not is_ground(term):
                    bad(f"`{item}` is not ground")
                    continue
                terms.append(term)
            return terms
        if "percepts" in obj:
            out.append(ScriptLine(n + 1, t, "percepts", facts_of("percepts")))
        elif "add" in obj or "remove" in obj:
            out.append(ScriptLine(n + 1, t, "delta", facts_of("add"), facts_of("remove", False)))
        elif "message" in obj:
            terms: list[Term] = []
            for key, default in (("message", None), ("from", "unknown")):
                given: Any = obj.get(key, default)
                if isinstance(given, list) and len(given) == 1:
                    given = given[0]
                if not isinstance(given, str):
                    bad(f'"{key}" must be a term written as a string')
                    break
                try:
                    term = term_of(parse_term(given), program.db)
                except DiagnosticError as err:
                    bad(f"`{given}`: {err.diagnostics[0].message}")
                    break
                except EvalError as err:
                    bad(f"`{given}`: {err.message}")
                    break
                if not is_ground(term):
                    bad(f"`{given}` is not ground")
                    break
                terms.append(term)
            if len(terms) == 2:
                out.append(ScriptLine(n + 1, t, "message", message=terms[0], sender=terms[1]))
        else:
            out.append(ScriptLine(n + 1, t, "time"))
    if diags:
        raise DiagnosticError(diags)
    return out


def percept_update(line: ScriptLine, now: float) -> Update:
    """The BeliefStore update of a ``percepts`` (all) or ``delta`` (add/remove) line."""
    if line.kind == "percepts":
        return Update(percepts=line.facts, time=now, new_percepts=True)
    return Update(add=line.facts, remove=line.remove, time=now, new_percepts=True)


class AgentReplay(Driver):
    """The driver fed script lines: each line is the driver input of its kind, at its time."""

    def feed(self, line: ScriptLine) -> None:
        if line.kind == "percepts":
            self.percepts(line.facts, line.t)
        elif line.kind == "delta":
            self.update(line.facts, line.remove, line.t)
        elif line.kind == "message":
            assert line.message is not None and line.sender is not None
            self.message(line.message, line.sender, line.t)
        else:
            self.advance(line.t)


class Replay(AgentReplay):
    """One task: the driver with that one task (named ``task1``); :attr:`task` is its
    evaluation (kept after the task fails)."""

    def __init__(self, program: Program, call: Term, sink: TraceSink, step7: bool = True,
                 router: Router | None = None, me: Term | None = None,
                 name: str = "task1") -> None:
        super().__init__(program, [(name, call)], sink, step7=step7, router=router, me=me)
        self.task: Evaluator = self.agent.tasks[name]
