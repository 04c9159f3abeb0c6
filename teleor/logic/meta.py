"""The built-in relations of the TeleoR 1.0 listing that look at terms, types and code
rather than at beliefs: ``ground/1``, ``nonvar/1``, ``template/1``, ``isa/2``,
``type_info/2``, ``allowed_rel_call/1``, ``allowed_dyn_call/1``, ``allowed_act_call/1``,
``sort/3``, ``transform_subterms/3``, ``collect_simple_terms/4``, ``writeDebug/1``, the
agent's names (``this_agent_name/1``, ``this_task_name/1``, ``this_thread_name/1``), the
handle normalisers (``same_agent_handle/2``, ``same_thread_handle/2``), the hash tables,
and the relations of the listing that are not provided (an ``unsupported`` error naming the
reason, never a silent failure).

Relations that need the program (its types, its declarations, calls of relations given as
arguments) are :data:`CONTEXT_RELATIONS`: ``rel(db, args, ctx, span)``; the others join the
engine's list relations (:data:`RELATIONS`: ``rel(args, trail, span)``).
"""

from __future__ import annotations

import sys
from functools import cmp_to_key
from typing import TYPE_CHECKING, Callable, Iterable, Iterator, Sequence

from teleor.diagnostics import Span
from teleor.lang import ast as A
from teleor.logic import builtins as B
from teleor.logic.builtins import EvalError
from teleor.logic.terms import (CONS, Atom, Struct, Term, Var, deref, is_ground,
                                list_items, make_list, resolve, term_text, undo, unify)
from teleor.model.registry import UNSUPPORTED_RELATIONS

if TYPE_CHECKING:
    from teleor.logic.context import Context
    from teleor.logic.interp import ClosureCompiler

Key = tuple[str, int]
ContextRel = Callable[["ClosureCompiler", Sequence[Term], "Context", "Span | None"],
                      Iterable[None]]

_ONE = (None,)
_NONE: tuple[()] = ()


def _once(a: Term, b: Term, trail: list[Var]) -> Iterator[None]:
    mark = len(trail)
    if unify(a, b, trail):
        yield
    undo(trail, mark)


# ---------------------------------------------------------------- tests of terms
def rel_ground(args: Sequence[Term], trail: list[Var], span: Span | None) -> Iterator[None]:
    if is_ground(args[0]):
        yield


def rel_nonvar(args: Sequence[Term], trail: list[Var], span: Span | None) -> Iterator[None]:
    if type(deref(args[0])) is not Var:
        yield


def rel_template(args: Sequence[Term], trail: list[Var], span: Span | None) -> Iterator[None]:
    """``template(T)``: T is a compound term (its functor is given)."""
    if type(deref(args[0])) is Struct:
        yield


def rel_write_debug(args: Sequence[Term], trail: list[Var],
                    span: Span | None) -> Iterator[None]:
    """``writeDebug(Items)``: a relation that writes ``Items`` as write_list does, to
    standard error (it is meant for debugging), and holds."""
    from teleor.logic.qulog import layout_text
    sys.stderr.write(layout_text(args[0], span) + "\n")
    sys.stderr.flush()
    yield


# ---------------------------------------------------------------- handles
def _handle_parts(t: Term, who: str, span: Span | None) -> tuple[str | None, str, str | None]:
    """(thread, process, host) of a handle ``thread:name@host`` (atoms in teleor's terms)."""
    h = deref(t)
    if type(h) is not Atom:
        raise EvalError(f"{who}: `{term_text(h)}` is not a handle", span)
    text = h.name
    thread, _, rest = text.rpartition(":") if ":" in text.split("@", 1)[0] else ("", "", text)
    name, _, host = rest.partition("@")
    return (thread or None), name, (host or None)


def _handle(thread: str | None, name: str, host: str | None) -> Atom:
    text = name if host is None else f"{name}@{host}"
    return Atom(text if thread is None else f"{thread}:{text}")


def rel_same_agent_handle(args: Sequence[Term], trail: list[Var],
                          span: Span | None) -> Iterator[None]:
    """``same_agent_handle(H, Full)``: Full is the agent handle of H, thread left out and
    the host filled in (``localhost`` when H has none); ``pedro`` is itself."""
    h = deref(args[0])
    if type(h) is Atom and h.name == "pedro":
        yield from _once(args[1], h, trail)
        return
    _, name, host = _handle_parts(h, "same_agent_handle", span)
    yield from _once(args[1], _handle(None, name, host or "localhost"), trail)


