"""Builders for the paper's expressions: conjunctions, ``not``/``once``/``forall``,
comparisons, arithmetic, lists and comprehensions, calls, atoms, numbers and strings."""

from __future__ import annotations

import sys
from typing import Any

from teleor import diagnostics as d
from teleor.diagnostics import Span
from teleor.lang import ast as A
from teleor.lang.build_base import BuildBase, unquote

_unquote = unquote


class ExprBuilders(BuildBase):
    # ---- expressions
    def conj(self, meta: Any, kids: list[Any]) -> A.Conj:
        items: list[A.Cond] = []
        for k in self.toks(kids):
            c = self.cond(k)
            if isinstance(c, A.Conj):
                items.extend(c.items)
            else:
                items.append(c)
        return A.Conj(tuple(items), self.mspan(meta))

    def once(self, meta: Any, kids: list[Any]) -> A.Once:
        return A.Once(self.cond(kids[1]), self.mspan(meta))

    def forall(self, meta: Any, kids: list[Any]) -> A.Forall:
        return A.Forall(tuple(kids[1]), self.cond(kids[3]), self.cond(kids[5]), self.mspan(meta))

    def compare(self, meta: Any, kids: list[Any]) -> A.Compare:
        return A.Compare(str(kids[1]), self.term(kids[0]), self.term(kids[2]), self.mspan(meta))

    def binop(self, meta: Any, kids: list[Any]) -> A.BinOp:
        return A.BinOp(str(kids[1]), self.term(kids[0]), self.term(kids[2]), self.mspan(meta))

    def neg(self, meta: Any, kids: list[Any]) -> A.Expr:
        operand = self.term(kids[1])
        span = self.mspan(meta)
        if isinstance(operand, A.Num) and not isinstance(operand.value, bool):
            return A.Num(-operand.value, span)
        return A.Neg(operand, span)

    def var(self, meta: Any, kids: list[Any]) -> A.Var:
        return A.Var(str(kids[0]), self.mspan(meta))

    def atom(self, meta: Any, kids: list[Any]) -> A.Atom:
        return A.Atom(str(kids[0]), self.mspan(meta))

    def qatom(self, meta: Any, kids: list[Any]) -> A.Atom:
        return A.Atom(_unquote(str(kids[0])), self.mspan(meta))

    def string(self, meta: Any, kids: list[Any]) -> A.Str:
        return A.Str(_unquote(str(kids[0])), self.mspan(meta))

    def _int(self, text: str, span: Span) -> int:
        try:
            return int(text)
        except ValueError:  # over Python's digit limit for converting text to int
            raise self.fail(d.SYNTAX, span, f"an integer of {len(text)} digits is too long "
                            f"(at most {sys.get_int_max_str_digits() or len(text)} digits)"
                            ) from None

    def int_(self, meta: Any, kids: list[Any]) -> A.Num:
        return A.Num(self._int(str(kids[0]), self.mspan(meta)), self.mspan(meta))

    def float_(self, meta: Any, kids: list[Any]) -> A.Num:
        value = float(kids[0])
        if value != value or value in (float("inf"), float("-inf")):
            raise self.fail(d.SYNTAX, self.mspan(meta), f"number `{kids[0]}` is out of range")
        return A.Num(value, self.mspan(meta))

    def global_ref(self, meta: Any, kids: list[Any]) -> A.GlobalRef:
        return A.GlobalRef(str(kids[0])[1:], self.mspan(meta))

    def handle(self, meta: Any, kids: list[Any]) -> A.Handle:
        text = str(kids[0])
        thread = None
        if ":" in text.split("@", 1)[0]:
            thread, text = text.split(":", 1)
        name, host = text.split("@", 1)
        return A.Handle(name, host, thread, self.mspan(meta))

    def call(self, meta: Any, kids: list[Any]) -> A.Call:
        args = kids[2] if len(kids) == 4 else []
        return A.Call(str(kids[0]), tuple([self.term(a) for a in args]), self.mspan(meta))

    def paren(self, meta: Any, kids: list[Any]) -> Any:
        return kids[1]

    def tuple(self, meta: Any, kids: list[Any]) -> A.TupleExpr:
        return A.TupleExpr((self.term(kids[1]), *(self.term(a) for a in kids[3])),
                           self.mspan(meta))

    def list_empty(self, meta: Any, kids: list[Any]) -> A.ListExpr:
        return A.ListExpr((), None, self.mspan(meta))

    def list_el(self, meta: Any, kids: list[Any]) -> Any:
        return self.term(kids[0])

    def list_rest(self, meta: Any, kids: list[Any]) -> Any:
        tail = self.term(kids[1]) if len(kids) == 2 else A.Var("_", self.mspan(meta))
        return ("rest", tail, self.mspan(meta))

    def _list(self, meta: Any, els: list[Any], tail: A.Expr | None) -> A.ListExpr:
        items: list[A.Expr] = []
        for i, el in enumerate(els):
            if isinstance(el, tuple):
                if i != len(els) - 1 or tail is not None:
                    raise self.fail(d.SYNTAX, el[2], "`..Tail` can only end a list: `[H, ..T]`")
                if i == 0:
                    raise self.fail(d.SYNTAX, el[2], "`[..T]` needs an element first: `[H, ..T]`")
                tail = el[1]
            else:
                items.append(el)
        return A.ListExpr(tuple(items), tail, self.mspan(meta))

    def list_(self, meta: Any, kids: list[Any]) -> A.ListExpr:
        return self._list(meta, self.toks(kids), None)

    def list_bar(self, meta: Any, kids: list[Any]) -> A.ListExpr:
        els = self.toks(kids)
        return self._list(meta, els[:-1], self.term(els[-1]))

    def comprehension(self, meta: Any, kids: list[Any]) -> A.Comprehension:
        return A.Comprehension(self.term(kids[1]), self.cond(kids[3]), self.mspan(meta))

    def wait_term(self, meta: Any, kids: list[Any]) -> A.Call:
        span = self.mspan(meta)
        n = self.term(kids[3])
        return A.Call("wait", (self.term(kids[1]), A.Call("repeat", (n,), n.span)), span)

    def args(self, meta: Any, kids: list[Any]) -> list[Any]:
        # raw: each user checks its arguments are terms (``wait(Cond)`` takes a condition)
        return self.toks(kids)

    def var_list(self, meta: Any, kids: list[Any]) -> list[A.Var]:
        return [A.Var(str(t), self.tspan(t)) for t in kids if t.type == "VAR"]
