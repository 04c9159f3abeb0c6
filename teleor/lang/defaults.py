"""``default`` arguments: ``rel range(N: ?int, From: !int, To: !int, Step: !int default 1)``
also defines ``range/3``, as the rule ``range(N, From, To) <= range(N, From, To, 1)`` (a
function or action likewise).  :func:`default_items` makes those declarations and rules;
loading a program (:func:`teleor.lang.consult.load_file`) adds them."""

from __future__ import annotations

from teleor.lang import ast as A


def shorter_keys(prog: A.Program) -> set[tuple[str, int]]:
    """The name/arity of every call form that default arguments allow."""
    return {(d.name, len(d.params)) for d in default_items(prog) if isinstance(d, A.Decl)
            and d.params is not None}


def default_items(prog: A.Program) -> list[A.Item]:
    out: list[A.Item] = []
    declared = {(it.name, len(it.params)) for it in prog.items
                if isinstance(it, A.Decl) and it.params is not None}
    for it in prog.items:
        if not isinstance(it, A.Decl) or it.params is None or it.kind not in ("rel", "fun", "act"):
            continue
        params = it.params
        n = len(params)
        k = n
        while k > 0 and params[k - 1].default is not None:
            k -= 1
            if (it.name, k) in declared:
                continue
            vs = tuple(A.Var(p.name or f"A{i + 1}_", it.span) for i, p in enumerate(params[:k]))
            full = vs + tuple(p.default for p in params[k:] if p.default is not None)
            head: A.Call | A.Atom = A.Call(it.name, vs, it.span) if k else A.Atom(it.name, it.span)
            call = A.Call(it.name, full, it.span)
            out.append(A.Decl(it.kind, it.name, params[:k], it.result, it.memo, span=it.span))
            if it.kind == "rel":
                out.append(A.RelRule(head, None, call, it.span))
            elif it.kind == "fun":
                out.append(A.FunRule(head, None, call, it.span))
            else:
                out.append(A.ActRule(head, None, (call,), it.span))
    return out
