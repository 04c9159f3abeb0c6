"""Step 7 at load time: what each procedure's rules can read.

For each procedure, the BeliefStore predicates (and ``$name`` for a global) its rules can
read, followed through relation and function definitions; ``None`` means "anything" (a
variable used as a condition, a call through a term).  Given an update's change set, the
evaluator keeps the firing of a call that reads none of it.
"""

from __future__ import annotations

from typing import Any

from teleor.lang import ast as A
from teleor.model.reads import by_name, direct_reads
from teleor.runtime.rules import head_key

Key = tuple[str, int]
Reads = frozenset[Key] | None


def has_meta_call(node: Any) -> bool:
    """Does a condition (or the guards and inhibitions of TeleoR rules, or a tuple of
    either) use a variable as a condition, call through a term, or ask another agent
    (`query_at`), so that it may read anything?"""
    conds: list[Any] = []
    stack = [node]
    while stack:
        x = stack.pop()
        if isinstance(x, (tuple, list)):
            stack.extend(x)
        elif isinstance(x, A.TRRule):
            conds.append(x.guard)
            conds += [inh.cond for inh in (x.while_, x.until, x.commit_while)
                      if inh is not None and inh.cond is not None]
        elif x is not None:
            conds.append(x)
    if any(isinstance(a, A.Var) for c in conds for a in A.condition_atoms(c)):
        return True
    # a call through a term (`R(X)`, `f(X)(Y)`, `call(C)` of a variable) may read anything;
    # so may `query_at` (another agent's beliefs, which change when they change)
    stack = list(conds)
    while stack:
        x = stack.pop()
        if isinstance(x, (A.Apply, A.QueryAt)) or (
                isinstance(x, A.Call) and x.name == "call" and x.args
                and isinstance(x.args[0], A.Var)):
            return True
        if isinstance(x, (tuple, list)):
            stack.extend(x)
        elif hasattr(x, "__dataclass_fields__"):
            stack.extend(getattr(x, f) for f in x.__dataclass_fields__ if f != "span")
    return False


def procedure_reads(prog: A.Program) -> dict[Key, Reads]:
    """The read set of every procedure of ``prog``."""
    defs: dict[Key, list[A.RelRule | A.FunRule]] = {}
    for it in prog.items:
        if isinstance(it, (A.RelRule, A.FunRule)):
            defs.setdefault(head_key(it.head), []).append(it)

    names = by_name(defs)

    def direct(node: Any) -> tuple[set[Key], set[Key]]:
        """(facts read, definitions used) of a subtree, not following definitions."""
        return direct_reads(node, defs, names)

    def closure(start: Any) -> Reads:
        reads, uses = direct(start)
        meta = has_meta_call(start)
        seen: set[Key] = set()
        todo = list(uses)
        while todo:
            k = todo.pop()
            if k in seen:
                continue
            seen.add(k)
            for d in defs.get(k, ()):
                if isinstance(d, A.RelRule):
                    r2, u2 = direct((d.commit, d.body))
                    r2 |= direct(d.head)[0] - {head_key(d.head)}
                    meta = meta or has_meta_call((d.body, None))
                else:
                    r2, u2 = direct((d.guard, d.result, d.head))
                    meta = meta or has_meta_call((None, d.guard))
                reads |= r2
                todo.extend(u2)
            reads.add(k)  # a defined relation may also have told/remembered facts
        return None if meta else frozenset(reads)

    return {head_key(it.head): closure(tuple(it.rules))
            for it in prog.items if isinstance(it, A.Procedure)}
