"""Clauses and guards compiled once into Python closures.

* Each clause's variables are numbered into slots; a call allocates one frame (a list) and
  head unification fills slots directly, so renaming a clause apart is one allocation.
* Terms in clause bodies are *templates* (constants, :class:`Slot`, :class:`SFun` for
  compound terms, :class:`SEval` for arithmetic and function calls evaluated as the term is
  built); ground subterms are built once at compile time.
* A goal compiles to ``goal(frame, ctx) -> iterator``: each iteration is one answer (its
  bindings on ``ctx.trail``); a goal undoes its own bindings when it is exhausted.  Search
  is therefore lazy and in Prolog order: clauses top to bottom, conditions left to right.
* Program clauses are indexed on their first argument (lists: on whether the tail is
  ``[]``); dynamic facts (percepts, beliefs) live in :class:`FactTable` objects indexed on
  every argument, and a call uses the smallest candidate list among its bound arguments.
* On top of the closures, each relation whose clauses have no ``::`` commit is generated
  as Python source (``Pred.generate``): one generator with every clause inline, head
  unification as straight-line code, calls of relations and fact tables and ``not`` of
  them as nested loops, any other goal through its closure, and body terms that repeat a
  head subterm reusing the matched term.  The closures remain the reference semantics;
  the engine-vs-reference-solver property test runs through the generated code.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable, Iterator, Mapping

from teleor.diagnostics import Span
from teleor.lang import ast as A
from teleor.logic import builtins as B
from teleor.logic import qulog as Q
from teleor.logic.builtins import EvalError
from teleor.logic.terms import (CONS, NIL, TUPLE, Atom, Struct, Term, Var, deref, is_ground,
                                make_list, occurs, resolve, term_text, undo, unify)

Goal = Callable[[list[Any], "Context"], Iterable[None]]
Key = tuple[str, int]

MAX_DEPTH = 2000
"""Relation calls nested deeper than this raise ``EvalError`` (runaway recursion).  Search
nests one Python generator per call level (a conjunction adds none), so the interpreter's
recursion limit is raised to RECURSION_LIMIT; that limit is kept low enough that Python
raises RecursionError (reported by callers as :func:`too_deep`) before the C stack of an
8 MiB thread could overflow."""
RECURSION_LIMIT = 18_000


def too_deep() -> EvalError:
    return EvalError("calls nested too deeply for the interpreter's stack: runaway recursion?")

_ONE = (None,)
_NONE: tuple[()] = ()


# ---------------------------------------------------------------- templates
class Slot:
    __slots__ = ("i", "name")

    def __init__(self, i: int, name: str) -> None:
        self.i = i
        self.name = name

    def __repr__(self) -> str:
        return f"Slot({self.i}, {self.name})"


class SFun:
    __slots__ = ("name", "args")

    def __init__(self, name: str, args: tuple[Any, ...]) -> None:
        self.name = name
        self.args = args


class SEval:
    """A subterm computed when the term is built (arithmetic, a function call, a global)."""

    __slots__ = ("fn", "span")

    def __init__(self, fn: Callable[[list[Any], "Context"], Term], span: Span) -> None:
        self.fn = fn
        self.span = span


def build(t: Any, frame: list[Any], ctx: "Context") -> Term:
    tt = type(t)
    if tt is Slot:
        v = frame[t.i]
        if v is None:
            v = frame[t.i] = Var(t.name)
        return v  # type: ignore[no-any-return]
    if tt is SFun:
        return Struct(t.name, tuple([build(a, frame, ctx) for a in t.args]))
    if tt is SEval:
        return t.fn(frame, ctx)  # type: ignore[no-any-return]
    return t  # type: ignore[no-any-return]


def unify_head(t: Any, term: Term, frame: list[Any], trail: list[Var], ctx: "Context") -> bool:
    tt = type(t)
    if tt is Slot:
        v = frame[t.i]
        if v is None:
            frame[t.i] = term
            return True
        return unify(v, term, trail)
    while type(term) is Var:
        r = term.ref
        if r is None:
            value = build(t, frame, ctx)
            if occurs(term, value):
                return False
            trail.append(term)
            term.ref = value
            return True
        term = r
    if tt is SFun:
        if type(term) is not Struct or term.name != t.name or len(term.args) != len(t.args):
            return False
        for a, b in zip(t.args, term.args):
            if not unify_head(a, b, frame, trail, ctx):
                return False
        return True
    if tt is SEval:
        return unify(t.fn(frame, ctx), term, trail)
    if tt is Struct:
        return unify(t, term, trail)
    return term is t or (type(term) is tt and term == t)


HeadFn = Callable[[Term, list[Any], list[Var], "Context"], bool]
ArgsFn = Callable[[tuple[Term, ...], list[Any], list[Var], "Context"], bool]


def head_matcher(t: Any, seen: set[int]) -> HeadFn:
    """A closure unifying one head argument template with a term.  ``seen`` holds the slots
    already filled by earlier arguments: a slot's first occurrence just stores the term."""
    tt = type(t)
    if tt is Slot:
        i = t.i
        if i not in seen:
            seen.add(i)

            def store(term: Term, frame: list[Any], trail: list[Var], ctx: Context) -> bool:
                frame[i] = term
                return True
            return store

        def same(term: Term, frame: list[Any], trail: list[Var], ctx: Context) -> bool:
            return unify(frame[i], term, trail)
        return same
    if tt is SFun:
        name, n, tmpl = t.name, len(t.args), t
        subs = [head_matcher(a, seen) for a in t.args]
        if n == 2:
            s0, s1 = subs

            def match2(term: Term, frame: list[Any], trail: list[Var], ctx: Context) -> bool:
                while type(term) is Var:
                    r = term.ref
                    if r is None:
                        value = build(tmpl, frame, ctx)
                        if occurs(term, value):
                            return False
                        term.ref = value
                        trail.append(term)
                        return True
                    term = r
                if type(term) is not Struct or term.name != name or len(term.args) != 2:
                    return False
                args = term.args
                return s0(args[0], frame, trail, ctx) and s1(args[1], frame, trail, ctx)
            return match2

        def match(term: Term, frame: list[Any], trail: list[Var], ctx: Context) -> bool:
            while type(term) is Var:
                r = term.ref
                if r is None:
                    value = build(tmpl, frame, ctx)
                    if occurs(term, value):
                        return False
                    term.ref = value
                    trail.append(term)
                    return True
                term = r
            if type(term) is not Struct or term.name != name or len(term.args) != n:
                return False
            for sub, a in zip(subs, term.args):
                if not sub(a, frame, trail, ctx):
                    return False
            return True
        return match
    if tt is SEval:
        fn = t.fn

        def evaluated(term: Term, frame: list[Any], trail: list[Var], ctx: Context) -> bool:
            return unify(fn(frame, ctx), term, trail)
        return evaluated
    if tt is Struct:
        return lambda term, frame, trail, ctx: unify(t, term, trail)
    const, tc = t, tt

    def constant(term: Term, frame: list[Any], trail: list[Var], ctx: Context) -> bool:
        while type(term) is Var:
            r = term.ref
            if r is None:
                term.ref = const
                trail.append(term)
                return True
            term = r
        return term is const or (type(term) is tc and term == const)
    return constant