def rel_same_thread_handle(args: Sequence[Term], trail: list[Var],
                           span: Span | None) -> Iterator[None]:
    """``same_thread_handle(H, Full)``: Full is the thread handle of H with the host filled
    in (``localhost``); a handle without a thread stays without one (it names the
    process's default thread: an agent here has one inbox)."""
    h = deref(args[0])
    if type(h) is Atom and h.name == "pedro":
        yield from _once(args[1], h, trail)
        return
    thread, name, host = _handle_parts(h, "same_thread_handle", span)
    yield from _once(args[1], _handle(thread, name, host or "localhost"), trail)


# ---------------------------------------------------------------- the agent's names
def rel_this_agent_name(db: "ClosureCompiler", args: Sequence[Term], ctx: "Context",
                        span: Span | None) -> Iterable[None]:
    """``this_agent_name(N)``: the agent's name (the process's: ``this_process_name``)."""
    table = ctx.facts.get(("this_process_name", 1))
    if table is None:
        return _NONE
    return table.solve((args[0],), ctx.trail)


def rel_this_task_name(db: "ClosureCompiler", args: Sequence[Term], ctx: "Context",
                       span: Span | None) -> Iterable[None]:
    """``this_task_name(N)``: the name of the task whose evaluation asks (fails outside a
    task: in a message handler, a directive, the shell)."""
    task = ctx.task
    return _NONE if task is None else _once(args[0], Atom(task), ctx.trail)


def rel_this_thread_name(db: "ClosureCompiler", args: Sequence[Term], ctx: "Context",
                         span: Span | None) -> Iterable[None]:
    """``this_thread_name(N)``: TeleoR 1.0's thread names -- ``eval_handler_`` in a task's
    evaluation (1.0 evaluates every task in that thread), else ``thread0``, the agent's
    main thread (an agent here runs its tasks and handlers in one loop)."""
    return _once(args[0], Atom("eval_handler_" if ctx.task is not None else "thread0"),
                 ctx.trail)


# ---------------------------------------------------------------- types
def _type_term(db: "ClosureCompiler", t: Term, who: str, span: Span | None) -> A.TypeExpr:
    te = db.types.type_of_term(t)
    if te is None or (isinstance(te, A.TypeName) and not db.types.is_type(te.name)):
        raise EvalError(f"{who}: `{term_text(resolve(t))}` is not a type", span)
    return te


def rel_isa(db: "ClosureCompiler", args: Sequence[Term], ctx: "Context",
            span: Span | None) -> Iterator[None]:
    """``isa(X, T)``: X is of type T, generating the values of T (which must have a finite
    number of ground values) when X is not ground."""
    te = _type_term(db, args[1], "isa", span)
    x = deref(args[0])
    if is_ground(x):
        if db.types.member(x, te):
            yield
        return
    values = db.types.values(te)
    if values is None:
        raise EvalError(f"isa({term_text(resolve(x))}, {term_text(resolve(args[1]))}): the "
                        "type has no finite list of values to generate", span)
    for v in values:
        yield from _once(x, v, ctx.trail)


def rel_type_info(db: "ClosureCompiler", args: Sequence[Term], ctx: "Context",
                  span: Span | None) -> Iterator[None]:
    """``type_info(T, Kind)``: how the program defines type T -- ``enumT_([...])`` (its
    constants), ``constrT_([...])`` (its constructors, as terms of their argument types),
    ``unionT_([...])`` (the types it joins), ``rangeT_(M, N)``; fails for a type the program
    does not define."""
    te = _type_term(db, args[0], "type_info", span)
    if not isinstance(te, A.TypeName):
        return
    td = db.types.defs.get(te.name)
    if td is None:
        return
    body = td.body
    if isinstance(body, A.Range):
        kind: Term = Struct("rangeT_", (body.lo, body.hi))
    else:
        items = body.items
        consts = [x.value if isinstance(x, A.TypeConst) else Atom(x.name)
                  for x in items if isinstance(x, A.TypeConst) or (
                      isinstance(x, A.TypeName) and not db.types.is_type(x.name))]
        if len(consts) == len(items):
            kind = Struct("enumT_", (make_list(consts),))
        elif all(isinstance(x, A.TypeApp) and x.name not in db.types.defs and x.name != "list"
                 for x in items):
            kind = Struct("constrT_", (make_list(_type_value(x) for x in items),))
        else:
            kind = Struct("unionT_", (make_list(_type_value(x) for x in items),))
    yield from _once(args[1], kind, ctx.trail)


def _type_value(t: A.TypeExpr) -> Term:
    """A type expression as a term: ``list(block)``, ``pair(int, T)``."""
    match t:
        case A.TypeName():
            return Atom(t.name)
        case A.TypeApp():
            return Struct(t.name, tuple(_type_value(a) for a in t.args))
        case A.TupleType():
            return Struct("()", tuple(_type_value(a) for a in t.items))
        case A.TypeConst():
            return t.value
        case A.TypeVar() | A.CodeType():
            return Var()
        case _:
            raise EvalError("a type that cannot be written as a term")


