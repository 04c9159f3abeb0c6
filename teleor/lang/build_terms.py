"""Builders for the TeleoR 1.0 terms and conditions beyond the paper's: ``=?`` pattern
matches, ``exists``, sets and set comprehensions, ``#`` and ``\\``, curried calls and calls
through variables, ``listof``, ``query_at``."""

from __future__ import annotations

from typing import Any

from lark import Token

from teleor import diagnostics as d
from teleor.lang import ast as A
from teleor.lang.build_base import BuildBase


class TermBuilders(BuildBase):
    # ---- conditions
    def not_(self, meta: Any, kids: list[Any]) -> A.Cond:
        inner = self.cond(kids[1])
        if isinstance(inner, A.Exists):
            return A.NotExists(inner.vars, inner.cond, self.mspan(meta))
        return A.Not(inner, self.mspan(meta))

    def exists_(self, meta: Any, kids: list[Any]) -> A.Exists:
        return A.Exists(tuple(kids[1]), self.cond(kids[2]), self.mspan(meta))

    def pat_sep(self, meta: Any, kids: list[Any]) -> Token:
        return kids[0]  # type: ignore[no-any-return]

    def pat_seg(self, meta: Any, kids: list[Any]) -> A.PatSeg:
        # power (SLASH power)? (COMMIT unary)?
        term = self.term(kids[0])
        regex = None
        test = None
        rest = kids[1:]
        if rest and isinstance(rest[0], Token) and rest[0].type == "SLASH":
            regex = self.term(rest[1])
            rest = rest[2:]
        if rest:
            test = self.cond(rest[1])
        return A.PatSeg(term, regex, test, self.mspan(meta))

    def pattern_match(self, meta: Any, kids: list[Any]) -> A.PatternMatch:
        subject = self.term(kids[0])
        segs = [k for k in kids[2:] if isinstance(k, A.PatSeg)]
        seps = {str(k).rstrip("?") for k in kids[2:] if isinstance(k, Token)}
        span = self.mspan(meta)
        if len(seps) > 1:
            raise self.fail(d.SYNTAX, span, "a `=?` pattern splits either a list (`<>`) or a "
                            "string (`++`), not both")
        op = seps.pop()
        for s in segs:
            if s.regex is not None and op != "++":
                raise self.fail(d.SYNTAX, s.span, "`Pattern/RegExp` is for string patterns "
                                "(`++`); in a list pattern `/` is not allowed")
        return A.PatternMatch(subject, op, tuple(segs), span)

    def qa_vars(self, meta: Any, kids: list[Any]) -> list[tuple[A.Var, A.TypeExpr]]:
        out = []
        toks = list(kids)
        i = 0
        while i < len(toks):
            tok = toks[i]
            if isinstance(tok, Token) and tok.type == "VAR":
                out.append((A.Var(str(tok), self.tspan(tok)), toks[i + 2]))
                i += 3
            else:
                i += 1
        return out

    def query_at(self, meta: Any, kids: list[Any]) -> A.QueryAt:
        return A.QueryAt(self.cond(kids[0]), self.term(kids[2]), (), None, self.mspan(meta))

    def query_at_vars(self, meta: Any, kids: list[Any]) -> A.QueryAt:
        count = None
        rest = kids[1:]
        if isinstance(rest[0], Token) and rest[0].type == "INT":
            count = A.Num(int(rest[0]), self.tspan(rest[0]))
            rest = rest[2:]
        vars_ = tuple(rest[0])
        cond = self.cond(rest[2])
        return A.QueryAt(cond, self.term(rest[5]), vars_, count, self.mspan(meta))

    # ---- terms
    def unop(self, meta: Any, kids: list[Any]) -> A.UnOp:
        return A.UnOp(str(kids[0]), self.term(kids[1]), self.mspan(meta))

    def _arg_groups(self, kids: list[Any]) -> list[list[A.Expr]]:
        """The argument lists of ``f(a)(b, c)``: one list per bracket pair."""
        groups: list[list[A.Expr]] = [[]]
        for k in kids:
            if isinstance(k, Token):
                if k.type == "CURRY":
                    groups.append([])
                continue
            groups[-1] = [self.term(x) for x in k]
        return groups

    def curried_call(self, meta: Any, kids: list[Any]) -> A.Expr:
        groups = self._arg_groups(kids[2:])
        span = self.mspan(meta)
        fn: A.Expr = A.Call(str(kids[0]), tuple(groups[0]), span)
        for g in groups[1:]:
            fn = A.Apply(fn, tuple(g), span)
        return fn

    def var_call(self, meta: Any, kids: list[Any]) -> A.Expr:
        groups = self._arg_groups(kids[2:])
        span = self.mspan(meta)
        tok = kids[0]
        fn: A.Expr = A.Var(str(tok), self.tspan(tok))
        for g in groups:
            fn = A.Apply(fn, tuple(g), span)
        return fn

    def listof(self, meta: Any, kids: list[Any]) -> A.Compare:
        # listof(Result, Template :: Cond) is Result = [Template :: Cond]
        span = self.mspan(meta)
        comp = A.Comprehension(self.term(kids[4]), self.cond(kids[6]), span)
        return A.Compare("=", self.term(kids[2]), comp, span)

    def set_(self, meta: Any, kids: list[Any]) -> A.SetExpr:
        items = [self.term(x) for k in kids if not isinstance(k, Token) for x in k]
        return A.SetExpr(tuple(items), self.mspan(meta))

    def set_comprehension(self, meta: Any, kids: list[Any]) -> A.SetComprehension:
        return A.SetComprehension(self.term(kids[1]), self.cond(kids[3]), self.mspan(meta))
