"""A task given as text, ``[NAME=]CALL``: read into its name and its call, with the same
checks wherever a user gives one (``--task`` of every command, the browser view's start
control)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Sequence

from teleor.diagnostics import Diagnostic, render_text

if TYPE_CHECKING:
    from teleor.logic.terms import Term
    from teleor.runtime.evaluator import Program


class TaskSpecError(ValueError):
    """Why a task's text cannot start a task; ``diagnostics`` (with ``source``, the call's
    text) when the call does not parse."""

    def __init__(self, message: str, diagnostics: Sequence[Diagnostic] = (),
                 source: str = "") -> None:
        super().__init__(message)
        self.message = message
        self.diagnostics = list(diagnostics)
        self.source = source

    def text(self) -> str:
        """The report, as the CLI prints it: the diagnostics with the call's line and a
        caret, or ``<task>: error: MESSAGE``."""
        if self.diagnostics:
            return "\n".join(render_text(d, self.source) for d in self.diagnostics)
        return f"<task>: error: {self.message}"


def parse_task(program: Program, spec: str, default_name: str, path: str,
               taken: Sequence[str] = ()) -> tuple[str, Term]:
    """``[NAME=]CALL`` as (name, ground procedure call of ``program``); the name is
    ``default_name`` unless the text gives one; TaskSpecError naming what is wrong
    (``path`` names the program in it; ``taken`` are the names already in use)."""
    from teleor.diagnostics import DiagnosticError
    from teleor.lang import ast as A
    from teleor.lang.parser import parse_query
    from teleor.logic.ground import term_of
    from teleor.logic.builtins import EvalError
    from teleor.logic.terms import is_ground
    from teleor.runtime.task_types import task_call_problem

    name, text = default_name, spec
    head = spec.split("=", 1)[0].strip()
    if "=" in spec and head.isidentifier() and "(" not in head:
        name, text = head, spec.split("=", 1)[1].strip()
    not_a_call = TaskSpecError(f"`{text}` is not a ground call of a procedure of {path}")
    try:
        q = parse_query(text, "<task>")
        if not isinstance(q, (A.Call, A.Atom)):
            raise not_a_call
        call = term_of(q, program.db)
    except DiagnosticError as err:
        raise TaskSpecError(err.diagnostics[0].message if err.diagnostics else str(err),
                            err.diagnostics, text) from None
    except EvalError as err:
        raise TaskSpecError(err.message) from None
    if not is_ground(call) or not program.is_procedure_call(call):
        raise not_a_call
    why = task_call_problem(program, call)
    if why is not None:
        raise TaskSpecError(why)
    if name in taken:
        raise TaskSpecError(f"two tasks are named `{name}`: give each --task its own name")
    return name, call


def parse_message(program: Program, text: str, what: str = "a message") -> Term:
    """A ground term in program syntax (a message, a sender's address such as
    ``bill@phone.home``); TaskSpecError saying what is wrong."""
    from teleor.diagnostics import DiagnosticError
    from teleor.logic.builtins import EvalError
    from teleor.logic.ground import parse_term, term_of
    from teleor.logic.terms import is_ground

    try:
        t = term_of(parse_term(text, "<message>"), program.db)
    except DiagnosticError as err:
        first = err.diagnostics[0].message if err.diagnostics else str(err)
        raise TaskSpecError(f"{what} `{text}` is not a term: {first}") from None
    except EvalError as err:
        raise TaskSpecError(f"{what} `{text}`: {err.message}") from None
    if not is_ground(t):
        raise TaskSpecError(f"{what} `{text}` has variables: it must be ground")
    return t
