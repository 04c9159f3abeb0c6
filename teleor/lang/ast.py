"""The TeleoR abstract syntax tree: one tree for both dialects.

Every node is a frozen, slotted dataclass whose last field is its :class:`Span`.  Spans
take no part in equality, so ``parse(print(ast)) == ast`` compares structure only.
Later passes never mutate nodes; they keep their results in side tables.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Iterator, Union, assert_never

from teleor.diagnostics import NO_SPAN, Span
from teleor.frozen import fast_init


def _span() -> Span:
    return field(default=NO_SPAN, compare=False, repr=False)


# ---------------------------------------------------------------- kinds
class _Kind(StrEnum):
    """A kind spelt as in the program.  A member is its word (``DeclKind.REL == "rel"``,
    ``str()`` and ``format()`` give the word) and its ``repr`` is the word's, so the AST's
    repr and every printed form are as they were with plain strings."""

    def __repr__(self) -> str:
        return repr(self.value)


class DeclKind(_Kind):
    """What a :class:`Decl` declares."""
    PERCEPT = "percept"
    DURATIVE = "durative"
    DISCRETE = "discrete"
    TEL = "tel"
    TEL_START = "tel_start"
    TEL_ATOMIC = "tel_atomic"
    REL = "rel"
    FUN = "fun"
    ACT = "act"
    DYN = "dyn"


class CodeKind(_Kind):
    """The higher-order type of a :class:`CodeType`."""
    REL = "rel"
    DYN = "dyn"
    ACT = "act"
    TEL = "tel"
    FUN = "fun"


class CaseKind(_Kind):
    """Which choice a :class:`Case` action is."""
    CASE = "case"
    WAIT_CASE = "wait_case"
    RECEIVE = "receive"


class ConsultKind(_Kind):
    """``consult`` or ``pconsult`` (:class:`Consult`)."""
    CONSULT = "consult"
    PCONSULT = "pconsult"


# ---------------------------------------------------------------- terms / expressions
@dataclass(frozen=True, slots=True)
class Var:
    """A variable; ``_`` is anonymous (each occurrence a fresh variable)."""
    name: str
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class Atom:
    name: str
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class Num:
    value: int | float
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class Str:
    value: str
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class Call:
    """A compound term, or a call of a relation, function, action or procedure."""
    name: str
    args: tuple["Expr", ...]
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class ListExpr:
    """``[a, b]``, ``[H, ..T]`` / ``[H | T]``; the open form ``[B, ..]`` has tail ``Var('_')``."""
    items: tuple["Expr", ...]
    tail: "Expr | None" = None
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class TupleExpr:
    items: tuple["Expr", ...]
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class BinOp:
    """Arithmetic ``+ - * / mod``, list append ``<>`` and string ``++``."""
    op: str
    left: "Expr"
    right: "Expr"
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class Neg:
    operand: "Expr"
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class GlobalRef:
    """``$name``: the current value of a global number."""
    name: str
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class Handle:
    """An agent address ``name@host`` or ``thread:name@host``."""
    name: str
    host: str
    thread: str | None = None
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class Comprehension:
    """``[Template :: Cond]``: the list of Template for every answer of Cond."""
    template: "Expr"
    cond: "Cond"
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class SetExpr:
    """``{a, b}``: a set term (``{}`` is the empty set)."""
    items: tuple["Expr", ...]
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class SetComprehension:
    """``{Template :: Cond}``: the set of Template for every answer of Cond."""
    template: "Expr"
    cond: "Cond"
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class UnOp:
    """``#X`` (the size of a list, set or string) and ``\\X`` (bitwise complement)."""
    op: str
    operand: "Expr"
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class Apply:
    """A call through a term: ``R(X, Y)`` (``R`` bound to a relation or function name, or
    a partial call) and the curried ``f(X)(Y)``."""
    fn: "Expr"
    args: tuple["Expr", ...]
    span: Span = _span()


Expr = Union[Var, Atom, Num, Str, Call, ListExpr, TupleExpr, BinOp, Neg, GlobalRef, Handle,
             Comprehension, SetExpr, SetComprehension, UnOp, Apply]


