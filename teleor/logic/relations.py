"""Relations and functions of a program: :class:`Pred` (clauses, the first-argument
index, the reference ``solve``) and :class:`Fun` (the first rule whose head matches and
whose guard holds wins).  :mod:`teleor.logic.codegen` may replace a relation's ``solve`` by
generated code that does the same."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Callable, Iterator

from teleor.diagnostics import Span
from teleor.logic.builtins import EvalError
from teleor.logic.context import MAX_DEPTH, Context, Goal, Key
from teleor.logic.templates import ArgsFn, build, closure_matcher, first_key, list_sub
from teleor.logic.terms import CONS, NIL, Struct, Term, Var, deref, is_ground, resolve, term_text, undo

if TYPE_CHECKING:
    from teleor.logic.goals import GoalIR


@dataclass
class Clause:
    nvars: int
    head: tuple[Any, ...]
    commit: Goal | None
    body: Goal | None
    span: Span
    match: ArgsFn = field(default=closure_matcher(()))
    # the body as the code generator reads it (None: a clause with a `::` commit)
    goals: "list[GoalIR] | None" = None
    # a generated generator running head and body in one frame, when generated
    run: Callable[[tuple[Term, ...], Context], Iterator[None]] | None = None


class Pred:
    """A relation defined by program clauses (and, maybe, by facts in the store too)."""

    def __init__(self, key: Key) -> None:
        self.key = key
        self.clauses: list[Clause] = []
        self._by_first: dict[Any, list[Clause]] | None = None
        self._var_first: list[Clause] = []
        self._no_index = False
        self.generated = False     # is `solve` the generated code (codegen.generate_pred)?
        # the deterministic entry (codegen.generate_det): True / False when the call has one
        # answer / none (its bindings left on the trail), None when only `solve` can tell
        self.det: Callable[[tuple[Term, ...], Context], bool | None] = never_det

    def add(self, clause: Clause) -> None:
        self.clauses.append(clause)
        self._by_first = None

    def _index(self) -> dict[Any, list[Clause]]:
        by: dict[Any, list[Clause]] = {}
        var_first: list[Clause] = []
        keys: list[Any] = []
        for c in self.clauses:
            k = first_key(c.head[0]) if c.head else None
            if k is None:
                var_first.append(c)
                for kk in keys:
                    by[kk].append(c)
            else:
                if k not in by:
                    keys.append(k)
                    by[k] = list(var_first)  # the var-first clauses before this one
                by[k].append(c)
        # lists: tell `[X]` (tail []) from `[X, Y, ..]` (tail a cons) apart, so that a call
        # with a long list does not try the one-element clause (and the other way round)
        lk = ("$s", CONS, 2)
        if lk in by:
            for sub in ("nil", "cons"):
                by[lk + (sub,)] = [c for c in by[lk] if list_sub(c.head) in (sub, None)]
        self._var_first = var_first
        self._by_first = by
        # an index that cannot rule out a clause is not worth consulting
        self._no_index = len(self.clauses) < 2 or all(len(v) == len(self.clauses)
                                                       for v in by.values())
        return by

    def index_table(self) -> dict[Any, list[Clause]]:
        """The first-argument index: clauses by the key of their first head argument."""
        return self._by_first if self._by_first is not None else self._index()

    def var_first(self) -> list[Clause]:
        """The clauses whose first head argument is a variable (or evaluated)."""
        self.index_table()
        return self._var_first

    def no_index(self) -> bool:
        """Can the index rule out no clause (so it is not worth consulting)?"""
        self.index_table()
        return self._no_index

    def select(self, args: tuple[Term, ...]) -> list[Clause]:
        by = self._by_first if self._by_first is not None else self._index()
        if not args or self._no_index:
            return self.clauses
        a = deref(args[0])
        ta = type(a)
        if ta is Var:
            return self.clauses
        if ta is Struct:
            k: Any = ("$s", a.name, len(a.args))  # type: ignore[union-attr]
            if a.name == CONS and len(a.args) == 2:  # type: ignore[union-attr]
                tail = deref(a.args[1])  # type: ignore[union-attr]
                if tail is NIL:
                    k = k + ("nil",)
                elif type(tail) is Struct and tail.name == CONS:
                    k = k + ("cons",)
        else:
            k = a
        return by.get(k, self._var_first)

    def solve(self, args: tuple[Term, ...], ctx: Context) -> Iterator[None]:
        depth = ctx.depth = ctx.depth + 1
        if depth > MAX_DEPTH:
            ctx.depth -= 1
            raise EvalError(f"calls nested deeper than {MAX_DEPTH} (in "
                            f"{self.key[0]}/{self.key[1]}): runaway recursion?")
        # ctx.depth counts live nested calls: decremented when this generator is exhausted;
        # whoever abandons a generator early (negation, once, commit) restores the depth.
        trail = ctx.trail
        for cl in self.select(args):
            run = cl.run
            if run is not None:
                yield from run(args, ctx)
                continue
            frame: list[Any] = [None] * cl.nvars
            mark = len(trail)
            if cl.match(args, frame, trail, ctx):
                if cl.commit is not None:
                    committed = False
                    saved = ctx.depth
                    for _ in cl.commit(frame, ctx):
                        committed = True
                        break
                    ctx.depth = saved
                    if committed:
                        if cl.body is None:
                            yield
                        else:
                            yield from cl.body(frame, ctx)
                        undo(trail, mark)
                        ctx.depth -= 1
                        return
                elif cl.body is None:
                    yield
                else:
                    yield from cl.body(frame, ctx)
            undo(trail, mark)
        table = ctx.facts.get(self.key)
        if table is not None:
            yield from table.solve(args, trail)
        ctx.depth -= 1


def never_det(args: tuple[Term, ...], ctx: Context) -> bool | None:
    """The deterministic entry of a relation that has none: it cannot tell."""
    return None


@dataclass
class FunRuleC:
    nvars: int
    head: tuple[Any, ...]
    guard: Goal | None
    result: Any
    span: Span
    match: ArgsFn = field(default=closure_matcher(()))


class Fun:
    """A QuLog function: the first rule whose head matches and whose guard holds wins."""

    def __init__(self, key: Key) -> None:
        self.key = key
        self.rules: list[FunRuleC] = []

    def call(self, args: tuple[Term, ...], ctx: Context, span: Span | None) -> Term:
        for a in args:
            if not is_ground(a):
                raise EvalError(f"function {self.key[0]}/{self.key[1]} called with an unbound "
                                f"argument: {self.key[0]}({', '.join(term_text(x) for x in args)})",
                                span)
        trail = ctx.trail
        for r in self.rules:
            frame: list[Any] = [None] * r.nvars
            mark = len(trail)
            if r.match(args, frame, trail, ctx):
                ok = r.guard is None
                if r.guard is not None:
                    saved = ctx.depth
                    for _ in r.guard(frame, ctx):
                        ok = True
                        break
                    ctx.depth = saved
                if ok:
                    value = resolve(build(r.result, frame, ctx))
                    undo(trail, mark)
                    if not is_ground(value):
                        raise EvalError(f"function {self.key[0]}/{self.key[1]} returned "
                                        f"the non-ground value `{term_text(value)}`", r.span)
                    return value
            undo(trail, mark)
        call = f"{self.key[0]}({', '.join(term_text(a) for a in args)})"
        raise EvalError(f"no rule of function {self.key[0]}/{self.key[1]} matches `{call}`", span)