def args_matcher(templates: tuple[Any, ...]) -> ArgsFn:
    """One function unifying all head arguments with a call's arguments, generated as
    straight-line Python for this head (one call instead of one closure per subterm)."""
    try:
        return _generate_matcher(templates)
    except RecursionError:  # an absurdly deep head: fall back to the closures
        return closure_matcher(templates)


def _tkey(t: Any) -> Any:
    """A structural key of a template (for sharing a matched head subterm in the body)."""
    tt = type(t)
    if tt is Slot:
        return ("V", t.i)
    if tt is SFun:
        return ("S", t.name, tuple(_tkey(a) for a in t.args))
    if tt is SEval:
        return ("E", id(t))
    if tt is Atom or tt is Struct:
        return ("C", id(t))
    return ("N", tt.__name__, t)


def emit_head_match(templates: tuple[Any, ...], env: dict[str, Any], fail: str, ind: str,
                    names: Callable[[str], str], seen: set[int],
                    shared: dict[Any, str] | None = None) -> list[str]:
    """Straight-line Python unifying head templates with ``args[i]``; ``fail`` is the
    statement run on a mismatch.  Fills ``seen`` with the slots it sets and, if given,
    ``shared`` with the local variable holding each compound subterm's value."""
    out: list[str] = []

    def const(value: Any) -> str:
        n = names("k")
        env[n] = value
        return n

    def emit(t: Any, src: str, ind: str, lines: list[str]) -> tuple[str, list[Any]] | None:
        """Lines matching template ``t`` against ``src``; for a compound, the local holding
        its value and those of its compound subterms (``(name, [(j, child), ...])``)."""
        tt = type(t)
        if tt is Slot:
            if t.i not in seen:
                seen.add(t.i)
                lines.append(f"{ind}frame[{t.i}] = {src}")
            else:
                lines.append(f"{ind}if not unify(frame[{t.i}], {src}, trail): {fail}")
            return None
        if tt is SEval:
            lines.append(f"{ind}if not unify({const(t.fn)}(frame, ctx), {src}, trail): {fail}")
            return None
        if tt is Struct:
            lines.append(f"{ind}if not unify({const(t)}, {src}, trail): {fail}")
            return None
        x = names("x")
        lines.append(f"{ind}{x} = {src}")
        lines.append(f"{ind}while type({x}) is Var and {x}.ref is not None: {x} = {x}.ref")
        if tt is SFun:
            k = const(t)
            a = names("a")
            inner: list[str] = [f"{ind}    {a} = {x}.args"]
            children: list[Any] = []
            for j, sub in enumerate(t.args):
                child = emit(sub, f"{a}[{j}]", ind + "    ", inner)
                if child is not None:
                    children.append((j, child))
            b = names("b")
            lines.append(f"{ind}if type({x}) is Var:")
            lines.append(f"{ind}    {b} = build({k}, frame, ctx)")
            lines.append(f"{ind}    if occurs({x}, {b}): {fail}")
            lines.append(f"{ind}    {x}.ref = {b}")
            lines.append(f"{ind}    trail.append({x})")
            lines.append(f"{ind}    {x} = {b}")
            # the locals of the compound subterms hold their values on this path too (the
            # body may reuse them: `s(f(_, g(B))) <= t(g(B))` called with `s(L)`, L unbound)

            def assign(parent: str, kids: list[Any], ind2: str) -> None:
                for j, (cname, ckids) in kids:
                    lines.append(f"{ind2}{cname} = {parent}.args[{j}]")
                    assign(cname, ckids, ind2)
            assign(x, children, ind + "    ")
            lines.append(f"{ind}elif type({x}) is Struct and {x}.name == {t.name!r} "
                         f"and len({x}.args) == {len(t.args)}:")
            lines.extend(inner)
            lines.append(f"{ind}else:")
            lines.append(f"{ind}    {fail}")
            if shared is not None:
                shared.setdefault(_tkey(t), x)
            return (x, children)
        k = const(t)
        lines.append(f"{ind}if type({x}) is Var:")
        lines.append(f"{ind}    {x}.ref = {k}")
        lines.append(f"{ind}    trail.append({x})")
        if tt is Atom:
            lines.append(f"{ind}elif {x} is not {k}: {fail}")
        else:
            tn = names("T")
            env[tn] = tt
            lines.append(f"{ind}elif type({x}) is not {tn} or {x} != {k}: {fail}")
        return None

    for i, t in enumerate(templates):
        emit(t, f"args[{i}]", ind, out)
    return out


def _generate_matcher(templates: tuple[Any, ...]) -> ArgsFn:
    env: dict[str, Any] = {"Var": Var, "Struct": Struct, "unify": unify, "build": build,
                           "occurs": occurs}
    counter = [0]

    def names(prefix: str) -> str:
        counter[0] += 1
        return f"{prefix}{counter[0]}"

    body = emit_head_match(templates, env, "return False", "    ", names, set())
    src = "def match(args, frame, trail, ctx):\n" + "\n".join(body) + "\n    return True"
    exec(src, env)  # noqa: S102 - generated from compiled templates only
    return env["match"]  # type: ignore[no-any-return]


def closure_matcher(templates: tuple[Any, ...]) -> ArgsFn:
    """One closure unifying all head arguments, specialised for small arities."""
    seen: set[int] = set()
    ms = [head_matcher(t, seen) for t in templates]
    if not ms:
        return lambda args, frame, trail, ctx: True
    if len(ms) == 1:
        m0 = ms[0]
        return lambda args, frame, trail, ctx: m0(args[0], frame, trail, ctx)
    if len(ms) == 2:
        m0, m1 = ms
        return lambda args, frame, trail, ctx: (m0(args[0], frame, trail, ctx)
                                                and m1(args[1], frame, trail, ctx))
    if len(ms) == 3:
        m0, m1, m2 = ms
        return lambda args, frame, trail, ctx: (m0(args[0], frame, trail, ctx)
                                                and m1(args[1], frame, trail, ctx)
                                                and m2(args[2], frame, trail, ctx))

    def match_all(args: tuple[Term, ...], frame: list[Any], trail: list[Var], ctx: Context) -> bool:
        for m, a in zip(ms, args):
            if not m(a, frame, trail, ctx):
                return False
        return True
    return match_all


