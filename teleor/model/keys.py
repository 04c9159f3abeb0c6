"""Keys of names: ``(name, arity)`` of a head or call, written once (:func:`key_of`),
and the actions of a TeleoR rule's right-hand side."""

from __future__ import annotations

from typing import Union, assert_never, cast

from teleor.lang import ast as A

Key = tuple[str, int]
Head = Union[A.Call, A.Atom]
"""A head of a rule or procedure, or a call: a name with arguments, or an atom."""
AtomicCond = Union[A.Compare, A.Call, A.Atom, A.Var, A.PatternMatch, A.Apply, A.QueryAt]
"""An atomic condition (what :func:`teleor.lang.ast.condition_atoms` yields)."""
RuleItem = Union[A.RelRule, A.FunRule, A.ActRule]
"""The rule items of relations, functions and QuLog actions."""


def key_of(head: Head) -> Key:
    """``(name, arity)`` of a head or call: ``p(X, Y)`` is ``("p", 2)``, ``go`` is ``("go", 0)``."""
    match head:
        case A.Call():
            return (head.name, len(head.args))
        case A.Atom():
            return (head.name, 0)
        case _:
            assert_never(head)


def head_args(head: Head) -> tuple[A.Expr, ...]:
    """The arguments of a head or call (none for an atom)."""
    match head:
        case A.Call():
            return head.args
        case A.Atom():
            return ()
        case _:
            assert_never(head)


def rhs_items(rule: A.TRRule) -> list[A.Expr]:
    """The actions a TeleoR rule's right-hand side may do: its action tuple, every step of a
    timed sequence, or the actions of a ``wait``/``repeat`` form."""
    rhs = rule.rhs
    match rhs:
        case A.Actions():
            return list(rhs.items)
        case A.TimedSeq():
            return [a for step in rhs.steps for a in step.actions]
        case A.WaitRepeat():
            return list(rhs.actions)
        case _:
            assert_never(rhs)


def condition_atoms(cond: A.Cond) -> list[AtomicCond]:
    """The atomic conditions inside a condition, in order (through ``&``, ``not``, ``once``,
    ``exists``, ``not exists`` and ``forall``; also inside ``not(C)``/``once(C)`` written as
    calls).  A ``=?`` match is one atomic condition; the tests of its segments follow it.
    A ``query_at`` is one atomic condition: another agent answers its condition.  (The
    same walk as :func:`teleor.lang.ast.condition_atoms`, with every kind of condition
    named, so that a new one is a type error here.)"""
    out: list[AtomicCond] = []
    stack: list[A.Cond] = [cond]
    while stack:
        x = stack.pop()
        match x:
            case A.Conj():
                stack.extend(reversed(x.items))
            case A.Not() | A.Once() | A.NotExists() | A.Exists():
                stack.append(x.cond)
            case A.QueryAt():
                out.append(x)        # its condition is the other agent's to answer
            case A.PatternMatch():
                out.append(x)
                stack.extend(reversed([s.test for s in x.segments if s.test is not None]))
            case A.Forall():
                stack.extend([x.then, x.cond])
            case A.Call() if x.name in ("not", "once") and len(x.args) == 1:
                stack.append(cast(A.Cond, x.args[0]))
            case A.Compare() | A.Call() | A.Atom() | A.Var() | A.Apply():
                out.append(x)
            case _:
                assert_never(x)
    return out
