"""A task's goal in program syntax: its procedure's first rule's guard, with the task's
arguments in place of the head's variables (the status table, the pictures' captions and
the run's state show it)."""

from __future__ import annotations

from teleor.lang import ast as A
from teleor.lang.printer import Printer
from teleor.logic.terms import CONS, Struct, Term, deref, list_items, term_text


class _Bound(Printer):
    """Prints an expression with the variables of ``bindings`` replaced by their values
    (a list pattern ``[B, ..Bs]`` with ``Bs`` bound to a list prints as one list)."""

    def __init__(self, bindings: dict[str, Term]) -> None:
        super().__init__("paper")
        self.bindings = bindings

    def expr(self, e: object) -> str:
        if isinstance(e, A.Var) and e.name in self.bindings:
            return term_text(self.bindings[e.name])
        if isinstance(e, A.ListExpr) and isinstance(e.tail, A.Var) and \
                e.tail.name in self.bindings:
            rest = list_items(self.bindings[e.tail.name])
            if rest is not None:
                return "[" + ", ".join([self.expr(i) for i in e.items]
                                       + [term_text(x) for x in rest]) + "]"
        return super().expr(e)


def _bind(pattern: object, value: Term, out: dict[str, Term]) -> None:
    """The variables of a procedure head's argument pattern, matched against a call's."""
    v = deref(value)
    if isinstance(pattern, A.Var):
        if pattern.name != "_":
            out.setdefault(pattern.name, v)
    elif isinstance(pattern, A.Call) and type(v) is Struct and v.name == pattern.name \
            and len(v.args) == len(pattern.args):
        for p, a in zip(pattern.args, v.args):
            _bind(p, a, out)
    elif isinstance(pattern, A.ListExpr):
        cur: Term = v
        for item in pattern.items:
            c = deref(cur)
            if type(c) is not Struct or c.name != CONS or len(c.args) != 2:
                return
            _bind(item, c.args[0], out)
            cur = c.args[1]
        if pattern.tail is not None:
            _bind(pattern.tail, cur, out)
    elif isinstance(pattern, A.TupleExpr) and type(v) is Struct and \
            len(v.args) == len(pattern.items):
        for p, a in zip(pattern.items, v.args):
            _bind(p, a, out)


def goal_text(program: A.Program, call: Term) -> str:
    """The goal of a task: its procedure's first rule's guard, the call's arguments in
    place of the head's variables (``tower([1, 2, 3], table1)``); "" without one."""
    c = deref(call)
    name, args = (c.name, c.args) if type(c) is Struct else (term_text(c), ())
    for it in program.items:
        if isinstance(it, A.Procedure) and it.rules:
            head = it.head
            hname, hargs = (head.name, head.args) if isinstance(head, A.Call) else (
                getattr(head, "name", ""), ())
            if hname == name and len(hargs) == len(args):
                bindings: dict[str, Term] = {}
                for p, a in zip(hargs, args):
                    _bind(p, a, bindings)
                return _Bound(bindings).expr(it.rules[0].guard)
    return ""