# ---------------------------------------------------------------- facts
class FactTable:
    """The facts of one dynamic predicate, in insertion order, indexed on every argument."""

    __slots__ = ("rows", "_index")

    def __init__(self, rows: Iterable[tuple[Term, ...]]) -> None:
        self.rows: tuple[tuple[Term, ...], ...] = tuple(rows)
        self._index: dict[int, dict[Term, list[tuple[Term, ...]]]] = {}

    def __len__(self) -> int:
        return len(self.rows)

    def index(self, i: int) -> dict[Term, list[tuple[Term, ...]]]:
        idx = self._index.get(i)
        if idx is None:
            idx = {}
            for row in self.rows:
                idx.setdefault(row[i], []).append(row)
            self._index[i] = idx
        return idx

    def candidates(self, args: tuple[Term, ...]) -> Iterable[tuple[Term, ...]]:
        best: Iterable[tuple[Term, ...]] | None = None
        best_n = len(self.rows)
        for i, a in enumerate(args):
            while type(a) is Var:
                r = a.ref
                if r is None:
                    break
                a = r
            ta = type(a)
            if ta is Var or (ta is Struct and not is_ground(a)):
                continue
            lst = self.index(i).get(a, _NONE)
            n = len(lst)
            if n < best_n or best is None:
                best, best_n = lst, n
                if n == 0:
                    return _NONE
        return self.rows if best is None else best

    def solve(self, args: tuple[Term, ...], trail: list[Var]) -> Iterator[None]:
        if len(args) == 2:
            return self._solve2(args[0], args[1], trail)
        return self._solve(args, trail)

    def _solve2(self, a0: Term, a1: Term, trail: list[Var]) -> Iterator[None]:
        """The common case, two arguments: use the index of whichever is bound, and skip
        unifying the argument the index already matched."""
        while type(a0) is Var:
            r = a0.ref
            if r is None:
                break
            a0 = r
        if type(a0) is not Var and (type(a0) is not Struct or is_ground(a0)):
            rows = self.index(0).get(a0, _NONE)
            for row in rows:
                if type(a0) is not type(row[0]):  # 1 and 1.0 share an index entry
                    continue
                mark = len(trail)
                if unify(a1, row[1], trail):
                    yield
                undo(trail, mark)
            return
        b = a1
        while type(b) is Var:
            r = b.ref
            if r is None:
                break
            b = r
        if type(b) is not Var and (type(b) is not Struct or is_ground(b)):
            for row in self.index(1).get(b, _NONE):
                if type(b) is not type(row[1]):
                    continue
                mark = len(trail)
                if unify(a0, row[0], trail):
                    yield
                undo(trail, mark)
            return
        yield from self._solve((a0, a1), trail)

    def _solve(self, args: tuple[Term, ...], trail: list[Var]) -> Iterator[None]:
        for row in self.candidates(args):
            mark = len(trail)
            for a, v in zip(args, row):
                if not unify(a, v, trail):
                    break
            else:
                yield
            undo(trail, mark)


FactSource = Mapping[Key, FactTable]


class Context:
    """One inference: the trail, the facts to query, the global numbers."""

    __slots__ = ("facts", "globals", "trail", "depth", "clock", "start")

    def __init__(self, facts: FactSource, globals: Mapping[str, int | float] | None = None,
                 clock: Callable[[], float] | None = None) -> None:
        self.facts = facts
        self.globals = globals if globals is not None else {}
        self.trail: list[Var] = []
        self.depth = 0
        self.clock = clock          # the agent's clock for now(); wall time when not given
        self.start = 0.0

    def now(self) -> float:
        return self.clock() if self.clock is not None else time.time()


# ---------------------------------------------------------------- predicates and functions
@dataclass
class Clause:
    nvars: int
    head: tuple[Any, ...]
    commit: Goal | None
    body: Goal | None
    span: Span
    match: ArgsFn = field(init=False)
    # a generated generator running head and body in one frame, when the body allows
    run: Callable[[tuple[Term, ...], "Context"], Iterator[None]] | None = None

    def __post_init__(self) -> None:
        self.match = args_matcher(self.head)


class Pred:
    """A relation defined by program clauses (and, maybe, by facts in the store too)."""

    def __init__(self, key: Key) -> None:
        self.key = key
        self.clauses: list[Clause] = []
        self._by_first: dict[Any, list[Clause]] | None = None
        self._var_first: list[Clause] = []
        self._no_index = False

    def add(self, clause: Clause) -> None:
        self.clauses.append(clause)
        self._by_first = None

    def _index(self) -> dict[Any, list[Clause]]:
        by: dict[Any, list[Clause]] = {}
        var_first: list[Clause] = []
        keys: list[Any] = []
        for c in self.clauses:
            k = _first_key(c.head[0]) if c.head else None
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
                by[lk + (sub,)] = [c for c in by[lk] if _list_sub(c) in (sub, None)]
        self._var_first = var_first
        self._by_first = by
        # an index that cannot rule out a clause is not worth consulting
        self._no_index = len(self.clauses) < 2 or all(len(v) == len(self.clauses)
                                                       for v in by.values())
        return by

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

    def generate(self) -> None:
        """When every clause has generated code, generate the whole relation as one
        generator (the clauses inline, chosen by the first-argument index)."""
        codes = [getattr(c.run, "code", None) for c in self.clauses]
        if not codes or any(c is None for c in codes):
            return
        by = self._by_first if self._by_first is not None else self._index()
        pos = {id(c): i for i, c in enumerate(self.clauses)}
        idx_all = list(range(len(self.clauses)))
        idx_by = {k: [pos[id(c)] for c in v] for k, v in by.items()}
        idx_var = [pos[id(c)] for c in self._var_first]
        no_index = self._no_index
        env: dict[str, Any] = {"MAX_DEPTH": MAX_DEPTH, "EvalError": EvalError, "Var": Var,
                               "NIL": NIL,
                               "Struct": Struct, "KEY": self.key, "IDX_ALL": idx_all,
                               "IDX_BY": idx_by, "IDX_VAR": idx_var}
        lines = ["def solve(args, ctx):",
                 "    depth = ctx.depth = ctx.depth + 1",
                 "    if depth > MAX_DEPTH:",
                 "        ctx.depth -= 1",
                 "        raise EvalError(f'calls nested deeper than {MAX_DEPTH} (in "
                 "{KEY[0]}/{KEY[1]}): runaway recursion?')",
                 "    trail = ctx.trail",
                 "    if True:"]
        if no_index or not self.key[1]:
            lines.append("        chosen = IDX_ALL")
        else:
            lines += ["        a = args[0]",
                      "        while type(a) is Var:",
                      "            r = a.ref",
                      "            if r is None: break",
                      "            a = r",
                      "        if type(a) is Var: chosen = IDX_ALL",
                      "        elif type(a) is Struct:",
                      "            k = ('$s', a.name, len(a.args))",
                      "            if a.name == '.' and len(a.args) == 2:",
                      "                tl = a.args[1]",
                      "                while type(tl) is Var:",
                      "                    r = tl.ref",
                      "                    if r is None: break",
                      "                    tl = r",
                      "                if tl is NIL: k = k + ('nil',)",
                      "                elif type(tl) is Struct and tl.name == '.': k = k + ('cons',)",
                      "            chosen = IDX_BY.get(k, IDX_VAR)",
                      "        else: chosen = IDX_BY.get(a, IDX_VAR)"]
        lines.append("        for ci in chosen:")
        for i, code in enumerate(codes):
            body, cenv = code  # type: ignore[misc]
            env.update(cenv)
            lines.append(f"            {'if' if i == 0 else 'elif'} ci == {i}:")
            lines.extend("                " + x for x in body)
        lines += ["        table = ctx.facts.get(KEY)",
                  "        if table is not None:",
                  "            yield from table.solve(args, trail)",
                  "    ctx.depth -= 1"]
        try:
            exec("\n".join(lines), env)  # noqa: S102 - generated from compiled templates only
        except (SyntaxError, RecursionError):
            return
        self.solve = env["solve"]  # type: ignore[method-assign]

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


