"""Builders for the QuLog action language: ``{}`` blocks, ``case``/``wait_case``,
``wait(Cond)``, ``receive``, ``try ... except``, ``repeat ... until``, ``atomic_action``,
``?(Cond)``, ``Msg from Addr``, ``to_thread`` sends, and consulting other files."""

from __future__ import annotations

from typing import Any

from lark import Token

from teleor import diagnostics as d
from teleor.lang import ast as A
from teleor.lang.build_base import BuildBase, unquote


class ActionBuilders(BuildBase):
    def block(self, meta: Any, kids: list[Any]) -> A.Block:
        acts = next((k for k in kids if isinstance(k, list)), [])
        return A.Block(tuple(acts), self.mspan(meta))

    def atomic_action(self, meta: Any, kids: list[Any]) -> A.AtomicAction:
        return A.AtomicAction(self.qact(kids[1]), self.mspan(meta))

    def case_alt(self, meta: Any, kids: list[Any]) -> A.CaseAlt:
        return A.CaseAlt(self.cond(kids[0]), tuple(kids[2]), span=self.mspan(meta))

    def timeout_alt(self, meta: Any, kids: list[Any]) -> tuple[A.Expr, tuple[A.Action, ...]]:
        return self.term(kids[1]), tuple(kids[3])

    def _case(self, meta: Any, kids: list[Any], kind: str) -> A.Case:
        alts = tuple(k for k in kids if isinstance(k, A.CaseAlt))
        timeout = next((k for k in kids if isinstance(k, tuple)), None)
        if timeout is None:
            return A.Case(A.CaseKind(kind), alts, span=self.mspan(meta))
        return A.Case(A.CaseKind(kind), alts, timeout[0], timeout[1], self.mspan(meta))

    def case_(self, meta: Any, kids: list[Any]) -> A.Case:
        return self._case(meta, kids, "case")

    def wait_case(self, meta: Any, kids: list[Any]) -> A.Case:
        return self._case(meta, kids, "wait_case")

    def receive(self, meta: Any, kids: list[Any]) -> A.Case:
        return self._case(meta, kids, "receive")

    def _recv(self, meta: Any, kids: list[Any], query: bool) -> A.CaseAlt:
        # act_term (FROM | FROM_THREAD) act_term (COMMIT unary)? LEADSTO act_seq
        msg, word, sender = kids[0], kids[1], kids[2]
        test = self.cond(kids[4]) if isinstance(kids[3], Token) and kids[3].type == "COMMIT" \
            else None
        return A.CaseAlt(msg, tuple(kids[-1]), sender, str(word) == "from_thread", query, test,
                         self.mspan(meta))

    def recv_alt(self, meta: Any, kids: list[Any]) -> A.CaseAlt:
        return self._recv(meta, kids, False)

    def recv_query(self, meta: Any, kids: list[Any]) -> A.CaseAlt:
        if str(kids[0]) != "query":
            raise self.fail(d.SYNTAX, self.tspan(kids[0]), f"expected `query` or a message "
                            f"pattern, not `{kids[0]}`")
        return self._recv(meta, kids[1:], True)

    def except_alt(self, meta: Any, kids: list[Any]) -> A.CaseAlt:
        test = self.cond(kids[2]) if len(kids) == 5 else None
        return A.CaseAlt(kids[0], tuple(kids[-1]), test=test, span=self.mspan(meta))

    def try_(self, meta: Any, kids: list[Any]) -> A.Try:
        return A.Try(self.qact(kids[1]), tuple(k for k in kids if isinstance(k, A.CaseAlt)),
                     self.mspan(meta))

    def repeat_(self, meta: Any, kids: list[Any]) -> A.Repeat:
        until = self.cond(kids[3]) if len(kids) == 4 else None
        return A.Repeat(self.qact(kids[1]), until, self.mspan(meta))

    def query_act(self, meta: Any, kids: list[Any]) -> A.QueryAct:
        return A.QueryAct(self.cond(kids[2]), self.mspan(meta))

    def receive_one(self, meta: Any, kids: list[Any]) -> A.ReceiveOne:
        test = self.cond(kids[4]) if len(kids) == 5 else None
        return A.ReceiveOne(kids[0], kids[2], str(kids[1]) == "from_thread", test,
                            self.mspan(meta))

    def send_thread(self, meta: Any, kids: list[Any]) -> A.Send:
        return A.Send(kids[0], kids[2], True, self.mspan(meta))

    def a_var_call(self, meta: Any, kids: list[Any]) -> A.Apply:
        tok = kids[0]
        args = kids[2] if len(kids) == 4 else []
        return A.Apply(A.Var(str(tok), self.tspan(tok)), tuple(self.term(a) for a in args),
                       self.mspan(meta))

    def a_string(self, meta: Any, kids: list[Any]) -> A.Str:
        return A.Str(unquote(str(kids[0])), self.mspan(meta))

    # ---- consulting
    def consult_name(self, meta: Any, kids: list[Any]) -> str:
        tok = kids[0]
        return unquote(str(tok)) if tok.type in ("QATOM", "STRING") else str(tok)

    def consult_list(self, meta: Any, kids: list[Any]) -> list[A.Consult]:
        span = self.mspan(meta)
        return [A.Consult(k, A.ConsultKind.CONSULT, span) for k in kids
                if isinstance(k, str) and not isinstance(k, Token)]

    def consult_word(self, meta: Any, kids: list[Any]) -> A.Consult:
        word = str(kids[1])
        if word not in ("consult", "pconsult"):
            raise self.fail(d.SYNTAX, self.tspan(kids[1]),
                            f"`?- {word} ...`: a directive runs actions; `consult F` and "
                            "`pconsult F` load files")
        return A.Consult(kids[2], A.ConsultKind(word), self.mspan(meta))
