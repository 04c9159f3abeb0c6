"""The shared part of the parse-tree-to-AST builder: positions, errors, and the checks
between conditions and terms."""

from __future__ import annotations

import ast as pyast
from typing import Any, Sequence

from lark import Token

from teleor import diagnostics as d
from teleor.diagnostics import Diagnostic, DiagnosticError, Span
from teleor.lang import ast as A

_CONDS = (A.Conj, A.Not, A.Once, A.NotExists, A.Forall, A.Compare, A.Exists, A.PatternMatch,
          A.QueryAt)
_COND_SET = frozenset(_CONDS)
_new_span = tuple.__new__  # Span is a named tuple: built without its Python-level __new__
_NOT_CONDS = (A.Num, A.Str, A.BinOp, A.Neg, A.ListExpr, A.TupleExpr, A.GlobalRef, A.Handle,
              A.Comprehension, A.SetExpr, A.SetComprehension, A.UnOp)


def describe(node: object) -> str:
    """A short name for a node, for messages."""
    names = {
        A.Num: "a number", A.Str: "a string", A.BinOp: "an arithmetic expression",
        A.Neg: "a negated number", A.ListExpr: "a list", A.TupleExpr: "a tuple",
        A.GlobalRef: "a $global", A.Handle: "an agent address", A.Comprehension: "a list comprehension",
        A.Conj: "a conjunction (`&`)", A.Not: "a `not` condition", A.Once: "a `once` condition",
        A.NotExists: "a `not exists` condition", A.Forall: "a `forall` condition",
        A.Compare: "a comparison", A.Exists: "an `exists` condition",
        A.PatternMatch: "a `=?` pattern match", A.QueryAt: "a `query_at` query",
        A.SetExpr: "a set", A.SetComprehension: "a set comprehension",
        A.UnOp: "an operator expression",
    }
    return names.get(type(node), "this")


class BuildBase:
    """Positions and term/condition checks for the builders.  ``line0``/``col0`` place
    the item in the file."""

    def __init__(self, file: str, line0: int, col0: int) -> None:
        self.file = file
        self.line0 = line0
        self.col0 = col0
        self.last_span = Span(line0, col0, line0, col0 + 1)
        self.chunk = ""

    # ---- positions
    def tspan(self, tok: Token) -> Span:
        line = (tok.line or 1) - 1
        end_line = (tok.end_line or tok.line or 1) - 1
        col = (tok.column or 1) - 1 + (self.col0 if line == 0 else 0)
        end_col = (tok.end_column or tok.column or 1) - 1 + (self.col0 if end_line == 0 else 0)
        return Span(line + self.line0, col, end_line + self.line0, end_col)

    def mspan(self, meta: Any) -> Span:
        """The span of a subtree: ``meta`` is a lark-style meta (``line``, ``column``,
        ``end_line``, ``end_column``, ``empty``) or the fast driver's pair of the subtree's
        first and last tokens."""
        if type(meta) is tuple:
            first, last = meta
            if first is not None:  # the common case, in one expression, the tuple built in C
                line = first.line
                end_line = last.end_line
                return _new_span(Span, (line - 1 + self.line0,
                                        first.column - 1 + (self.col0 if line == 1 else 0),
                                        end_line - 1 + self.line0,
                                        last.end_column - 1 + (self.col0 if end_line == 1 else 0)))
            return Span(self.line0, self.col0, self.line0, self.col0)
        if getattr(meta, "empty", True):
            return Span(self.line0, self.col0, self.line0, self.col0)
        line = meta.line - 1
        end_line = meta.end_line - 1
        col = meta.column - 1
        end_col = meta.end_column - 1
        if line == 0:
            col += self.col0
        if end_line == 0:
            end_col += self.col0
        return Span(line + self.line0, col, end_line + self.line0, end_col)

    def fail(self, code: d.ErrorCode, span: Span, message: str) -> DiagnosticError:
        return DiagnosticError([Diagnostic.error(code, span, message, self.file)])

    # ---- checks between conditions and terms
    def term(self, x: Any) -> A.Expr:
        if type(x) in _COND_SET:  # AST node classes are never subclassed
            raise self.fail(d.BAD_TERM, x.span,
                            f"{describe(x)} cannot be used as a term here; "
                            "conditions belong in guards and rule bodies")
        return x  # type: ignore[no-any-return]

    def cond(self, x: Any) -> A.Cond:
        if isinstance(x, A.Call) and x.name in ("not", "once") and len(x.args) == 1:
            inner = self.cond(x.args[0])
            return A.Not(inner, x.span) if x.name == "not" else A.Once(inner, x.span)
        if isinstance(x, _NOT_CONDS):
            raise self.fail(d.BAD_CONDITION, x.span,
                            f"{describe(x)} is not a condition; a guard or body needs a "
                            "call, a comparison or `true`")
        return x  # type: ignore[no-any-return]

    def qact(self, a: Any) -> Any:
        """A QuLog action: there, ``wait(C)`` waits for condition C."""
        if isinstance(a, A.Call) and a.name == "wait" and len(a.args) == 1 \
                and isinstance(a.args[0], (A.Call, A.Atom, A.Var)):
            return A.WaitCond(self.cond(a.args[0]), a.span)
        return a

    @staticmethod
    def toks(kids: Sequence[Any]) -> list[Any]:
        return [k for k in kids if not isinstance(k, Token)]



def unquote(text: str) -> str:
    """The value of a quoted atom or string, with backslash escapes decoded."""
    quote = text[0]
    body = text[1:-1]
    if "\\" not in body:
        return body
    try:
        value = pyast.literal_eval(quote + body + quote)
    except (ValueError, SyntaxError):
        return body
    return str(value)