# ---------------------------------------------------------------- conditions
@dataclass(frozen=True, slots=True)
class Conj:
    items: tuple["Cond", ...]
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class Not:
    cond: "Cond"
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class Once:
    cond: "Cond"
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class NotExists:
    vars: tuple[Var, ...]
    cond: "Cond"
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class Forall:
    """``forall X (C1 => C2)``."""
    vars: tuple[Var, ...]
    cond: "Cond"
    then: "Cond"
    span: Span = _span()


COMPARISON_OPS = ("=", "\\=", "==", "\\==", "<", "=<", ">", ">=", "in", "=@", "@<", "@=<",
                  "@>", "@>=", "=:=", "=\\=")


@dataclass(frozen=True, slots=True)
class Exists:
    """``exists X, Y Cond``: Cond with X, Y local to it."""
    vars: tuple[Var, ...]
    cond: "Cond"
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class PatSeg:
    """One segment of a ``=?`` pattern: a list (or string) pattern, for strings an optional
    regular expression (``W/"[a-z]*"``), and an optional test (``Seg :: Cond``)."""
    term: "Expr"
    regex: "Expr | None" = None
    test: "Cond | None" = None
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class PatternMatch:
    """``Term =? P1 <> P2 <> ...`` (lists) or ``Term =? P1 ++ P2 ++ ...`` (strings): every
    way of splitting the ground value of Term into consecutive segments that match."""
    subject: "Expr"
    op: str              # "<>" or "++"
    segments: tuple[PatSeg, ...]
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class QueryAt:
    """``Cond query_at Handle`` / ``(Vars :: Cond) query_at Handle`` /
    ``(N of Vars :: Cond) query_at Handle``: a query answered by another agent."""
    cond: "Cond"
    to: "Expr"
    vars: tuple[tuple[Var, "TypeExpr"], ...] = ()
    count: "Expr | None" = None
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class Compare:
    """``=``, ``\\=``, ``==``, ``\\==``, ``<``, ``=<``, ``>``, ``>=`` and ``X in List``."""
    op: str
    left: Expr
    right: Expr
    span: Span = _span()


# A call, an atom (``true``, ``false``, a 0-ary relation) or a variable bound to a query.
Cond = Union[Conj, Not, Once, NotExists, Forall, Compare, Call, Atom, Var, Exists,
             PatternMatch, QueryAt, Apply]


_COND_TYPES: tuple[type, ...] = (Conj, Not, Once, NotExists, Forall, Compare, Call, Atom, Var,
                                 Exists, PatternMatch, QueryAt, Apply)


def condition_atoms(cond: "Cond") -> "list[Compare | Call | Atom | Var | PatternMatch | Apply | QueryAt]":
    """The atomic conditions inside a condition (through ``&``, ``not``, ``once``,
    ``exists``, ``not exists`` and ``forall``; also inside ``not(C)``/``once(C)`` written as
    calls).  A ``=?`` match is one atomic condition; the tests of its segments follow it.
    A ``query_at`` is one atomic condition: another agent answers its condition."""
    out: list[Compare | Call | Atom | Var | PatternMatch | Apply | QueryAt] = []
    stack: list[Cond] = [cond]
    while stack:
        x = stack.pop()
        match x:
            case Conj():
                stack.extend(reversed(x.items))
            case Not() | Once() | NotExists() | Exists():
                stack.append(x.cond)
            case QueryAt():
                out.append(x)        # its condition is the other agent's to answer
            case PatternMatch():
                out.append(x)
                stack.extend(reversed([s.test for s in x.segments if s.test is not None]))
            case Forall():
                stack.extend([x.then, x.cond])
            case Call() if x.name in ("not", "once") and len(x.args) == 1:
                inner = x.args[0]
                if isinstance(inner, _COND_TYPES):  # `not(3)` holds no atomic condition
                    stack.append(inner)  # type: ignore[arg-type]
            case Compare() | Call() | Atom() | Var() | Apply():
                out.append(x)
            case _:
                assert_never(x)
    return out


def variables(node: object, own_scopes: bool = False) -> "Iterator[Var]":
    """Every variable occurrence inside ``node`` (any AST node, or tuples and lists of
    them), ``_`` included.  With ``own_scopes``, comprehensions are not entered: their
    variables are their own."""
    stack: list[object] = [node]
    while stack:
        x = stack.pop()
        if isinstance(x, Var):
            yield x
        elif own_scopes and isinstance(x, (Comprehension, SetComprehension)):
            continue
        elif isinstance(x, (tuple, list)):
            stack.extend(x)
        elif hasattr(x, "__dataclass_fields__"):
            stack.extend(getattr(x, f) for f in x.__dataclass_fields__ if f != "span")


