"""Builders for clauses (relation, function and action rules, directives) and for
procedures: TR rules, their inhibitions (``while``/``until``/``commit_while``) and their
right-hand sides (actions, timed sequences, ``wait ... repeat``, ``++`` auxiliary actions)."""

from __future__ import annotations

from typing import Any, Sequence

from lark import Token

from teleor import diagnostics as d
from teleor.diagnostics import Span
from teleor.lang import ast as A
from teleor.lang.build_base import _CONDS, unquote
from teleor.lang.build_exprs import ExprBuilders

_unquote = unquote


class RuleBuilders(ExprBuilders):
    # ---- clauses
    def head(self, meta: Any, kids: list[Any]) -> A.Call | A.Atom:
        span = self.mspan(meta)
        tok = kids[0]
        if tok.type == "FUNCTOR":
            args = kids[2] if len(kids) == 4 else []
            return A.Call(str(tok), tuple(self.term(a) for a in args), span)
        if tok.type == "QATOM":
            return A.Atom(_unquote(str(tok)), span)
        return A.Atom(str(tok), span)

    def rel_body(self, meta: Any, kids: list[Any]) -> Any:
        return ("rel", self.cond(kids[1]))

    def fun_body(self, meta: Any, kids: list[Any]) -> Any:
        return ("fun", self.term(kids[1]))

    def act_body(self, meta: Any, kids: list[Any]) -> Any:
        return ("act", kids[1])

    def clause(self, meta: Any, kids: list[Any]) -> A.Item:
        span = self.mspan(meta)
        head = kids[0]
        commit = None
        body = None
        rest = kids[1:]
        if rest and isinstance(rest[0], Token) and rest[0].type == "COMMIT":
            commit = self.cond(rest[1])
            rest = rest[2:]
        if rest:
            body = rest[0]
        if body is None:
            return A.RelRule(head, commit, None, span)
        kind, value = body
        if kind == "rel":
            return A.RelRule(head, commit, value, span)
        if kind == "fun":
            return A.FunRule(head, commit, value, span)
        return A.ActRule(head, commit, tuple(value), span)

    def directive(self, meta: Any, kids: list[Any]) -> A.Directive | A.Consult:
        acts = kids[1]
        if len(acts) == 1 and isinstance(acts[0], A.Call) and acts[0].name in (
                "consult", "pconsult") and len(acts[0].args) == 1 and isinstance(
                    acts[0].args[0], (A.Atom, A.Str)):
            arg = acts[0].args[0]
            path = arg.name if isinstance(arg, A.Atom) else arg.value
            return A.Consult(path, A.ConsultKind(acts[0].name), self.mspan(meta))
        return A.Directive(tuple(acts), self.mspan(meta))

    # ---- procedures
    def procedure(self, meta: Any, kids: list[Any]) -> A.Procedure:
        rules = tuple(k for k in kids[1:] if isinstance(k, A.TRRule))
        return A.Procedure(kids[0], rules, self.mspan(meta))

    def min_kw(self, meta: Any, kids: list[Any]) -> Token:
        return kids[0]  # type: ignore[no-any-return]

    def _inhib(self, meta: Any, kids: list[Any], kind: str) -> Any:
        cond = None
        min_time = None
        rest = kids[1:]
        if rest and not isinstance(rest[0], Token):
            cond = self.cond(rest[0])
            rest = rest[1:]
        if rest:
            min_time = self.term(rest[1])
        span = self.mspan(meta)
        if cond is None and min_time is None:
            raise self.fail(d.BAD_INHIBITION, span,
                            f"`{kids[0]}` needs a condition or a `min_time`")
        return (kind, A.Inhibit(cond, min_time, span))

    def inhib_while(self, meta: Any, kids: list[Any]) -> Any:
        return self._inhib(meta, kids, "while")

    def inhib_until(self, meta: Any, kids: list[Any]) -> Any:
        return self._inhib(meta, kids, "until")

    def inhib_commit(self, meta: Any, kids: list[Any]) -> Any:
        return self._inhib(meta, kids, "commit")

    def tr_rule(self, meta: Any, kids: list[Any]) -> A.TRRule:
        span = self.mspan(meta)
        guard = self.cond(kids[0])
        parts: dict[str, A.Inhibit] = {}
        i = 1
        while i < len(kids) and isinstance(kids[i], tuple):
            kind, inh = kids[i]
            if kind in parts:
                word = {"while": "while/or_while", "until": "until", "commit": "commit_while"}[kind]
                raise self.fail(d.BAD_INHIBITION, inh.span, f"a rule can have only one `{word}` part")
            parts[kind] = inh
            i += 1
        arrow = kids[i]
        if arrow.type == "AUXTO":
            rhs: A.RHS = A.Actions((), self.tspan(arrow))
            aux = tuple(kids[i + 1])
        else:
            rhs, aux = kids[i + 1]
        if "commit" in parts and ("while" in parts or "until" in parts):
            raise self.fail(d.BAD_INHIBITION, parts["commit"].span,
                            "`commit_while` cannot be combined with `while`/`or_while` or `until`")
        return A.TRRule(guard, rhs, aux, parts.get("while"), parts.get("until"),
                        parts.get("commit"), span)

    def rhs(self, meta: Any, kids: list[Any]) -> Any:
        body, sends = kids[0]
        aux = tuple(sends) + (tuple(kids[2]) if len(kids) > 2 else ())
        return body, aux

    def _split_sends(self, acts: list[Any]) -> tuple[tuple[A.Expr, ...], list[A.Send]]:
        for a in acts:
            if isinstance(a, A.WaitCond):
                raise self.fail(d.BAD_ACTION, a.span, "`wait(Cond)` is a QuLog action, not a "
                                "robot action; put it after `++`")
        robot = tuple(a for a in acts if not isinstance(a, A.Send))
        sends = [a for a in acts if isinstance(a, A.Send)]
        return robot, sends

    def _no_sends(self, acts: list[Any], where: str) -> tuple[A.Expr, ...]:
        for a in acts:
            if isinstance(a, A.Send):
                raise self.fail(d.BAD_ACTION, a.span,
                                f"a message send cannot be part of {where}; put it after `++`")
        return tuple(acts)

    def rhs_empty(self, meta: Any, kids: list[Any]) -> Any:
        return A.Actions((), self.mspan(meta)), []

    def rhs_actions(self, meta: Any, kids: list[Any]) -> Any:
        robot, sends = self._split_sends(kids[0])
        return A.Actions(robot, self.mspan(meta)), sends

    def rhs_wait(self, meta: Any, kids: list[Any]) -> Any:
        acts = self._no_sends(kids[0], "a `wait ... repeat` action")
        repeat = self.term(kids[4])
        if isinstance(repeat, A.Num) and not (isinstance(repeat.value, int) and 1 <= repeat.value <= 5):
            raise self.fail(d.BAD_REPEAT, repeat.span,
                            f"`repeat {repeat.value}`: the repeat count must be 1 to 5")
        return A.WaitRepeat(acts, self.term(kids[2]), repeat, self.mspan(meta)), []

    def rhs_timed_paper(self, meta: Any, kids: list[Any]) -> Any:
        steps = []
        i = 0
        while i < len(kids):
            acts = self._no_sends(kids[i], "a timed sequence")
            step_span = _acts_span(kids[i]) or self.mspan(meta)
            if i + 1 < len(kids) and kids[i + 1].type == "FOR":
                time = self.term(kids[i + 2])
                steps.append(A.TimedStep(acts, time, step_span.to(time.span)))
                i += 4  # acts FOR time SEMI
            else:
                steps.append(A.TimedStep(acts, None, step_span))
                i += 2
        return A.TimedSeq(tuple(steps), self.mspan(meta)), []

    def rhs_timed_list(self, meta: Any, kids: list[Any]) -> Any:
        steps = tuple(self.toks(kids))
        if len(steps) == 1 and steps[0].time is None:
            # `[A]`: one untimed element is just the action A
            return A.Actions(steps[0].actions, self.mspan(meta)), []
        for step in steps[:-1]:
            if step.time is None:
                raise self.fail(d.SYNTAX, step.span,
                                "only the last element of a timed sequence may be untimed; "
                                "write `Action : Seconds`")
        return A.TimedSeq(steps, self.mspan(meta)), []

    def tl_el(self, meta: Any, kids: list[Any]) -> A.TimedStep:
        acts = self._no_sends(kids[0], "a timed sequence")
        time = self.term(kids[2]) if len(kids) == 3 else None
        return A.TimedStep(acts, time, self.mspan(meta))

    def tl_acts(self, meta: Any, kids: list[Any]) -> list[Any]:
        return self.toks(kids)

    def acts(self, meta: Any, kids: list[Any]) -> list[Any]:
        return self.toks(kids)

    def send(self, meta: Any, kids: list[Any]) -> A.Send:
        return A.Send(kids[0], kids[2], False, self.mspan(meta))

    def a_call(self, meta: Any, kids: list[Any]) -> A.Call | A.WaitCond:
        args = kids[2] if len(kids) == 4 else []
        if str(kids[0]) == "wait" and len(args) == 1 and isinstance(args[0], _CONDS):
            return A.WaitCond(self.cond(args[0]), self.mspan(meta))
        return self.call(meta, kids)

    def a_atom(self, meta: Any, kids: list[Any]) -> A.Atom:
        return A.Atom(str(kids[0]), self.mspan(meta))

    def a_qatom(self, meta: Any, kids: list[Any]) -> A.Atom:
        return A.Atom(_unquote(str(kids[0])), self.mspan(meta))

    def a_var(self, meta: Any, kids: list[Any]) -> A.Var:
        return A.Var(str(kids[0]), self.mspan(meta))

    def a_handle(self, meta: Any, kids: list[Any]) -> A.Handle:
        return self.handle(meta, kids)

    def act_seq(self, meta: Any, kids: list[Any]) -> list[Any]:
        # in a QuLog action sequence `wait(C)` waits for condition C
        return [self.qact(a) for a in self.toks(kids)]

    def global_update(self, meta: Any, kids: list[Any]) -> A.GlobalUpdate:
        name = str(kids[0]).lstrip("$")
        return A.GlobalUpdate(name, str(kids[1]), self.term(kids[2]), self.mspan(meta))

    def forall_act(self, meta: Any, kids: list[Any]) -> A.ForallAct:
        # FORALL var_list LBRACE expr LEADSTO act_seq RBRACE
        return A.ForallAct(tuple(kids[1]), self.cond(kids[3]), tuple(kids[5]), self.mspan(meta))


def _acts_span(acts: Sequence[Any]) -> Span | None:
    spans = [a.span for a in acts if hasattr(a, "span")]
    return spans[0].to(spans[-1]) if spans else None
