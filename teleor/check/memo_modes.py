"""Mixed modes in ``mrel`` declarations (TeleoR 1.0 manual, 4.10.2.3).

A memoised relation remembers, for each call, every answer of the call with its non-``!``
arguments replaced by new variables.  An argument whose moded type mixes ``!`` and non-``!``
modes (``!list(?int)``: the list is given, its elements may be variables; ``?list(!int)``)
falls between the two, so the manual forbids such modes in ``mrel`` declarations; this
pass reports each one (an error).  ``?list(??int)`` is not mixed: the whole argument is
non-``!`` and is replaced by a variable.  The modes inside a code type (``!rel(?int)``) are the
modes of the relation passed, not of the argument itself, and are not looked at.
"""

from __future__ import annotations

from typing import Iterator

from teleor import diagnostics as d
from teleor.diagnostics import NO_SPAN, Diagnostic
from teleor.lang import ast as A


def _inner_modes(t: A.TypeExpr) -> Iterator[str]:
    """The mode annotations given inside the type ``t`` (not inside code types)."""
    stack: list[A.TypeExpr] = [t]
    while stack:
        x = stack.pop()
        if isinstance(x, A.TypeApp):
            yield from (m for m in x.arg_modes if m)
            stack.extend(x.args)
        elif isinstance(x, A.TupleType):
            stack.extend(x.items)


def check_memo_modes(prog: A.Program, file: str) -> list[Diagnostic]:
    out: list[Diagnostic] = []
    for it in prog.items:
        if not (isinstance(it, A.Decl) and it.memo and it.kind == "rel"
                and it.params is not None):
            continue
        for i, p in enumerate(it.params, start=1):
            ground = p.mode == "!"
            inner = sorted({m for m in _inner_modes(p.type) if (m == "!") != ground})
            if inner:
                span = p.span if p.span != NO_SPAN else it.span
                out.append(Diagnostic.error(
                    d.MREL_MIXED_MODE, span,
                    f"argument {i} of mrel `{it.name}` has mixed modes (outer `{p.mode}`, "
                    f"inner `{'`, `'.join(inner)}`): a memoised relation's arguments are "
                    f"wholly `!` or wholly non-`!`; declare it `rel`", file))
    return out