# ---------------------------------------------------------------- types
@dataclass(frozen=True, slots=True)
class TypeName:
    name: str
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class TypeApp:
    """``list(T)`` (also spelt ``[T]``), or a constructor alternative ``newTower(list(block))``.
    ``arg_modes`` keeps nested mode annotations (``!list(?T)``), ``""`` where none was given."""
    name: str
    args: tuple["TypeExpr", ...]
    arg_modes: tuple[str, ...] = ()
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class TupleType:
    items: tuple["TypeExpr", ...]
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class TypeVar:
    """A type variable of a polymorphic type: ``list(T)``, ``def tree(T) ::= ...``."""
    name: str
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class TypeConst:
    """A string or number in an enumeration: ``def digit ::= "1" | "2"``, ``0.5 | 1.5``."""
    value: str | int | float
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class CodeType:
    """A higher-order type: ``rel(!T, ?T)``, ``dyn(T)``, ``act(!T)``, ``tel(T)`` and
    ``fun(T1) -> T2``."""
    kind: CodeKind
    params: tuple["ArgType", ...]
    result: "TypeExpr | None" = None
    span: Span = _span()


TypeExpr = Union[TypeName, TypeApp, TupleType, TypeVar, TypeConst, CodeType]

MODES = ("!", "?", "??")


@dataclass(frozen=True, slots=True)
class ArgType:
    """An argument type with its mode: ``!`` (ground input, the default), ``?``, ``??``."""
    type: TypeExpr
    mode: str = "!"
    explicit_mode: bool = False
    name: str | None = None              # ``Name : type`` (a documenting parameter name)
    default: "Expr | None" = None        # ``type default Term``
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class Range:
    lo: int
    hi: int
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class Alternatives:
    """``a | b(t) | c`` / ``t1 || t2``: atoms, constructors and (resolved later) type names."""
    items: tuple[TypeExpr, ...]
    span: Span = _span()


# ---------------------------------------------------------------- program items
@dataclass(frozen=True, slots=True)
class TypeDef:
    """``def name ::= body`` / ``name ::= body``; ``resource a | b`` is ``TypeDef('resource', ...)``."""
    name: str
    body: Range | Alternatives
    params: tuple[str, ...] = ()         # ``def tree(T) ::= ...``: the type variables
    doc: str | None = None
    span: Span = _span()


DECL_KINDS = tuple(DeclKind)


@dataclass(frozen=True, slots=True)
class Decl:
    """A declaration of one name.  ``params`` is ``None`` for the paper's bare
    ``task_atomic p`` whose type line is elsewhere in the file."""
    kind: str
    name: str
    params: tuple[ArgType, ...] | None
    result: TypeExpr | None = None
    memo: bool = False                   # ``mrel`` / ``mfun``: answers are memoised
    doc: str | None = None               # the documentation string after the declaration
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class GlobalDecl:
    """``int collected := 0``."""
    type: str
    name: str
    init: Expr
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class RelRule:
    """A relation fact or rule: ``Head``, ``Head <= Body``, ``Head :: Test <= Body``."""
    head: Call | Atom
    commit: Cond | None
    body: Cond | None
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class FunRule:
    """``Head -> Expr`` or ``Head :: Guard -> Expr``."""
    head: Call | Atom
    guard: Cond | None
    result: Expr
    span: Span = _span()


# ---------------------------------------------------------------- actions
@dataclass(frozen=True, slots=True)
class Send:
    """``Msg to Handle`` (``thread``: ``Msg to_thread Thread``)."""
    message: Expr
    to: Expr
    thread: bool = False
    span: Span = _span()


GLOBAL_OPS = (":=", "+:=", "-:=")


