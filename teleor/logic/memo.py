"""Memo tables for ``mrel`` / ``mfun`` declarations (refman 4.10.2.3).

A memoised relation keeps, per *call pattern*, every answer of the call: the pattern is the
call with its ``!``-moded arguments as given (they must be ground) and every other argument
replaced by a fresh variable.  The first call with a pattern runs the definition for the
pattern and stores all its answers; that call and every later one with the same pattern
are answered from the table (each answer unified with the call's own arguments, in the
order the definition gave them), so a memoised call gives the same answers as the plain
call would.  A memoised function keeps the value per tuple of (ground) arguments.

Invalidation: at load time each memoised definition's *dependencies* are found -- every
dynamic predicate (and ``$global``) it can read, through the relations and functions it
calls.  An entry remembers the fact table of each dependency it was computed from; the
BeliefStore makes a new table only for the predicates an update changes, so an entry whose
tables are all still the ones the current beliefs hold is valid, and one whose
dependencies changed is recomputed on its next call ("each time the belief store is
updated ... for those that overlap the cached results are removed").  A definition that
calls through a variable (``call(C)``, ``R(X)``, a variable as a condition) may read
anything: its entries are valid only against the very beliefs they were computed from.
Impure calls (``now()``, ``random_num()``, action escapes) are not tracked, as in 1.0:
do not memoise definitions that make them.

A call whose ``!`` arguments are not ground (a mixed mode such as ``!list(?int)``, which
1.0 forbids in ``mrel``), or whose pattern has answers that are not ground, is run without
the table.  Each definition
keeps at most :data:`MAX_ENTRIES` patterns (then its table starts afresh).

The one hook in the engine: :func:`install`, called at the end of
``teleor.logic.compile.Database.load``; it replaces the ``solve`` of each memoised
relation and the ``call`` of each memoised function with the memoising versions, so that
every caller (compiled goals, generated code, ``call_term``) goes through the table.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Callable, Iterable, Iterator

from teleor.lang import ast as A
from teleor.logic.terms import Term, Var, is_ground, resolve, undo, unify
from teleor.model.keys import key_of
from teleor.model.reads import direct_reads
from teleor.logic.relations import never_det

if TYPE_CHECKING:
    from teleor.logic.compile import Context, Database

Key = tuple[str, int]

MAX_ENTRIES = 10_000
"""Call patterns one memo table keeps at most."""

ANY = None
"""The dependencies of a definition that may read anything."""


# ---------------------------------------------------------------- dependencies
def _meta(node: Any) -> bool:
    """Does a subtree call through a variable (so that it may read anything)?"""
    stack = [node]
    while stack:
        x = stack.pop()
        if isinstance(x, A.Apply) or (isinstance(x, A.Call) and x.name == "call"):
            return True
        if isinstance(x, (tuple, list)):
            stack.extend(x)
        elif hasattr(x, "__dataclass_fields__") and not isinstance(x, A.Var):
            stack.extend(getattr(x, f) for f in x.__dataclass_fields__ if f != "span")
    return False


def dependencies(prog: A.Program, key: Key, defined: set[Key]) -> frozenset[Key] | None:
    """The predicates (``("$name", 0)`` for a global) the definition of ``key`` can read,
    through the definitions it uses; None when it may read anything."""
    defs: dict[Key, list[Any]] = {}
    for it in prog.items:
        if isinstance(it, (A.RelRule, A.FunRule)):
            defs.setdefault(key_of(it.head), []).append(it)
    reads: set[Key] = set()
    seen: set[Key] = set()
    todo = [key]
    while todo:
        k = todo.pop()
        if k in seen:
            continue
        seen.add(k)
        reads.add(k)            # a defined relation may have remembered facts too
        if len(k) == 2 and k[1] == 1:
            reads.add(("$" + k[0], 0))
        for d in defs.get(k, ()):
            parts = (d.commit, d.body, d.head) if isinstance(d, A.RelRule) else \
                (d.guard, d.result, d.head)
            if _meta(parts[:2]):
                return ANY
            conds = parts[:2] if isinstance(d, A.RelRule) else parts[:1]   # (not a result)
            for c in conds:
                if c is not None and any(isinstance(a, A.Var) for a in A.condition_atoms(c)):
                    return ANY
            walked = (parts[0], parts[1], d.head) if isinstance(d, A.FunRule) else \
                (parts[0], parts[1])
            facts, uses = direct_reads(walked, defs.keys() | defined)
            reads |= facts | uses
            todo.extend(uses)
    return frozenset(reads)


# ---------------------------------------------------------------- the tables
class Table:
    """One memoised definition's entries: pattern -> (the state of its dependencies when
    computed, the answers or the value)."""

    def __init__(self, key: Key, inputs: tuple[int, ...], deps: frozenset[Key] | None) -> None:
        self.key = key
        self.inputs = inputs            # the positions of the `!` arguments
        self.deps = deps
        order = sorted(deps) if deps is not None else []
        self._facts = tuple(k for k in order if not k[0].startswith("$"))
        self._globals = tuple(k[0][1:] for k in order if k[0].startswith("$"))
        self.entries: dict[tuple[Term, ...], tuple[Any, Any]] = {}
        self.hits = 0
        self.misses = 0

    def state(self, ctx: "Context") -> Any:
        """What the entry's validity is checked against: the fact table of each
        dependency (by identity) and the value of each global one."""
        if self.deps is None:
            return (id(ctx.facts),)
        facts, g = ctx.facts, ctx.globals
        return (tuple([id(facts.get(k)) for k in self._facts]),
                tuple([g.get(n) for n in self._globals]))

    def lookup(self, pattern: tuple[Term, ...], ctx: "Context") -> tuple[bool, Any, Any]:
        state = self.state(ctx)
        got = self.entries.get(pattern)
        if got is not None and got[0] == state:
            self.hits += 1
            return True, got[1], state
        self.misses += 1
        return False, None, state

    def store(self, pattern: tuple[Term, ...], state: Any, value: Any) -> None:
        if len(self.entries) >= MAX_ENTRIES and pattern not in self.entries:
            self.entries.clear()
        self.entries[pattern] = (state, value)

    def clear(self) -> None:
        self.entries.clear()


def _keep_alive(state: Any, ctx: "Context", deps: frozenset[Key] | None) -> Any:
    """The fact tables an entry's state names by identity, kept referenced so that an id
    cannot be reused by a new table while the entry lives."""
    if deps is None:
        return (ctx.facts,)
    return tuple(ctx.facts.get(k) for k in sorted(deps) if not k[0].startswith("$"))


def memo_relation(table: Table, solve: Callable[[tuple[Term, ...], "Context"], Iterator[None]]
                  ) -> Callable[[tuple[Term, ...], "Context"], Iterable[None]]:
    """The memoising ``solve`` of a relation whose plain one is ``solve``."""
    inputs = table.inputs

    def memo_solve(args: tuple[Term, ...], ctx: "Context") -> Iterable[None]:
        given = tuple(resolve(args[i]) for i in inputs)
        if not all(is_ground(g) for g in given):
            return solve(args, ctx)        # not a call pattern the table can key
        ok, answers, state = table.lookup(given, ctx)
        if not ok:
            fresh: list[Term] = [Var() for _ in args]
            for i, g in zip(inputs, given):
                fresh[i] = g
            call = tuple(fresh)
            trail = ctx.trail
            mark = len(trail)
            found = []
            for _ in solve(call, ctx):
                found.append(tuple(resolve(a) for a in call))
            undo(trail, mark)
            if not all(is_ground(a) for ans in found for a in ans):
                return solve(args, ctx)    # answers with variables: not kept (shared vars)
            answers = (tuple(found), _keep_alive(state, ctx, table.deps))
            table.store(given, state, answers)
        return _answer(args, answers[0], ctx)
    return memo_solve


def _answer(args: tuple[Term, ...], answers: tuple[tuple[Term, ...], ...],
            ctx: "Context") -> Iterator[None]:
    trail = ctx.trail
    for ans in answers:
        mark = len(trail)
        if all(unify(a, v, trail) for a, v in zip(args, ans)):
            yield
        undo(trail, mark)


def memo_function(table: Table, call: Callable[[tuple[Term, ...], "Context", Any], Term]
                  ) -> Callable[[tuple[Term, ...], "Context", Any], Term]:
    """The memoising ``call`` of a function whose plain one is ``call``."""
    def memo_call(args: tuple[Term, ...], ctx: "Context", span: Any) -> Term:
        given = tuple(resolve(a) for a in args)
        if not all(is_ground(g) for g in given):
            return call(args, ctx, span)   # (the plain call reports the unbound argument)
        ok, value, state = table.lookup(given, ctx)
        if ok:
            return value[0]  # type: ignore[no-any-return]
        result = call(args, ctx, span)
        table.store(given, state, (result, _keep_alive(state, ctx, table.deps)))
        return result
    return memo_call


def install(db: "Database", prog: A.Program) -> dict[Key, Table]:
    """Give every ``mrel``/``mfun`` of ``prog`` a memo table (``db.memo``)."""
    tables: dict[Key, Table] = {}
    defined = set(db.preds) | set(db.funs)
    for it in prog.items:
        if not (isinstance(it, A.Decl) and it.memo and it.params is not None):
            continue
        key = (it.name, len(it.params))
        deps = dependencies(prog, key, defined)
        if it.kind == "fun" and key in db.funs:
            fun = db.funs[key]
            table = Table(key, tuple(range(len(it.params))), deps)
            fun.call = memo_function(table, fun.call)  # type: ignore[method-assign, assignment]
            tables[key] = table
        elif it.kind == "rel" and key in db.preds:
            pred = db.preds[key]
            inputs = tuple(i for i, p in enumerate(it.params) if p.mode == "!")
            table = Table(key, inputs, deps)
            pred.solve = memo_relation(table, pred.solve)  # type: ignore[method-assign, assignment]
            pred.det = never_det    # its answers come through the memo table
            tables[key] = table
    return tables
