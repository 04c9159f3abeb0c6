"""Modes inside moded types (TeleoR 1.0 manual, 5.1 and 4.10.2.3).

``!list(?int)`` gives the list and lets its elements be variables: modes may become less
restrictive inward (``!`` before ``?`` before ``??``), never more, so ``?list(!int)`` and
``??list(?int)`` are errors (``mode-order``).  The modes of a code type's parameters
(``!rel(!int)``) are the passed relation's own and start afresh.

A memoised relation remembers, for each call, every answer of the call with its non-``!``
arguments replaced by new variables.  An argument whose moded type mixes ``!`` and non-``!``
modes (``!list(?int)``) falls between the two, so the manual forbids such modes in ``mrel``
declarations (``mrel-mixed-mode``).  ``?list(??int)`` is not mixed: the whole argument is
non-``!`` and is replaced by a variable.
"""

from __future__ import annotations

from typing import Iterator

from teleor import diagnostics as d
from teleor.diagnostics import NO_SPAN, Diagnostic, Span
from teleor.lang import ast as A

RESTRICTIVE = {"!": 2, "?": 1, "??": 0}
"""How restrictive a mode is: an inner mode may be as restrictive as the one around it, or
less."""


def _nested(t: A.TypeExpr, outer: str, where: Span) -> Iterator[tuple[str, str, A.TypeExpr, Span]]:
    """Each mode written inside ``t`` (not inside a code type's parameters), with the mode
    around it, the type it annotates, and the nearest span."""
    stack: list[tuple[A.TypeExpr, str]] = [(t, outer)]
    while stack:
        x, around = stack.pop()
        span = x.span if x.span != NO_SPAN else where
        if isinstance(x, A.TypeApp):
            for i, arg in enumerate(x.args):
                m = x.arg_modes[i] if i < len(x.arg_modes) else ""
                if m:
                    yield m, around, arg, arg.span if arg.span != NO_SPAN else span
                stack.append((arg, m or around))
        elif isinstance(x, A.TupleType):
            stack.extend((item, around) for item in x.items)


def _code_params(t: A.TypeExpr) -> Iterator[A.ArgType]:
    """The parameters of every code type inside ``t`` (their modes start afresh)."""
    stack: list[A.TypeExpr] = [t]
    while stack:
        x = stack.pop()
        if isinstance(x, A.TypeApp):
            stack.extend(x.args)
        elif isinstance(x, A.TupleType):
            stack.extend(x.items)
        elif isinstance(x, A.CodeType):
            for p in x.params:
                yield p
                stack.append(p.type)
            if x.result is not None:
                stack.append(x.result)


def check_nested_modes(prog: A.Program, file: str) -> list[Diagnostic]:
    out: list[Diagnostic] = []
    for it in prog.items:
        if not isinstance(it, A.Decl) or it.params is None:
            continue
        params = list(it.params)
        params += [p for q in it.params for p in _code_params(q.type)]
        for p in params:
            where = p.span if p.span != NO_SPAN else it.span
            for m, around, _t, span in _nested(p.type, p.mode, where):
                if RESTRICTIVE[m] > RESTRICTIVE[around]:
                    out.append(Diagnostic.error(
                        d.MODE_ORDER, span,
                        f"mode `{m}` inside `{around}` in the declaration of `{it.name}`: "
                        f"modes may only become less restrictive inward (`!`, then `?`, "
                        f"then `??`)", file))
        if it.memo and it.kind == "rel":
            for i, p in enumerate(it.params, start=1):
                ground = p.mode == "!"
                where = p.span if p.span != NO_SPAN else it.span
                inner = sorted({m for m, _a, _t, _s in _nested(p.type, p.mode, where)
                                if (m == "!") != ground})
                if inner:
                    out.append(Diagnostic.error(
                        d.MREL_MIXED_MODE, where,
                        f"argument {i} of mrel `{it.name}` has mixed modes (outer "
                        f"`{p.mode}`, inner `{'`, `'.join(inner)}`): a memoised relation's "
                        f"arguments are wholly `!` or wholly non-`!`; declare it `rel`", file))
    return out