@dataclass(frozen=True, slots=True)
class GlobalUpdate:
    name: str
    op: str
    value: Expr
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class ForallAct:
    """``forall X {Cond ~> Acts}``: do Acts for every answer of Cond (``exists Y C`` in the
    condition is ``C`` with ``Y`` local)."""
    vars: tuple[Var, ...]
    cond: Cond
    actions: tuple["Action", ...]
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class Block:
    """``{}`` / ``{A1; A2}``: a sequence of actions as one action."""
    actions: tuple["Action", ...]
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class CaseAlt:
    """``Cond ~> Acts`` in ``case``/``wait_case``; in ``receive``/``except`` ``cond`` is the
    message (or exception) pattern, ``sender`` its address pattern, ``test`` the ``::``."""
    cond: "Cond | Expr"
    actions: tuple["Action", ...]
    sender: "Expr | None" = None
    thread: bool = False                 # ``from_thread`` rather than ``from``
    query: bool = False                  # ``query Q from_thread T``
    test: "Cond | None" = None
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class Case:
    """``case {C1 ~> A1 ...}``: the actions of the first alternative whose condition holds
    (``wait_case``: wait until one holds, with an optional ``timeout T ~> A``);
    ``receive {M from H ~> A ...}``: take the first matching message."""
    kind: CaseKind
    alts: tuple[CaseAlt, ...]
    timeout: "Expr | None" = None
    timeout_actions: tuple["Action", ...] = ()
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class WaitCond:
    """``wait(Cond)``: continue once Cond holds."""
    cond: "Cond"
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class Try:
    """``try A except {Pattern :: Test ~> Acts ...}``."""
    action: "Action"
    handlers: tuple[CaseAlt, ...]
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class Repeat:
    """``repeat A until Cond`` (no ``until``: forever -- bounded here)."""
    action: "Action"
    until: "Cond | None" = None
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class AtomicAction:
    """``atomic_action A``: A runs without other threads' belief updates in between."""
    action: "Action"
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class QueryAct:
    """``?(Cond)``: a test action, binding Cond's variables by its first answer."""
    cond: "Cond"
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class ReceiveOne:
    """``Msg from Addr :: Test`` (or ``from_thread``) as an action: take the next message
    that matches."""
    message: Expr
    sender: Expr
    thread: bool = False
    test: "Cond | None" = None
    span: Span = _span()


# A call of an action rule or built-in action, or a robot action / procedure call term.
Action = Union[Send, GlobalUpdate, ForallAct, Call, Atom, Var, Block, Case, WaitCond, Try,
               Repeat, AtomicAction, QueryAct, ReceiveOne, Apply]


@dataclass(frozen=True, slots=True)
class ActRule:
    """A QuLog action rule: ``Head ~> A1 ; A2`` or ``Head :: Guard ~> A1 ; A2``."""
    head: Call | Atom
    guard: Cond | None
    actions: tuple[Action, ...]
    span: Span = _span()


# ---------------------------------------------------------------- TeleoR procedures
@dataclass(frozen=True, slots=True)
class Inhibit:
    """A ``while``/``or_while``, ``until`` or ``commit_while`` part, with its ``min`` time."""
    cond: Cond | None
    min_time: Expr | None = None
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class Actions:
    """``()``, one action (a robot action or a procedure call), or a parallel tuple."""
    items: tuple[Expr, ...]
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class TimedStep:
    actions: tuple[Expr, ...]
    time: Expr | None
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class TimedSeq:
    """``A1 for T1; A2 for T2`` / ``[A1:T1, A2:T2]``; the last step may be untimed."""
    steps: tuple[TimedStep, ...]
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class WaitRepeat:
    """``Action wait T repeat N``."""
    actions: tuple[Expr, ...]
    wait: Expr
    repeat: Expr
    span: Span = _span()


RHS = Union[Actions, TimedSeq, WaitRepeat]


@dataclass(frozen=True, slots=True)
class TRRule:
    """``Guard [while W [min T]] [until U [min T]] [commit_while C [min_time T]] ~> RHS [++ Aux]``.

    The TeleoR 1.0 ``or_while`` is ``while_`` and ``min_time`` is ``min``; ``~+> Acts`` is
    ``~> () ++ Acts``; message sends written among the actions are auxiliary actions.
    """
    guard: Cond
    rhs: RHS
    aux: tuple[Action, ...] = ()
    while_: Inhibit | None = None
    until: Inhibit | None = None
    commit_while: Inhibit | None = None
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class Procedure:
    head: Call | Atom
    rules: tuple[TRRule, ...]
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class Directive:
    """``?- A1 ; A2``: actions run when the program is loaded."""
    actions: tuple[Action, ...]
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class Consult:
    """``?- [file]``, ``?- consult file`` / ``pconsult file``: load another program file."""
    path: str
    kind: ConsultKind = ConsultKind.CONSULT
    span: Span = _span()