# ---------------------------------------------------------------- allowed calls
def _allowed(db: "ClosureCompiler", call: Term, kinds: frozenset[str]) -> bool:
    """Is ``call`` a call of declared code of one of ``kinds`` whose `!` arguments are
    ground and whose ground arguments are of their declared types?"""
    from teleor.model import BUILTINS
    c = deref(call)
    cargs: tuple[Term, ...]
    if type(c) is Atom:
        name, cargs = c.name, ()
    elif type(c) is Struct and c.name not in (CONS, "{}", "()"):
        name, cargs = c.name, c.args
    else:
        return False
    key = (name, len(cargs))
    decl = db.declared.get(key)
    if decl is None:
        b = BUILTINS.get(key)
        decl = b.decl if b is not None and b.unsupported is None else None
    if decl is None or decl.kind not in kinds or decl.params is None:
        return False
    facts = decl.kind in ("dyn", "percept")     # (1.0: `dyn r(T)` is `rel r(?T)`)
    for a, p in zip(cargs, decl.params):
        ground = is_ground(a)
        if p.mode == "!" and not ground and not facts:
            return False
        if ground and not db.types.member(resolve(a), p.type):
            return False
    return True


def _allowed_rel(kinds: frozenset[str]) -> ContextRel:
    def rel(db: "ClosureCompiler", args: Sequence[Term], ctx: "Context",
            span: Span | None) -> Iterable[None]:
        return _ONE if _allowed(db, args[0], kinds) else _NONE
    return rel


# ---------------------------------------------------------------- calls of given relations
def _holds(db: "ClosureCompiler", rel: Term, extra: Sequence[Term], ctx: "Context",
           span: Span | None) -> bool:
    """Does the relation ``rel`` (a name or a partial call) hold of ``extra``, binding
    them (the bindings are kept on the trail for the caller to undo)?"""
    from teleor.logic.qulog import _callable
    name, args = _callable(rel, extra, span)
    depth = ctx.depth
    try:
        for _ in db.call_term(name, args, ctx, span):
            return True
        return False
    finally:
        ctx.depth = depth


def rel_sort3(db: "ClosureCompiler", args: Sequence[Term], ctx: "Context",
              span: Span | None) -> Iterator[None]:
    """``sort(List, Sorted, Order)``: Sorted is List ordered by the relation Order (such
    as ``@<``, or a program relation of two arguments), without binding anything in List;
    of elements neither before the other, the first one is kept when Order is strict
    (``X Order X`` does not hold: asymmetric orders remove duplicates)."""
    items = list_items(args[0])
    if items is None:
        raise EvalError(f"sort needs a list, not `{term_text(resolve(args[0]))}`", span)
    order = deref(args[2])
    trail = ctx.trail

    def before(x: Term, y: Term) -> bool:
        mark = len(trail)
        try:
            return _order_holds(db, order, x, y, ctx, span)
        finally:
            undo(trail, mark)

    def cmp(x: Term, y: Term) -> int:
        if before(x, y):
            return -1
        if before(y, x):
            return 1
        return 0
    ordered = sorted(items, key=cmp_to_key(cmp))
    strict = not items or not before(items[0], items[0])
    if strict:
        kept: list[Term] = []
        for x in ordered:
            if kept and cmp(kept[-1], x) == 0:
                continue
            kept.append(x)
        ordered = kept
    yield from _once(args[1], make_list(ordered), trail)


def _order_holds(db: "ClosureCompiler", order: Term, x: Term, y: Term, ctx: "Context",
                 span: Span | None) -> bool:
    if type(order) is Atom and order.name in ("@<", "@=<", "@>", "@>="):
        return B.order_compare(order.name, x, y)
    if type(order) is Atom and order.name in ("<", "=<", ">", ">="):
        return B.compare_values(order.name, x, y, span)
    return _holds(db, order, (x, y), ctx, span)


def rel_transform_subterms(db: "ClosureCompiler", args: Sequence[Term], ctx: "Context",
                           span: Span | None) -> Iterator[None]:
    """``transform_subterms(R, T, T2)``: T2 is T with every subterm transformed by the
    relation R bottom up -- each argument first, then R of the term rebuilt from the
    transformed arguments; an atomic subterm is transformed by R, a variable is kept.
    The call fails if R fails of some subterm."""
    rel = deref(args[0])
    trail = ctx.trail
    mark = len(trail)

    def walk(t: Term) -> Term | None:
        t = deref(t)
        if type(t) is Var:
            return t
        if type(t) is Struct:
            parts = []
            for a in t.args:
                got = walk(a)
                if got is None:
                    return None
                parts.append(got)
            t = Struct(t.name, tuple(parts))
        out = Var()
        return resolve(out) if _holds(db, rel, (t, out), ctx, span) else None
    result = walk(args[1])
    if result is not None:
        result = resolve(result)
    undo(trail, mark)
    if result is not None:
        yield from _once(args[2], result, trail)


