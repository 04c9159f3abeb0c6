"""The goal representation both back ends read: a clause body (or a query) is turned into
these nodes once, with every call classified (program relation, fact table, built-in, ...)
and its argument templates built; :mod:`teleor.logic.interp` runs them as closures (the
reference semantics) and :mod:`teleor.logic.codegen` generates Python source from them."""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Union

from teleor.diagnostics import Span
from teleor.logic import builtins as B

if TYPE_CHECKING:
    from teleor.logic.context import Goal, Key
    from teleor.logic.relations import Pred


class CallKind(enum.Enum):
    GLOBAL = "global"      # `int count := 0` read as the relation count/1
    META = "meta"          # call/1..3
    TYPE = "type"          # type/2
    PRED = "pred"          # a relation defined by program clauses
    LIST = "list"          # a built-in list relation (member/2, append/3, ...)
    FACTS = "facts"        # a dynamic relation: percepts, beliefs, facts given at run time


META_CALLS = {("call", n) for n in range(1, 4)}
CONTROL_RELATIONS = {("true", 0), ("false", 0)}


def classify(key: "Key", preds: "dict[Key, Pred]", global_keys: "set[Key]") -> CallKind:
    """What a call of ``key`` calls (the order decides when a name is several things)."""
    if key in global_keys and key not in preds:
        return CallKind.GLOBAL
    if key in META_CALLS:
        return CallKind.META
    if key == ("type", 2):
        return CallKind.TYPE
    if key in preds:
        return CallKind.PRED
    if key in B.LIST_RELATIONS:
        return CallKind.LIST
    return CallKind.FACTS


@dataclass(frozen=True)
class GCall:
    kind: CallKind
    key: "Key"
    args: tuple[Any, ...]        # templates
    span: Span
    pred: "Pred | None" = None   # for CallKind.PRED


@dataclass(frozen=True)
class GNot:
    inner: "GoalIR"


@dataclass(frozen=True)
class GOnce:
    inner: "GoalIR"


@dataclass(frozen=True)
class GConj:
    items: tuple["GoalIR", ...]


@dataclass(frozen=True)
class GConst:
    """``true`` (holds once) or ``false``."""
    value: bool


@dataclass(frozen=True)
class GOther:
    """Any other condition (comparisons, pattern matches, forall, ...), compiled by the
    closure back end when the representation is built; the code generator calls it."""
    goal: "Goal"


GoalIR = Union[GCall, GNot, GOnce, GConj, GConst, GOther]


def conjuncts(g: GoalIR) -> list[GoalIR]:
    """The goals of a conjunction, flattened, ``true`` dropped."""
    if isinstance(g, GConj):
        return [x for item in g.items for x in conjuncts(item)]
    if isinstance(g, GConst) and g.value:
        return []
    return [g]