Item = Union[TypeDef, Decl, GlobalDecl, RelRule, FunRule, ActRule, Procedure, Directive, Consult]


@dataclass(frozen=True, slots=True)
class Comment:
    """A comment (or a ``>>>``/``<<<`` marker line), kept so that ``fmt`` loses nothing."""
    text: str
    line: int
    own_line: bool


@dataclass(frozen=True, slots=True)
class Program:
    items: tuple[Item, ...]
    comments: tuple[Comment, ...] = field(default=(), compare=False, repr=False)
    path: str = field(default="<input>", compare=False, repr=False)


# ---------------------------------------------------------------- the unions and the walker
# The expression grammar is shared by terms and conditions: a printer or walker over it
# dispatches over both.
ExprOrCond = Union[Var, Atom, Num, Str, Call, ListExpr, TupleExpr, BinOp, Neg, GlobalRef, Handle,
                   Comprehension, SetExpr, SetComprehension, UnOp, Apply, Conj, Not, Once,
                   NotExists, Forall, Compare, Exists, PatternMatch, QueryAt]

Node = Union[
    # terms and conditions
    Var, Atom, Num, Str, Call, ListExpr, TupleExpr, BinOp, Neg, GlobalRef, Handle,
    Comprehension, SetExpr, SetComprehension, UnOp, Apply, Conj, Not, Once, NotExists, Forall,
    Compare, Exists, PatternMatch, QueryAt, PatSeg,
    # types
    TypeName, TypeApp, TupleType, TypeVar, TypeConst, CodeType, ArgType, Range, Alternatives,
    # actions
    Send, GlobalUpdate, ForallAct, Block, CaseAlt, Case, WaitCond, Try, Repeat, AtomicAction,
    QueryAct, ReceiveOne,
    # procedures and items
    Inhibit, Actions, TimedStep, TimedSeq, WaitRepeat, TRRule, TypeDef, Decl, GlobalDecl,
    RelRule, FunRule, ActRule, Procedure, Directive, Consult, Comment, Program,
]
"""Every AST node class."""

NODE_TYPES: tuple[type, ...] = Node.__args__  # type: ignore[attr-defined]

# The fields of each node class that may hold nodes: all but the span, from the dataclass
# fields, so a new node class is walked as soon as it is listed in ``Node``.
_CHILD_FIELDS: dict[type, tuple[str, ...]] = {
    cls: tuple(f.name for f in dataclasses.fields(cls) if f.name != "span")
    for cls in NODE_TYPES
}


def children(node: Node) -> Iterator[Node]:
    """The child nodes of ``node``, in field order.  Tuples of nodes (and tuples of
    tuples, such as :attr:`QueryAt.vars`) are entered; ``None``, names, operators, numbers
    and spans are not nodes.  A program's children are its items, then its comments."""
    try:
        names = _CHILD_FIELDS[type(node)]
    except KeyError:
        raise TypeError(f"not an AST node: {node!r}") from None
    for name in names:
        value = getattr(node, name)
        if type(value) in _CHILD_FIELDS:
            yield value
        elif isinstance(value, tuple):
            yield from _nodes_in(value)


def _nodes_in(values: tuple[object, ...]) -> Iterator[Node]:
    stack = [iter(values)]
    while stack:
        for value in stack[-1]:
            if type(value) in _CHILD_FIELDS:
                yield value  # type: ignore[misc]
            elif isinstance(value, tuple):
                stack.append(iter(value))
                break
        else:
            stack.pop()


def walk(node: Node) -> Iterator[Node]:
    """``node`` and every node below it, parents before children, children in field order
    (iterative: deep terms do not exhaust the Python stack)."""
    stack: list[Node] = [node]
    while stack:
        x = stack.pop()
        yield x
        kids = list(children(x))
        kids.reverse()
        stack.extend(kids)


# every node class gets the faster initialiser of frozen dataclasses (teleor/frozen.py)
for _cls in list(globals().values()):
    if isinstance(_cls, type) and dataclasses.is_dataclass(_cls) and _cls.__module__ == __name__:
        fast_init(_cls)