def rel_collect_simple_terms(db: "ClosureCompiler", args: Sequence[Term], ctx: "Context",
                             span: Span | None) -> Iterator[None]:
    """``collect_simple_terms(R, T, Acc0, Acc)``: fold R over the simple subterms of T
    (its atoms, numbers, strings and variables, a compound term's functor first and then
    its arguments, left to right): each ``R(Simple, AccIn, AccOut)``; where R fails of a
    subterm, the accumulator is kept."""
    rel = deref(args[0])
    trail = ctx.trail
    mark = len(trail)
    acc = args[2]
    stack: list[Term] = [args[1]]
    while stack:
        t = deref(stack.pop())
        if type(t) is Struct:
            stack.extend(reversed(t.args))
            stack.append(Atom(t.name))
            continue
        out = Var()
        step = len(trail)
        if _holds(db, rel, (t, acc, out), ctx, span):
            acc = resolve(out)
        else:
            undo(trail, step)
    acc = resolve(acc)
    undo(trail, mark)
    yield from _once(args[3], acc, trail)


# ---------------------------------------------------------------- hash tables
HASH_TABLES: dict[str, dict[Term, Term]] = {}
"""The process's hash tables, by name: TeleoR 1.0's ``hash_table_insert/3``,
``hash_table_remove/2``, ``hash_table_lookup/3``, ``hash_table_search/3``.  Like 1.0's,
they are not beliefs: changing one does not make a task evaluate again."""


def hash_key(t: Term, span: Span | None) -> Term:
    k = deref(t)
    if type(k) not in (Atom, int, float, str):
        raise EvalError(f"a hash table key is atomic, not `{term_text(resolve(k))}`", span)
    return k


def rel_hash_lookup(args: Sequence[Term], trail: list[Var], span: Span | None
                    ) -> Iterator[None]:
    table = deref(args[0])
    if type(table) is not Atom:
        raise EvalError(f"hash_table_lookup needs a table name, not `{term_text(table)}`",
                        span)
    entries = HASH_TABLES.get(table.name, {})
    key = hash_key(args[1], span)
    if key in entries:
        yield from _once(args[2], entries[key], trail)


def rel_hash_search(args: Sequence[Term], trail: list[Var], span: Span | None
                    ) -> Iterator[None]:
    for name in sorted(HASH_TABLES):
        for key, value in list(HASH_TABLES[name].items()):
            mark = len(trail)
            if unify(args[0], Atom(name), trail) and unify(args[1], key, trail) \
                    and unify(args[2], value, trail):
                yield
            undo(trail, mark)


# ---------------------------------------------------------------- not provided
def _unsupported(key: Key) -> B.BuiltinRel:
    reason = UNSUPPORTED_RELATIONS[key]

    def rel(args: Sequence[Term], trail: list[Var], span: Span | None) -> Iterator[None]:
        raise EvalError(f"`{key[0]}/{key[1]}` is not provided by this runtime: {reason}",
                        span)
    return rel


RELATIONS: dict[Key, B.BuiltinRel] = {
    ("ground", 1): rel_ground,
    ("nonvar", 1): rel_nonvar,
    ("template", 1): rel_template,
    ("writeDebug", 1): rel_write_debug,
    ("same_agent_handle", 2): rel_same_agent_handle,
    ("same_thread_handle", 2): rel_same_thread_handle,
    ("hash_table_lookup", 3): rel_hash_lookup,
    ("hash_table_search", 3): rel_hash_search,
    **{key: _unsupported(key) for key in UNSUPPORTED_RELATIONS},
}
"""The relations here that need only their arguments."""

CONTEXT_RELATIONS: dict[Key, ContextRel] = {
    ("isa", 2): rel_isa,
    ("type_info", 2): rel_type_info,
    ("allowed_rel_call", 1): _allowed_rel(frozenset({"rel", "dyn", "percept"})),
    ("allowed_dyn_call", 1): _allowed_rel(frozenset({"dyn", "percept"})),
    ("allowed_act_call", 1): _allowed_rel(frozenset({"act"})),
    ("sort", 3): rel_sort3,
    ("transform_subterms", 3): rel_transform_subterms,
    ("collect_simple_terms", 4): rel_collect_simple_terms,
    ("this_agent_name", 1): rel_this_agent_name,
    ("this_task_name", 1): rel_this_task_name,
    ("this_thread_name", 1): rel_this_thread_name,
}
"""The relations here that need the program or the inference context."""