def _list_sub(c: "Clause") -> str | None:
    """For a clause whose first head argument is a list pattern: is its tail `[]`
    ("nil"), another cons ("cons"), or open (None)?"""
    if not c.head:
        return None
    t = c.head[0]
    if type(t) in (SFun, Struct) and t.name == CONS and len(t.args) == 2:
        tail = t.args[1]
        if tail is NIL:
            return "nil"
        if type(tail) in (SFun, Struct) and tail.name == CONS:
            return "cons"
    return None


def _first_key(t: Any) -> Any:
    tt = type(t)
    if tt is Slot or tt is SEval:
        return None
    if tt is SFun:
        return ("$s", t.name, len(t.args))
    if tt is Struct:
        return ("$s", t.name, len(t.args))
    return t


@dataclass
class FunRuleC:
    nvars: int
    head: tuple[Any, ...]
    guard: Goal | None
    result: Any
    span: Span
    match: ArgsFn = field(init=False)

    def __post_init__(self) -> None:
        self.match = args_matcher(self.head)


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


# ---------------------------------------------------------------- scopes
class Scope:
    """Variable names to frame slots, for one clause or one TeleoR rule."""

    def __init__(self) -> None:
        self.slots: dict[str, int] = {}
        self.size = 0

    def slot(self, name: str) -> Slot:
        if name == "_":
            i = self.size
            self.size += 1
            return Slot(i, "_")
        i = self.slots.get(name)  # type: ignore[assignment]
        if i is None:
            i = self.slots[name] = self.size
            self.size += 1
        return Slot(i, name)


# ---------------------------------------------------------------- the database
DYNAMIC_KINDS = ("percept", "dyn")
CONTROL_RELATIONS = {("true", 0), ("false", 0)}


