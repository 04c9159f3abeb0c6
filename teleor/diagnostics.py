"""Positions, error codes and diagnostics shared by every stage.

A :class:`Span` is 0-based inside the program and printed 1-based.  Every error the
tool reports is a :class:`Diagnostic` carrying a registered :class:`ErrorCode`; the
renderers turn diagnostics into ``file:line:col: error: message  [code]`` text with
the source line and a ``^~~~`` marker, or, with ``Diagnostic.to_json``, into JSON.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from typing import NamedTuple, Sequence


class Span(NamedTuple):
    """A region of a source file: 0-based lines and columns, end exclusive.

    A named tuple, not a frozen dataclass: the parser makes one per AST node, and a tuple
    is built in C (about a third of a frozen dataclass's time).  It is immutable and hashes
    and compares by its four numbers, as the dataclass did (it also equals a plain tuple of
    them, which nothing relies on)."""

    line: int
    column: int
    end_line: int
    end_column: int

    @staticmethod
    def point(line: int, column: int) -> "Span":
        return Span(line, column, line, column + 1)

    def to(self, other: "Span") -> "Span":
        """The span from the start of ``self`` to the end of ``other``."""
        return Span(self.line, self.column, other.end_line, other.end_column)

    def __str__(self) -> str:
        return f"{self.line + 1}:{self.column + 1}"


NO_SPAN = Span(0, 0, 0, 0)


class Severity(str, Enum):
    ERROR = "error"
    WARNING = "warning"
    NOTE = "note"


@dataclass(frozen=True, slots=True)
class ErrorCode:
    """A registered diagnostic code: short kebab-case name and a one-line description."""

    code: str
    description: str
    category: str

    def __str__(self) -> str:
        return self.code


REGISTRY: dict[str, ErrorCode] = {}


def register(code: str, description: str, category: str) -> ErrorCode:
    if code in REGISTRY:
        raise ValueError(f"error code {code!r} registered twice")
    ec = ErrorCode(code, description, category)
    REGISTRY[code] = ec
    return ec


# ---- input and syntax -------------------------------------------------------------
FILE_UNREADABLE = register("file-unreadable", "The file cannot be read", "input")
NOT_UTF8 = register("not-utf8", "The file is not valid UTF-8 text", "input")
BINARY_FILE = register("binary-file", "The file contains NUL bytes: it is not a program", "input")
CONSULT_FAILED = register("consult-failed", "A consulted file (`?- [file]`, `consult`) cannot be loaded", "input")
PROLOG_CODE = register("prolog-code", "A `?- pconsult(F)` directive: Qu-Prolog code (F.ql) this runtime does not load", "input")
SYNTAX = register("syntax", "The text does not follow the grammar", "syntax")
UNEXPECTED_CHAR = register("unexpected-char", "A character that cannot start any token", "syntax")
UNTERMINATED_STRING = register("unterminated-string", "A string or quoted atom is not closed", "syntax")
UNTERMINATED_COMMENT = register("unterminated-comment", "A /* comment is not closed", "syntax")
UNCLOSED_BRACKET = register("unclosed-bracket", "An opening bracket has no matching close", "syntax")
UNMATCHED_BRACKET = register("unmatched-bracket", "A closing bracket has no matching open", "syntax")
MISSING_ARROW = register("missing-arrow", "A rule has no `~>` after its guard", "syntax")
TOO_DEEP = register("too-deep", "Terms or brackets nested beyond the supported depth", "syntax")
BAD_CONDITION = register("bad-condition", "An expression is used where a condition is needed", "syntax")
BAD_TERM = register("bad-term", "A condition is used where a term is needed", "syntax")
BAD_ACTION = register("bad-action", "Something that is not an action in an action position", "syntax")
BAD_INHIBITION = register("bad-inhibition", "A while/until/commit_while part is repeated or empty", "syntax")
BAD_TYPE = register("bad-type", "A malformed type expression or declaration", "syntax")
TOO_MANY_ERRORS = register("too-many-errors", "Parsing stopped after too many errors", "syntax")
BAD_REPEAT = register("bad-repeat", "wait ... repeat N with N outside 1..5", "syntax")

# ---- inference and beliefs ---------------------------------------------------------
EVAL_ERROR = register("eval-error", "A runtime fault while answering a query or guard", "runtime")
BAD_FACT = register("bad-fact", "A facts file line that is not a ground fact", "runtime")
REJECTED_FACT = register("rejected-fact", "A percept or belief the BeliefStore refused", "runtime")
BAD_SCRIPT = register("bad-script", "A percept script line that cannot be read", "runtime")
BAD_LAYOUT = register("bad-layout", "A simulator layout file that cannot be used", "runtime")
BAD_TRACE = register("bad-trace", "A trace file that is not a JSONL trace of arbiter events", "runtime")
UNKNOWN_RELATION = register("unknown-relation", "A query calls a relation nothing defines", "runtime")

# ---- names (teleor check) ----------------------------------------------------------
UNDEFINED_RELATION = register("undefined-relation", "A condition calls a relation nothing defines", "names")
UNDEFINED_ACTION = register("undefined-action", "An action that is no robot action, procedure or action rule", "names")
UNDEFINED_PROCEDURE = register("undefined-procedure", "A declared procedure with no rules", "names")
UNDEFINED_TYPE = register("undefined-type", "A type name that is not defined", "names")
ARITY_MISMATCH = register("arity-mismatch", "A known name used with the wrong number of arguments", "names")
DUPLICATE_DECLARATION = register("duplicate-declaration", "A name declared or defined twice", "names")
MISSING_DECLARATION = register("missing-declaration", "A procedure without a type declaration", "names")
UNSUPPORTED_BUILTIN = register("unsupported-builtin", "A call of a TeleoR 1.0 built-in action this runtime does not provide", "names")
UNDECLARED_FUNCTION = register("undeclared-function", "A call used as a number that is no declared function", "names")
SINGLETON_VARIABLE = register("singleton-variable", "A variable that occurs only once", "names")
UNUSED_DEFINITION = register("unused-definition", "A relation, function, action or procedure nothing uses", "names")
TYPE_MISMATCH = register("type-mismatch", "A value or variable used where its type cannot be", "types")
UNBOUND_INPUT = register("unbound-input", "A `!` argument or an evaluated expression that may not be ground", "modes")
MODE_ORDER = register("mode-order", "A mode inside a moded type more restrictive than the mode around it (`?list(!int)`)", "modes")
MREL_MIXED_MODE = register("mrel-mixed-mode", "An `mrel` argument that mixes `!` and non-`!` modes (`!list(?int)`)", "modes")
UNBOUND_ACTION_VAR = register("unbound-action-var", "An action of a rule that may not be ground when the rule fires", "modes")
RESOURCE_ESCAPE = register("resource-escape", "A resource used inside a task-atomic call that is not one of its resource parameters", "resources")
ACTION_OUTSIDE_ATOMIC = register("action-outside-atomic", "A robot action between a task_start procedure and the first task-atomic call", "resources")
MISSING_TASK_START = register("missing-task-start", "Resources or task-atomic procedures without any task_start procedure", "resources")
ATOMIC_WITHOUT_GOAL = register("atomic-without-goal", "A task-atomic procedure whose first rule is not its goal with ()", "resources")
IGNORED_HOOK = register("ignored-hook", "A TeleoR 1.0 hook the program defines that this runtime never calls", "resources")
IGNORED_DIRECTIVE = register("ignored-directive", "A `?-` directive of actions, which this runtime reads and checks but does not run", "resources")
NOT_UNIVERSAL = register("not-universal", "A belief state in which no rule of a procedure fires", "guards")
DEAD_RULE = register("dead-rule", "A rule whose guard implies an earlier rule's guard: it never fires", "guards")
NO_REGRESSION = register("no-regression", "A called procedure's goal does not bring about an earlier rule of its caller", "guards")
INCONCLUSIVE = register("inconclusive", "A guard analysis query that ran out of time", "guards")
BAD_CONSTRAINT = register("bad-constraint", "A world-constraints file item that is not a `never` constraint or a helper relation", "constraints")
MESSAGE_TYPE = register("message-type", "A message handled that is not of the program's message type, or sent with a constructor no type declares", "types")
UNDECLARED_CONSTRUCTOR = register("undeclared-constructor", "A message built with a constructor no type declares, in a program without a message type", "types")
CONTRADICTORY_CONSTRAINT = register("contradictory-constraint", "World constraints that no belief state satisfies, with the program's facts", "constraints")


@dataclass(frozen=True, slots=True)
class Diagnostic:
    code: ErrorCode
    severity: Severity
    span: Span
    message: str
    file: str = "<input>"
    notes: tuple[str, ...] = field(default=())

    @staticmethod
    def error(code: ErrorCode, span: Span, message: str, file: str = "<input>",
              notes: Sequence[str] = ()) -> "Diagnostic":
        return Diagnostic(code, Severity.ERROR, span, message, file, tuple(notes))

    @staticmethod
    def warning(code: ErrorCode, span: Span, message: str, file: str = "<input>",
                notes: Sequence[str] = ()) -> "Diagnostic":
        return Diagnostic(code, Severity.WARNING, span, message, file, tuple(notes))

    def in_file(self, file: str) -> "Diagnostic":
        return Diagnostic(self.code, self.severity, self.span, self.message, file, self.notes)

    @property
    def is_error(self) -> bool:
        return self.severity is Severity.ERROR

    def to_json(self) -> dict[str, object]:
        return {
            "file": self.file,
            "line": self.span.line + 1,
            "column": self.span.column + 1,
            "end_line": self.span.end_line + 1,
            "end_column": self.span.end_column + 1,
            "severity": self.severity.value,
            "code": self.code.code,
            "message": self.message,
            "notes": list(self.notes),
        }


class DiagnosticError(Exception):
    """Raised inside a stage to abort with one or more diagnostics (never escapes the CLI)."""

    def __init__(self, diagnostics: Sequence[Diagnostic]) -> None:
        super().__init__("; ".join(d.message for d in diagnostics))
        self.diagnostics = tuple(diagnostics)


_MAX_SHOWN_LINE = 200


def _display_line(line: str) -> str:
    """Tabs become single spaces so the caret lines up; control characters become '?'."""
    out = []
    for ch in line[:_MAX_SHOWN_LINE]:
        if ch == "\t":
            out.append(" ")
        elif ch < " " or ch == "\x7f":
            out.append("?")
        else:
            out.append(ch)
    return "".join(out)


def render_text(diag: Diagnostic, source: str | None) -> str:
    """``file:line:col: severity: message  [code]`` plus the source line and a marker."""
    head = (f"{diag.file}:{diag.span.line + 1}:{diag.span.column + 1}: "
            f"{diag.severity.value}: {diag.message}  [{diag.code.code}]")
    parts = [head]
    if source is not None:
        lines = source.splitlines()
        if 0 <= diag.span.line < len(lines):
            text = _display_line(lines[diag.span.line])
            col = min(diag.span.column, len(text))
            if diag.span.end_line == diag.span.line:
                width = max(1, min(diag.span.end_column, len(text)) - col)
            else:
                width = max(1, len(text) - col)
            parts.append("    " + text)
            parts.append("    " + " " * col + "^" + "~" * (width - 1))
    for note in diag.notes:
        parts.append(f"    note: {note}")
    return "\n".join(parts)
