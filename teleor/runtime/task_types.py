"""A task's start call against its procedure's declared argument types.

Every way of starting a task -- ``teleor run``, ``teleor trace``, ``teleor agent``, the
shell's ``start`` and the Python API's ``start_task`` -- refuses a call whose arguments are
not of the types the procedure declares (``makeTower(arm3, [1], table1)`` where ``arm ::=
arm1 | arm2``), with the same message."""

from __future__ import annotations

from teleor.lang import ast as A
from teleor.logic.builtins import TypeTable
from teleor.logic.terms import Struct, Term, deref, list_items, term_text
from teleor.runtime.program import Program

_PROCEDURE_KINDS = frozenset(("tel", "tel_start", "tel_atomic"))


def type_text(t: A.TypeExpr) -> str:
    """A type as a program writes it."""
    from teleor.lang.printer import Printer
    return Printer("teleor1").type(t)


def type_def(types: TypeTable, t: A.TypeExpr) -> str:
    """A type for a message: `block` ::= 1..10 (its definition when it has one)."""
    if isinstance(t, A.TypeName) and t.name in types.defs:
        body = types.defs[t.name].body
        if isinstance(body, A.Range):
            return f"`{t.name}` ::= {body.lo}..{body.hi}"
        return f"`{t.name}` ::= " + " | ".join(type_text(x) for x in body.items)
    return f"`{type_text(t)}`"


def task_call_problem(program: Program, call: Term) -> str | None:
    """Why the task call ``call`` does not fit its procedure's declared types, or None."""
    c = deref(call)
    if type(c) is not Struct:
        return None
    decl = next((it for it in program.ast.items
                 if isinstance(it, A.Decl) and it.kind in _PROCEDURE_KINDS
                 and it.params is not None and it.name == c.name
                 and len(it.params) == len(c.args)), None)
    if decl is None or decl.params is None:
        return None
    types = TypeTable.from_program(program.ast)
    for i, (arg, p) in enumerate(zip(c.args, decl.params), start=1):
        if types.member(arg, p.type):
            continue
        t = p.type
        items = list_items(arg)
        if isinstance(t, A.TypeApp) and t.name == "list" and items is not None:
            bad = next((x for x in items if not types.member(x, t.args[0])), None)
            if bad is not None:
                return (f"`{term_text(c)}`: argument {i} `{term_text(arg)}` is not of type "
                        f"`{type_text(t)}`: `{term_text(bad)}` is not of type "
                        f"{type_def(types, t.args[0])}")
        return (f"`{term_text(c)}`: argument {i} `{term_text(arg)}` is not of type "
                f"{type_def(types, t)}")
    return None