class Database:
    """A program's relations, functions and types, compiled.  Build with :meth:`load`."""

    def __init__(self, types: B.TypeTable) -> None:
        self.types = types
        self.preds: dict[Key, Pred] = {}
        self.funs: dict[Key, Fun] = {}
        self.fun_names: set[Key] = set()
        self.dynamic: set[Key] = set()
        self.declared: dict[Key, A.Decl] = {}
        self.global_keys: set[Key] = set()   # `int count := 0` reads as the relation count/1
        self._gen_counter = 0
        self.generated = True
        self.memo: dict[Key, Any] = {}       # mrel / mfun memo tables (teleor/logic/memo.py)

    # -- loading
    @staticmethod
    def load(prog: A.Program, generate: bool = True) -> "Database":
        """Compile ``prog``.  ``generate=False`` keeps to the reference closures (no
        generated Python source): the property tests compare the two."""
        # Search nests Python generators (a few frames per call level): make room for
        # about MAX_DEPTH levels; beyond that, callers turn RecursionError into too_deep().
        if sys.getrecursionlimit() < RECURSION_LIMIT:
            sys.setrecursionlimit(RECURSION_LIMIT)
        db = Database(B.TypeTable.from_program(prog))
        db.generated = generate
        rel_rules = [it for it in prog.items if isinstance(it, A.RelRule)]
        fun_rules = [it for it in prog.items if isinstance(it, A.FunRule)]
        for it in prog.items:
            if isinstance(it, A.Decl) and it.params is not None:
                key = (it.name, len(it.params))
                db.declared[key] = it
                if it.kind in DYNAMIC_KINDS:
                    db.dynamic.add(key)
                if it.kind == "fun":
                    db.fun_names.add(key)
        for fr in fun_rules:
            db.fun_names.add(_head_key(fr.head))
        db.global_keys = {(it.name, 1) for it in prog.items if isinstance(it, A.GlobalDecl)}
        for key in db.fun_names:
            db.funs[key] = Fun(key)
        for rr in rel_rules:
            key = _head_key(rr.head)
            if key not in db.preds:
                db.preds[key] = Pred(key)
        for rr in rel_rules:
            db.preds[_head_key(rr.head)].add(db._compile_clause(rr))
        for fr in fun_rules:
            db.funs[_head_key(fr.head)].rules.append(db._compile_fun_rule(fr))
        for pred in db.preds.values() if generate else ():
            pred.generate()
        from teleor.logic.memo import install   # mrel / mfun: their memo tables
        db.memo = install(db, prog)
        return db

    def _compile_clause(self, rr: A.RelRule) -> Clause:
        scope = Scope()
        head = tuple(self.term(a, scope) for a in _head_args(rr.head))
        if rr.commit is None and self.generated:
            body_goals: list[A.Cond] = ([] if rr.body is None else
                          list(rr.body.items) if isinstance(rr.body, A.Conj) else [rr.body])
            mark = scope.size, dict(scope.slots)
            try:
                run = self._generate_clause(head, body_goals, scope)
            except (RecursionError, SyntaxError):
                run = None
            if run is not None:
                clause = Clause(scope.size, head, None, None, rr.span)
                clause.run = run
                return clause
            scope.size, scope.slots = mark[0], mark[1]
        commit = self.goal(rr.commit, scope) if rr.commit is not None else None
        body = self.goal(rr.body, scope) if rr.body is not None else None
        clause = Clause(scope.size, head, commit, body, rr.span)
        if not self.generated:
            clause.match = closure_matcher(head)
        return clause

    def _generate_clause(self, head: tuple[Any, ...], goals: list[A.Cond],
                         scope: Scope) -> Callable[[tuple[Term, ...], Context], Iterator[None]]:
        """Generate one Python generator for a clause: its head match, then its body goals
        as nested loops (calls of relations and fact tables inline; other goals through
        their compiled closures), all in one frame."""
        env: dict[str, Any] = {"Var": Var, "Struct": Struct, "undo": undo, "_fresh": _fresh,
                               "unify": unify, "is_ground": is_ground, "occurs": occurs}
        self._gen_counter += 1000
        counter = [self._gen_counter]

        def name(value: Any, prefix: str = "k") -> str:
            counter[0] += 1
            n = f"{prefix}{counter[0]}"
            env[n] = value
            return n

        env["build"] = build

        def fresh_name(prefix: str) -> str:
            counter[0] += 1
            return f"{prefix}{counter[0]}"

        bound: set[int] = set()
        shared: dict[Any, str] = {}
        match_lines = emit_head_match(head, env, "break", "    ", fresh_name, bound, shared)

        def expr(t: Any) -> str:
            tt = type(t)
            if tt is Slot:
                if t.i in bound:
                    return f"frame[{t.i}]"
                bound.add(t.i)
                return f"_fresh(frame, {t.i}, {t.name!r})"
            if tt is SFun:
                same = shared.get(_tkey(t))
                if same is not None:
                    return same
                inner = ", ".join(expr(a) for a in t.args)
                return f"Struct({t.name!r}, ({inner}{',' if len(t.args) == 1 else ''}))"
            if tt is SEval:
                # evaluation reads slots; any slot it mentions gets created by build()
                return f"{name(t.fn, 'e')}(frame, ctx)"
            return name(t)

        lines = ["frame = [None] * {NVARS}",
                 "mark = len(trail)",
                 "while True:"] + match_lines
        ind = "    "
        pending_undos: list[tuple[str, str]] = []
        for g in goals:
            if isinstance(g, A.Atom) and g.name == "true":
                continue
            neg = g.cond if isinstance(g, A.Not) else None
            if isinstance(neg, (A.Call, A.Atom)) and not (isinstance(neg, A.Call) and neg.name in (
                    "not", "once", "type")):
                # `not p(...)` of a relation or fact table: inline, no closures
                nargs = neg.args if isinstance(neg, A.Call) else ()
                nkey = (neg.name, len(nargs))
                if nkey not in B.LIST_RELATIONS and nkey not in CONTROL_RELATIONS \
                        and nkey != ("type", 2) and nkey not in self.global_keys \
                        and nkey not in _META_CALLS:
                    argtext = ", ".join(expr(self.term(a, scope)) for a in nargs)
                    argtext += "," if len(nargs) == 1 else ""
                    counter[0] += 1
                    c = counter[0]
                    if nkey in self.preds:
                        gen = f"{name(self.preds[nkey], 'P')}.solve(({argtext}), ctx)"
                    else:
                        # the arguments are built whether or not the table exists: a slot
                        # they mention first is created here, and later goals read it
                        lines.append(f"{ind}na{c} = ({argtext})")
                        lines.append(f"{ind}nt{c} = ctx.facts.get({nkey!r})")
                        gen = f"(nt{c}.solve(na{c}, trail) if nt{c} is not None else ())"
                    lines.append(f"{ind}nm{c} = len(trail)")
                    lines.append(f"{ind}nd{c} = ctx.depth")
                    lines.append(f"{ind}found{c} = False")
                    lines.append(f"{ind}for _ in {gen}:")
                    lines.append(f"{ind}    found{c} = True")
                    lines.append(f"{ind}    break")
                    lines.append(f"{ind}if found{c}:")
                    lines.append(f"{ind}    undo(trail, nm{c})")
                    lines.append(f"{ind}    ctx.depth = nd{c}")
                    lines.append(f"{ind}else:")
                    ind += "    "
                    continue
            if isinstance(g, (A.Call, A.Atom)) and not (isinstance(g, A.Call)
                                                       and g.name in ("not", "once", "type")):
                args = g.args if isinstance(g, A.Call) else ()
                key = (g.name, len(args))
                if key in self.preds and key not in B.LIST_RELATIONS:
                    tmpls = [self.term(a, scope) for a in args]
                    argtext = ", ".join(expr(t) for t in tmpls)
                    if len(tmpls) == 1:
                        argtext += ","
                    lines.append(f"{ind}for _ in {name(self.preds[key], 'P')}.solve(({argtext}), ctx):")
                    ind += "    "
                    continue
                if key not in self.preds and key not in B.LIST_RELATIONS \
                        and key not in CONTROL_RELATIONS and key != ("type", 2) \
                        and key not in self.global_keys and key not in _META_CALLS:
                    tmpls = [self.term(a, scope) for a in args]
                    argexprs = [expr(t) for t in tmpls]
                    counter[0] += 1
                    c = counter[0]
                    tab = f"t{c}"
                    lines.append(f"{ind}{tab} = ctx.facts.get({key!r})")
                    lines.append(f"{ind}if {tab} is not None:")
                    ind += "    "
                    if not argexprs:
                        lines.append(f"{ind}for _ in {tab}.rows:")
                        ind += "    "
                        continue
                    qs = [f"q{c}_{i}" for i in range(len(argexprs))]
                    for q, e_ in zip(qs, argexprs):
                        lines.append(f"{ind}{q} = {e_}")
                    q0 = qs[0]
                    lines.append(f"{ind}while type({q0}) is Var:")
                    lines.append(f"{ind}    r = {q0}.ref")
                    lines.append(f"{ind}    if r is None: break")
                    lines.append(f"{ind}    {q0} = r")
                    lines.append(f"{ind}if type({q0}) is not Var and (type({q0}) is not Struct "
                                 f"or is_ground({q0})):")
                    lines.append(f"{ind}    ix{c} = {tab}._index.get(0)")
                    lines.append(f"{ind}    if ix{c} is None: ix{c} = {tab}.index(0)")
                    lines.append(f"{ind}    rows{c} = ix{c}.get({q0}, ())")
                    lines.append(f"{ind}    skip{c} = True")
                    lines.append(f"{ind}else:")
                    lines.append(f"{ind}    rows{c} = {tab}.candidates(({', '.join(qs)},))")
                    lines.append(f"{ind}    skip{c} = False")
                    lines.append(f"{ind}for row in rows{c}:")
                    lines.append(f"{ind}    m{c} = len(trail)")
                    conds = [f"(type(row[0]) is type({q0}) if skip{c} else "
                             f"unify({q0}, row[0], trail))"]
                    conds += [f"({q} is row[{i}] or unify({q}, row[{i}], trail))"
                              for i, q in enumerate(qs) if i]
                    lines.append(f"{ind}    if {' and '.join(conds)}:")
                    inner_ind = ind + "        "
                    # the goals after this one go inside; undo after them
                    undo_line = (ind + "    ", f"undo(trail, m{c})")
                    pending_undos.append(undo_line)
                    ind = inner_ind
                    continue
            # any other goal: its compiled closure, on the same frame
            goal = self.goal(g, scope)  # its slots may stay unset: later uses go via _fresh
            lines.append(f"{ind}for _ in {name(goal, 'g')}(frame, ctx):")
            ind += "    "
        lines.append(f"{ind}yield")
        for undo_ind, text in reversed(pending_undos):
            lines.append(undo_ind + text)
        lines.append("    break")
        lines.append("if len(trail) > mark: undo(trail, mark)")
        body = [line.replace("{NVARS}", str(max(scope.size, 1))) for line in lines]
        src = "def run(args, ctx):\n    trail = ctx.trail\n" + "\n".join("    " + x for x in body)
        exec(src, env)  # noqa: S102 - generated from compiled templates only
        run = env["run"]
        run.code = (body, env)
        return run  # type: ignore[no-any-return]

    def _compile_fun_rule(self, fr: A.FunRule) -> FunRuleC:
        scope = Scope()
        head = tuple(self.term(a, scope) for a in _head_args(fr.head))
        guard = self.goal(fr.guard, scope) if fr.guard is not None else None
        result = self.term(fr.result, scope)
        rule = FunRuleC(scope.size, head, guard, result, fr.span)
        if not self.generated:
            rule.match = closure_matcher(head)
        return rule

    # -- terms
    def is_function(self, name: str, arity: int) -> bool:
        key = (name, arity)
        return (key in self.fun_names or key in B.BUILTIN_FUNCTIONS or key in Q.TERM_FUNCTIONS
                or key in Q.CONTEXT_FUNCTIONS)

    def call_function(self, name: str, args: tuple[Term, ...], ctx: Context,
                      span: Span | None) -> Term:
        """The value of function ``name`` on ready-made arguments; a name that is not a
        function gives the term ``name(args)``."""
        key = (name, len(args))
        if key in self.fun_names:
            return self.funs[key].call(args, ctx, span)
        if key in B.BUILTIN_FUNCTIONS:
            vals = [B.num(a, f"an argument of `{name}`", span) for a in args]
            return B.BUILTIN_FUNCTIONS[key](*vals)
        if key in Q.TERM_FUNCTIONS:
            return Q.TERM_FUNCTIONS[key](*[resolve(a) for a in args])
        if key in Q.CONTEXT_FUNCTIONS:
            return Q.context_function(self, key, args, ctx, span)
        return Struct(name, args) if args else Atom(name)

    def term(self, e: A.Expr, scope: Scope) -> Any:
        """A template for expression ``e`` (ground parts built now)."""
        if isinstance(e, A.Var):
            return scope.slot(e.name)
        if isinstance(e, A.Atom):
            return Atom(e.name)
        if isinstance(e, A.Num):
            return e.value
        if isinstance(e, A.Str):
            return e.value
        if isinstance(e, A.Handle):
            text = f"{e.name}@{e.host}"
            return Atom(f"{e.thread}:{text}" if e.thread else text)
        if isinstance(e, A.Call):
            if self.is_function(e.name, len(e.args)):
                return SEval(self.evaluator(e, scope), e.span)
            return _struct(e.name, [self.term(a, scope) for a in e.args])
        if isinstance(e, A.ListExpr):
            items = [self.term(item, scope) for item in e.items]  # slots in reading order
            tail = self.term(e.tail, scope) if e.tail is not None else NIL
            for item in reversed(items):
                tail = _struct(CONS, [item, tail])
            return tail
        if isinstance(e, A.TupleExpr):
            return _struct(TUPLE, [self.term(a, scope) for a in e.items])
        if isinstance(e, (A.BinOp, A.Neg, A.GlobalRef, A.Comprehension, A.SetExpr,
                          A.SetComprehension, A.UnOp, A.Apply)):
            return SEval(self.evaluator(e, scope), e.span)
        raise EvalError(f"`{type(e).__name__}` cannot be used as a term", getattr(e, "span", None))

    def evaluator(self, e: A.Expr, scope: Scope) -> Callable[[list[Any], Context], Term]:
        """A closure computing the value of ``e`` (arithmetic and function calls evaluated)."""
        span = e.span
        if isinstance(e, A.BinOp):
            left = self._operand(e.left, scope)
            right = self._operand(e.right, scope)
            op = e.op
            arith = B.arith
            if op == "+":
                def plus(frame: list[Any], ctx: Context) -> Term:
                    x = left(frame, ctx)
                    y = right(frame, ctx)
                    if type(x) is int and type(y) is int:
                        return x + y
                    return arith("+", x, y, span)
                return plus
            return lambda frame, ctx: arith(op, left(frame, ctx), right(frame, ctx), span)
        if isinstance(e, A.Neg):
            inner = self._operand(e.operand, scope)
            return lambda frame, ctx: -B.num(inner(frame, ctx), "the operand of `-`", span)
        if isinstance(e, A.GlobalRef):
            name = e.name

            def global_value(frame: list[Any], ctx: Context) -> Term:
                try:
                    return ctx.globals[name]
                except KeyError:
                    raise EvalError(f"`${name}` is not a declared global", span) from None
            return global_value
        if isinstance(e, A.Comprehension):
            tmpl = self.term(e.template, scope)
            cond = self.goal(e.cond, scope)

            def collect(frame: list[Any], ctx: Context) -> Term:
                out = [resolve(build(tmpl, frame, ctx)) for _ in cond(frame, ctx)]
                return make_list(out)
            return collect
        if isinstance(e, (A.SetExpr, A.SetComprehension, A.UnOp, A.Apply)):
            return self._qulog_value(e, scope)
        if isinstance(e, A.Call):
            key = (e.name, len(e.args))
            args = [self.term(a, scope) for a in e.args]
            if key not in self.fun_names and (key in Q.TERM_FUNCTIONS
                                              or key in Q.CONTEXT_FUNCTIONS):
                fname = e.name
                return lambda frame, ctx: self._checked_call(
                    fname, tuple(build(a, frame, ctx) for a in args), ctx, span)
            if key in self.fun_names:
                fun = self.funs[key]
                return lambda frame, ctx: fun.call(tuple(build(a, frame, ctx) for a in args),
                                                   ctx, span)
            if key in B.BUILTIN_FUNCTIONS:
                fn = B.BUILTIN_FUNCTIONS[key]
                name = e.name

                def builtin(frame: list[Any], ctx: Context) -> Term:
                    vals = [B.num(build(a, frame, ctx), f"an argument of `{name}`", span)
                            for a in args]
                    try:
                        return fn(*vals)
                    except EvalError as err:
                        raise EvalError(err.message, span) from None
                return builtin
        tmpl = self.term(e, scope)
        return lambda frame, ctx: build(tmpl, frame, ctx)

    def _checked_call(self, name: str, args: tuple[Term, ...], ctx: Context,
                      span: Span | None) -> Term:
        try:
            return self.call_function(name, args, ctx, span)
        except EvalError as err:
            raise EvalError(err.message, err.span or span) from None
        except (ValueError, TypeError, OverflowError, ZeroDivisionError) as err:
            raise EvalError(f"`{name}` cannot be evaluated here: {err}", span) from None

    def _qulog_value(self, e: A.Expr, scope: Scope) -> Callable[[list[Any], Context], Term]:
        span = e.span
        if isinstance(e, A.SetExpr):
            items = [self.term(a, scope) for a in e.items]
            return lambda frame, ctx: Q.make_set([build(a, frame, ctx) for a in items], span)
        if isinstance(e, A.SetComprehension):
            tmpl = self.term(e.template, scope)
            cond = self.goal(e.cond, scope)
            return lambda frame, ctx: Q.make_set(
                [resolve(build(tmpl, frame, ctx)) for _ in cond(frame, ctx)], span)
        if isinstance(e, A.UnOp):
            inner = self.term(e.operand, scope)
            op = e.op
            return lambda frame, ctx: Q.unop(op, build(inner, frame, ctx), span)
        assert isinstance(e, A.Apply)
        fn = self.term(e.fn, scope)
        args = [self.term(a, scope) for a in e.args]
        return lambda frame, ctx: Q.apply_fun(
            self, build(fn, frame, ctx), [build(a, frame, ctx) for a in args], ctx, span)

    def _operand(self, e: A.Expr, scope: Scope) -> Callable[[list[Any], Context], Term]:
        if isinstance(e, A.Num):
            value = e.value
            return lambda frame, ctx: value
        if isinstance(e, A.Var) and e.name != "_":
            slot = scope.slot(e.name)
            i = slot.i

            def var_value(frame: list[Any], ctx: Context) -> Term:
                v = frame[i]
                if v is None:
                    v = frame[i] = Var(slot.name)
                return deref(v)
            return var_value
        return self.evaluator(e, scope)

    # -- goals
    def goal(self, c: A.Cond, scope: Scope) -> Goal:
        if isinstance(c, A.Conj):
            goals = [self.goal(x, scope) for x in c.items]
            return _seq(goals[0], goals[1]) if len(goals) == 2 else _conj(goals)
        if isinstance(c, A.Not):
            return _negate(self.goal(c.cond, scope))
        if isinstance(c, A.NotExists):
            return _negate(self.goal(c.cond, scope))
        if isinstance(c, A.Exists):
            return self.goal(c.cond, scope)
        if isinstance(c, A.PatternMatch):
            return Q.pattern_goal(self, c, scope)
        if isinstance(c, A.Apply):
            fn = self.term(c.fn, scope)
            extra = [self.term(a, scope) for a in c.args]
            span = c.span

            def through(frame: list[Any], ctx: Context) -> Iterable[None]:
                name, args = Q._callable(build(fn, frame, ctx),
                                         [build(a, frame, ctx) for a in extra], span)
                return self.call_term(name, args, ctx, span)
            return through
        if isinstance(c, A.QueryAt):
            return Q.query_at_goal(self, c, scope)
        if isinstance(c, A.Once):
            return _once(self.goal(c.cond, scope))
        if isinstance(c, A.Forall):
            cond = self.goal(c.cond, scope)
            then = self.goal(c.then, scope)
            return _negate(_seq(cond, _negate(then)))
        if isinstance(c, A.Compare):
            return self._compare(c, scope)
        if isinstance(c, A.Atom):
            if c.name == "true":
                return lambda frame, ctx: _ONE
            if c.name == "false":
                return lambda frame, ctx: _NONE
            return self._call(c.name, [], c.span, scope)
        if isinstance(c, A.Call):
            return self._call(c.name, list(c.args), c.span, scope)
        if isinstance(c, A.Var):
            return self._meta_call(scope.slot(c.name), c.span)
        raise EvalError(f"`{type(c).__name__}` is not a condition", getattr(c, "span", None))

    def _compare(self, c: A.Compare, scope: Scope) -> Goal:
        op, span = c.op, c.span
        if op in ("@<", "@=<", "@>", "@>="):
            lt_, rt_ = self.term(c.left, scope), self.term(c.right, scope)
            return lambda frame, ctx: (_ONE if B.order_compare(
                op, build(lt_, frame, ctx), build(rt_, frame, ctx)) else _NONE)
        if op == "=@":
            la, ra = self.term(c.left, scope), self.term(c.right, scope)

            def one_sided(frame: list[Any], ctx: Context) -> Iterator[None]:
                mark = len(ctx.trail)
                if Q.one_sided(build(la, frame, ctx), build(ra, frame, ctx), ctx.trail):
                    yield
                undo(ctx.trail, mark)
            return one_sided
        if op in ("=", "\\=", "==", "\\==", "in"):
            left = self.term(c.left, scope)
            right = self.term(c.right, scope)
            if op == "=":
                def eq(frame: list[Any], ctx: Context) -> Iterator[None]:
                    trail = ctx.trail
                    mark = len(trail)
                    if unify(build(left, frame, ctx), build(right, frame, ctx), trail):
                        yield
                    undo(trail, mark)
                return eq
            if op == "\\=":
                def neq(frame: list[Any], ctx: Context) -> Iterable[None]:
                    trail = ctx.trail
                    mark = len(trail)
                    ok = unify(build(left, frame, ctx), build(right, frame, ctx), trail)
                    undo(trail, mark)
                    return _NONE if ok else _ONE
                return neq
            if op == "in":
                return lambda frame, ctx: Q.rel_in(
                    (build(left, frame, ctx), build(right, frame, ctx)), ctx.trail, span)
            same = op == "=="
            return lambda frame, ctx: (
                _ONE if B.identical(build(left, frame, ctx), build(right, frame, ctx)) == same
                else _NONE)
        lv = self._operand(c.left, scope)
        rv = self._operand(c.right, scope)
        cmp = B.compare_values
        if op == "<":
            def lt(frame: list[Any], ctx: Context) -> Iterable[None]:
                x = lv(frame, ctx)
                y = rv(frame, ctx)
                tx, ty = type(x), type(y)
                if (tx is int or tx is float) and (ty is int or ty is float):
                    return _ONE if x < y else _NONE  # type: ignore[operator]
                return _ONE if cmp("<", x, y, span) else _NONE
            return lt
        return lambda frame, ctx: _ONE if cmp(op, lv(frame, ctx), rv(frame, ctx), span) else _NONE

    def _call(self, name: str, args: list[A.Expr], span: Span, scope: Scope) -> Goal:
        key = (name, len(args))
        if key in (("not", 1), ("once", 1)):
            inner = self.goal(args[0], scope)  # type: ignore[arg-type]
            return _negate(inner) if name == "not" else _once(inner)
        tmpls = [self.term(a, scope) for a in args]
        if key in self.global_keys and key not in self.preds:
            gname = name
            g0 = tmpls[0]

            def global_fact(frame: list[Any], ctx: Context) -> Iterator[None]:
                value = ctx.globals.get(gname)
                if value is None:
                    return
                mark = len(ctx.trail)
                if unify(build(g0, frame, ctx), value, ctx.trail):
                    yield
                undo(ctx.trail, mark)
            return global_fact
        if key in _META_CALLS:
            return lambda frame, ctx: self._meta_apply([build(t, frame, ctx) for t in tmpls],
                                                        ctx, span)
        if key == ("type", 2):
            types = self.types
            return lambda frame, ctx: B.rel_type(
                types, (build(tmpls[0], frame, ctx), build(tmpls[1], frame, ctx)), ctx.trail, span)
        pred = self.preds.get(key)
        if pred is not None:
            if len(tmpls) == 2:
                t0, t1 = tmpls
                return lambda frame, ctx: pred.solve(
                    (build(t0, frame, ctx), build(t1, frame, ctx)), ctx)
            return lambda frame, ctx: pred.solve(tuple([build(t, frame, ctx) for t in tmpls]), ctx)
        rel = B.LIST_RELATIONS.get(key)
        if rel is not None:
            return lambda frame, ctx: rel(tuple([build(t, frame, ctx) for t in tmpls]),
                                          ctx.trail, span)
        # a dynamic relation: percepts, beliefs, facts given at run time
        if len(tmpls) == 2:
            f0, f1 = tmpls

            def facts2(frame: list[Any], ctx: Context) -> Iterable[None]:
                table = ctx.facts.get(key)
                if table is None:
                    return _NONE
                return table._solve2(build(f0, frame, ctx), build(f1, frame, ctx), ctx.trail)
            return facts2

        def facts(frame: list[Any], ctx: Context) -> Iterable[None]:
            table = ctx.facts.get(key)
            if table is None:
                return _NONE
            return table.solve(tuple([build(t, frame, ctx) for t in tmpls]), ctx.trail)
        return facts

    def _meta_call(self, slot: Slot, span: Span) -> Goal:
        """A variable used as a condition: call the term it is bound to."""
        def meta(frame: list[Any], ctx: Context) -> Iterable[None]:
            t = deref(build(slot, frame, ctx))
            if type(t) is Var:
                raise EvalError(f"`{slot.name}` is unbound where a condition is needed", span)
            args: tuple[Term, ...] = ()
            if type(t) is Atom:
                name = t.name
            elif type(t) is Struct:
                name, args = t.name, t.args
            else:
                raise EvalError(f"`{term_text(t)}` is not a condition", span)
            return self.call_term(name, tuple(args), ctx, span)
        return meta

    def _meta_apply(self, terms: list[Term], ctx: Context, span: Span | None) -> Iterable[None]:
        """``call(C)`` / ``call(R, A1, ...)``: call the relation C (extended by A1, ...)."""
        name, args = Q._callable(terms[0], terms[1:], span)
        return self.call_term(name, args, ctx, span)

    def call_term(self, name: str, args: tuple[Term, ...], ctx: Context,
                  span: Span | None = None) -> Iterable[None]:
        """Call relation ``name`` on ready-made argument terms."""
        key = (name, len(args))
        if key in self.global_keys and key not in self.preds:
            value = ctx.globals.get(name)
            return _NONE if value is None else B._unify_once(args[0], value, ctx.trail)
        if key in _META_CALLS:
            return self._meta_apply(list(args), ctx, span)
        if key == ("true", 0):
            return _ONE
        if key == ("false", 0):
            return _NONE
        if key == ("type", 2):
            return B.rel_type(self.types, args, ctx.trail, span)
        pred = self.preds.get(key)
        if pred is not None:
            return pred.solve(args, ctx)
        rel = B.LIST_RELATIONS.get(key)
        if rel is not None:
            return rel(args, ctx.trail, span)
        table = ctx.facts.get(key)
        return table.solve(args, ctx.trail) if table is not None else _NONE

    def knows(self, key: Key) -> bool:
        """Is ``key`` a relation this program defines, declares or has built in?"""
        return (key in self.preds or key in self.declared or key in B.LIST_RELATIONS
                or key in self.global_keys or key in _META_CALLS
                or key in (("type", 2), ("true", 0), ("false", 0), ("not", 1), ("once", 1)))


_META_CALLS = {("call", n) for n in range(1, 4)}


def _fresh(frame: list[Any], i: int, name: str) -> Var:
    v = frame[i]
    if v is None:
        v = frame[i] = Var(name)
    return v  # type: ignore[no-any-return]


def _struct(name: str, args: list[Any]) -> Any:
    if all(type(a) not in (Slot, SFun, SEval) for a in args):
        return Struct(name, tuple(args))
    return SFun(name, tuple(args))


def _head_key(h: A.Call | A.Atom) -> Key:
    return (h.name, len(h.args)) if isinstance(h, A.Call) else (h.name, 0)


def _head_args(h: A.Call | A.Atom) -> tuple[A.Expr, ...]:
    return h.args if isinstance(h, A.Call) else ()


def _conj(goals: list[Goal]) -> Goal:
    """A conjunction of three or more goals as one generator: backtracking through the
    goals with a list of iterators rather than one nested generator per goal."""
    n = len(goals)
    last = n - 1

    def conj(frame: list[Any], ctx: Context) -> Iterator[None]:
        its: list[Any] = [None] * n
        its[0] = iter(goals[0](frame, ctx))
        i = 0
        while i >= 0:
            try:
                next(its[i])
            except StopIteration:
                i -= 1
                continue
            if i == last:
                yield
            else:
                i += 1
                its[i] = iter(goals[i](frame, ctx))
    return conj


def _seq(g1: Goal, g2: Goal) -> Goal:
    def seq(frame: list[Any], ctx: Context) -> Iterator[None]:
        for _ in g1(frame, ctx):
            yield from g2(frame, ctx)
    return seq


def _negate(g: Goal) -> Goal:
    def neg(frame: list[Any], ctx: Context) -> Iterable[None]:
        trail = ctx.trail
        mark = len(trail)
        saved = ctx.depth
        for _ in g(frame, ctx):
            undo(trail, mark)
            ctx.depth = saved
            return _NONE
        return _ONE
    return neg


def _once(g: Goal) -> Goal:
    def once(frame: list[Any], ctx: Context) -> Iterator[None]:
        trail = ctx.trail
        mark = len(trail)
        saved = ctx.depth
        found = False
        for _ in g(frame, ctx):
            found = True
            break
        ctx.depth = saved
        if found:
            yield
        undo(trail, mark)
    return once
