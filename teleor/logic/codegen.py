"""The code generator: relations as generated Python source, on top of the closures.

* :func:`args_matcher`: one function unifying all head arguments with a call's arguments,
  as straight-line code.
* :func:`generate_clause`: one generator per clause: its head match, then its body goals
  (the goal representation of :mod:`teleor.logic.goals`) as nested loops, calls of
  relations and fact tables and ``not`` of them inline, any other goal through its closure,
  body terms that repeat a head subterm reusing the matched term.
* :func:`generate_pred`: a whole relation as one generator, its clauses inline, chosen by
  the first-argument index.

Source is written through an :class:`Emitter` (blocks, not indentation by hand).  A
generation failure is never silent: a :class:`CodegenError` carries the reason; the
database keeps the closures (the reference semantics) for that relation and records the
reason in ``Database.codegen_fallbacks`` (a deterministic entry that cannot be generated:
in ``Database.det_fallbacks``, the relation's generator running every call).
"""

from __future__ import annotations

from contextlib import contextmanager
from typing import TYPE_CHECKING, Any, Callable, Iterator

from teleor.logic.builtins import EvalError
from teleor.logic.context import MAX_DEPTH, NONE, ONE, Context
from teleor.logic.goals import CallKind, GCall, GNot, GoalIR
from teleor.logic.templates import (ArgsFn, SEval, SFun, Slot, build, closure_matcher, fresh_var,
                                    tkey)
from teleor.logic.terms import NIL, Atom, Struct, Term, Var, index_key, is_ground, occurs, undo, \
    unify

if TYPE_CHECKING:
    from teleor.logic.context import Goal
    from teleor.logic.relations import Clause, Pred

Closures = Callable[[GoalIR], "Goal"]
"""The closure back end (``Database.run_ir``): how a goal not written inline runs."""


class CodegenError(Exception):
    """Generated source that could not be compiled (or templates too deep to generate)."""

    def __init__(self, reason: str, source: str = "") -> None:
        super().__init__(reason)
        self.reason = reason
        self.source = source


class Emitter:
    """Python source built line by line: ``block`` opens an indented block for a ``with``;
    ``open`` opens one that stays open (nested goals) until ``close_to`` closes it, writing
    the block's trailer lines (``undo`` after a loop) at the right depth."""

    def __init__(self, env: dict[str, Any] | None = None) -> None:
        self.env: dict[str, Any] = env if env is not None else {}
        self.lines: list[str] = []
        self.depth = 0
        self._open: list[tuple[int, list[str], list[str]]] = []
        self._n = 0
        # a clause's slots as Python locals (`s3`) instead of the frame list (`frame[3]`):
        # for a clause no closure reads (see :func:`_plain`)
        self.local_slots = False
        # where argument i of the call is: the arguments tuple (`args[0]`), or (a
        # deterministic entry) one local per argument (`g0`), set again by its own last call
        self.argfmt = "args[{}]"

    def slot(self, i: int) -> str:
        """The expression holding slot ``i`` of the clause being written."""
        return f"s{i}" if self.local_slots else f"frame[{i}]"

    def line(self, text: str) -> None:
        self.lines.append("    " * self.depth + text)

    @contextmanager
    def block(self, header: str) -> Iterator[None]:
        self.line(header)
        self.depth += 1
        try:
            yield
        finally:
            self.depth -= 1

    def open(self, header: str, trailer: list[str] | None = None,
             after: list[str] | None = None) -> None:
        """Open a block; ``trailer`` ends its body, ``after`` follows it (when closed)."""
        self.line(header)
        self.depth += 1
        self._open.append((self.depth, trailer or [], after or []))

    def close_to(self, depth: int) -> None:
        while self._open and self._open[-1][0] > depth:
            d, trailer, after = self._open.pop()
            self.depth = d
            for text in trailer:
                self.line(text)
            self.depth = d - 1
            for text in after:
                self.line(text)
        self.depth = depth

    def mark_prologue(self) -> None:
        """Where :meth:`hoist` puts its lines (at the depth of this point)."""
        self._prologue = (len(self.lines), self.depth)
        self._hoisted: dict[str, str] = {}

    def hoist(self, expr: str, prefix: str) -> str:
        """A local computed once at the prologue (the same expression: the same local)."""
        name = self._hoisted.get(expr)
        if name is None:
            name = self._hoisted[expr] = self.fresh(prefix)
            at, depth = self._prologue
            self.lines.insert(at, "    " * depth + f"{name} = {expr}")
            self._prologue = (at + 1, depth)
        return name

    def index(self, tab: str, i: int) -> str:
        """A local for argument ``i``'s index of the fact table in local ``tab`` (hoisted):
        None until the code that uses it asks the table (``if ix is None: ix =
        tab.index(i)``)."""
        return self.hoist(f"{tab}._index.get({i}) if {tab} is not None else None", "ix")

    def fresh(self, prefix: str) -> str:
        self._n += 1
        return f"{prefix}{self._n}"

    def const(self, value: Any, prefix: str = "k") -> str:
        name = self.fresh(prefix)
        self.env[name] = value
        return name

    def source(self) -> str:
        return "\n".join(self.lines) + "\n"

    def define(self, name: str, what: str) -> Any:
        """Compile the source and return the function ``name`` it defines."""
        src = self.source()
        try:
            code = compile(src, f"<teleor generated: {what}>", "exec")
        except (SyntaxError, RecursionError, MemoryError) as err:
            raise CodegenError(f"generated code for {what} does not compile: "
                               f"{type(err).__name__}: {err}", src) from None
        exec(code, self.env)  # noqa: S102 - generated from compiled templates only
        return self.env[name]


def _base_env() -> dict[str, Any]:
    return {"Var": Var, "Struct": Struct, "new": object.__new__, "NIL": NIL, "unify": unify, "build": build,
            "occurs": occurs, "undo": undo, "fresh_var": fresh_var, "is_ground": is_ground,
            "index_key": index_key,
            "MAX_DEPTH": MAX_DEPTH, "EvalError": EvalError,
            "VS": (Var, Struct), "ONE": ONE, "NONE": NONE}


# ---------------------------------------------------------------- heads
def emit_head_match(em: Emitter, templates: tuple[Any, ...], fail: str, seen: set[int],
                    shared: dict[Any, str] | None = None, first: str | None = None,
                    new_frame: bool = False, first_tail: str | None = None) -> None:
    """Straight-line code unifying head templates with ``args[i]``; ``fail`` is the
    statement run on a mismatch.  Fills ``seen`` with the slots it sets and, if given,
    ``shared`` with the local variable holding each compound subterm's value.  ``first``:
    a local already holding ``args[0]`` dereferenced (the index's choice read it);
    ``new_frame``: the frame was just allocated (every slot not yet set is ``None``);
    ``first_tail``: a local holding the tail of ``args[0]`` dereferenced, a compound named
    ``.`` (the index's choice read it: the clause is chosen only then)."""
    # the expressions whose value the index's choice already read: the local holding it
    arg0 = em.argfmt.format(0)
    known_src = {arg0: first} if first is not None else {}

    def assign(parent: str, kids: list[tuple[int, Any]]) -> None:
        for j, (cname, ckids) in kids:
            em.line(f"{cname} = {parent}.args[{j}]")
            assign(cname, ckids)

    def emit(t: Any, src: str) -> tuple[str, list[tuple[int, Any]]] | None:
        """Code matching template ``t`` against ``src``; for a compound, the local holding
        its value and those of its compound subterms (``(name, [(j, child), ...])``)."""
        tt = type(t)
        if tt is Slot:
            if t.i not in seen:
                seen.add(t.i)
                em.line(f"{em.slot(t.i)} = {src}")
            else:
                em.line(f"if not unify({em.slot(t.i)}, {src}, trail): {fail}")
            return None
        if tt is SEval:
            em.line(f"if not unify({em.const(t.fn)}(frame, ctx), {src}, trail): {fail}")
            return None
        if tt is Struct:
            em.line(f"if not unify({em.const(t)}, {src}, trail): {fail}")
            return None
        x = em.fresh("x")
        # the first argument as the index saw it: bound, it has this compound's name and
        # arity (the index chose this clause by them)
        known = src in known_src
        is_tail = known and src != arg0
        if known:
            em.line(f"{x} = {known_src[src]}")
        else:
            em.line(f"{x} = {src}")
            em.line(f"while type({x}) is Var and {x}.ref is not None: {x} = {x}.ref")
        k = em.const(t)
        if tt is SFun:
            before = set(seen)
            a = em.fresh("a")
            children: list[tuple[int, Any]] = []
            if is_tail:
                test = f"if len({x}.args) == 2:"
            elif known and first_tail is not None:
                test = "if True:"       # the choice saw a list (compiled away)
            elif known:
                test = f"if type({x}) is Struct:"
            else:
                test = (f"if type({x}) is Struct and {x}.name == {t.name!r} "
                        f"and len({x}.args) == {len(t.args)}:")
            with em.block(test):
                em.line(f"{a} = {x}.args")
                if known and not is_tail and first_tail is not None and len(t.args) == 2:
                    tail_t = t.args[1]
                    if type(tail_t) is SFun and tail_t.name == "." and len(tail_t.args) == 2:
                        known_src[f"{a}[1]"] = first_tail
                for j, sub in enumerate(t.args):
                    child = emit(sub, f"{a}[{j}]")
                    if child is not None:
                        children.append((j, child))
            with em.block(f"elif type({x}) is Var:"):
                b = em.fresh("b")
                # made in place: object.__new__ and its slots, not the class's __init__
                # (a third less time in CPython 3.11)
                items, reads = _build_expr(em, t, before, new_frame, top=True)
                em.line(f"{b} = new(Struct); {b}.name = {t.name!r}; {b}.args = {items}; "
                        f"{b}._hash = None")
                # the occurs check: only the values of slots set before can hold the
                # variable (a slot met here first is a new variable, a constant is ground);
                # such a value may be a variable bound since (seed 2037 of the slow
                # generated-code suite: `occurs` looks through it)
                if reads is None:
                    em.line(f"if occurs({x}, {b}): {fail}")
                for i in reads or ():
                    v = em.slot(i)
                    em.line(f"if type({v}) in VS and occurs({x}, {v}): {fail}")
                em.line(f"{x}.ref = {b}")
                em.line(f"trail.append({x})")
                em.line(f"{x} = {b}")
                # the locals of the compound subterms hold their values on this path too
                # (the body may reuse them: `s(f(_, g(B))) <= t(g(B))` called with `s(L)`)
                assign(x, children)
            with em.block("else:"):
                em.line(fail)
            if shared is not None:
                shared.setdefault(tkey(t), x)
            return (x, children)
        with em.block(f"if type({x}) is Var:"):
            em.line(f"{x}.ref = {k}")
            em.line(f"trail.append({x})")
        if tt is Atom:
            em.line(f"elif {x} is not {k}: {fail}")
        else:
            tn = em.const(tt, "T")
            em.line(f"elif type({x}) is not {tn} or {x} != {k}: {fail}")
        return None

    for i, t in enumerate(templates):
        emit(t, em.argfmt.format(i))


def _build_expr(em: Emitter, t: Any, before: set[int],
                new_frame: bool = False, top: bool = False) -> tuple[str, list[int] | None]:
    """An expression building template ``t`` in place (as :func:`build` would), and the
    slots set before it that it reads (None: it evaluates a function, so any part of the
    value may be the caller's).  With ``new_frame`` (a slot not in ``before`` is unset),
    the new variables are made by lines written before the expression.  With ``top``
    (``t`` a compound), the expression is the tuple of its arguments."""
    reads: list[int] = []
    made: set[int] = set()
    evaluated = False

    def expr(t: Any) -> str:
        nonlocal evaluated
        tt = type(t)
        if tt is Slot:
            if t.i in before:
                if t.i not in reads:
                    reads.append(t.i)
                return em.slot(t.i)
            if new_frame:
                if t.i not in made:
                    made.add(t.i)
                    v = em.slot(t.i)
                    em.line(f"{v} = new(Var); {v}.ref = None; {v}.name = {t.name!r}"
                            if em.local_slots else f"{v} = Var({t.name!r})")
                return em.slot(t.i)
            return f"fresh_var(frame, {t.i}, {t.name!r})"
        if tt is SFun:
            inner = ", ".join(expr(x) for x in t.args)
            return f"Struct({t.name!r}, ({inner}{',' if len(t.args) == 1 else ''}))"
        if tt is SEval:
            evaluated = True
            return f"{em.const(t.fn, 'e')}(frame, ctx)"
        return em.const(t)
    if top:
        inner = ", ".join(expr(a) for a in t.args)
        text = f"({inner}{',' if len(t.args) == 1 else ''})"
    else:
        text = expr(t)
    return text, None if evaluated else reads


def args_matcher(templates: tuple[Any, ...]) -> ArgsFn:
    """One function unifying all head arguments with a call's arguments, generated as
    straight-line Python for this head.  A head too deep to generate (Python's recursion
    limit while generating or compiling) gets the closures, which do the same."""
    fn, _ = matcher_with_reason(templates)
    return fn


def matcher_with_reason(templates: tuple[Any, ...]) -> tuple[ArgsFn, str | None]:
    """:func:`args_matcher`, and why the closures were used instead (None: generated)."""
    em = Emitter(_base_env())
    try:
        with em.block("def match(args, frame, trail, ctx):"):
            emit_head_match(em, templates, "return False", set())
            em.line("return True")
        return em.define("match", "a clause head"), None
    except RecursionError:
        return closure_matcher(templates), "a head too deep to generate"
    except CodegenError as err:
        return closure_matcher(templates), err.reason


# ---------------------------------------------------------------- clauses
def _inline(g: GoalIR) -> GCall | None:
    """The call a body goal makes, if the generator writes it inline."""
    if isinstance(g, GCall) and g.kind in (CallKind.PRED, CallKind.FACTS):
        return g
    return None


def tail_call(pred: "Pred", clause: "Clause") -> bool:
    """Does the clause end in a call of its own relation that can run as a loop?  The
    goals before it must leave no choice point the generator cannot see (fact tables, whose
    rows it counts, negations, ``true``): then, when the clause is the last candidate, the
    call is the last thing this level does, and the relation's loop takes it in place."""
    goals = clause.goals
    if not goals:
        return False
    last = goals[-1]
    if not (isinstance(last, GCall) and last.kind is CallKind.PRED and last.pred is pred):
        return False
    return all(isinstance(g, GNot) or (isinstance(g, GCall) and g.kind is CallKind.FACTS)
               for g in goals[:-1])


def emit_clause(em: Emitter, clause: "Clause", closure: Closures,
                tail: str | None = None, first: str | None = None,
                det: "Det | None" = None, first_tail: str | None = None) -> None:
    """A clause's head match and body goals, at the emitter's depth: each answer is a
    ``yield`` with its bindings on the trail, undone when the clause is done; a goal the
    generator does not write inline runs through ``closure(goal)``.  With ``tail`` (the
    name of the relation's key constant; see :func:`tail_call`), the last call of the
    clause sets ``tail`` to its arguments and leaves the clause instead, when nothing is
    left to try at this level.

    ``det`` (see :func:`generate_det`): the clause of a deterministic entry, whose every
    goal gives at most one answer: the answer is ``return True`` (its bindings left on
    the trail for the caller), a goal that could give more gives up (``return None``), a
    call of the relation itself as the last goal continues the entry's loop.  Calls of
    relations in ``det.relations`` try their deterministic entry first, in either mode."""
    assert clause.goals is not None
    detset = det.relations if det is not None else frozenset()
    det_mode = det is not None and det.pred is not None
    own_tail = det is not None and det.pred is not None and bool(clause.goals) and \
        _is_self_call(clause.goals[-1], det.pred)
    counters: list[tuple[str, str]] = []     # (rows seen, rows in all) of the fact loops
    bound: set[int] = set()
    shared: dict[Any, str] = {}
    base = em.depth
    em.local_slots = _plain(clause)
    if not em.local_slots:
        em.line(f"frame = [None] * {max(clause.nvars, 1)}")
    if not det_mode:
        em.line("mark = len(trail)")
        em.open("while True:")
    elif not _quiet(clause, det.pred):   # type: ignore[union-attr,arg-type]
        em.line("ctx.depth = depth")
    # a failed head or goal leaves the clause's `while` (in a deterministic entry, whose
    # one clause is not wrapped, the entry's loop: the entry fails)
    emit_head_match(em, clause.head, "break", bound, shared, first, new_frame=True,
                    first_tail=first_tail)

    def expr(t: Any) -> str:
        tt = type(t)
        if tt is Slot:
            if t.i in bound:
                return em.slot(t.i)
            bound.add(t.i)
            if em.local_slots:
                return f"(s{t.i} := Var({t.name!r}))"
            return f"fresh_var(frame, {t.i}, {t.name!r})"
        if tt is SFun:
            same = shared.get(tkey(t))
            if same is not None:
                return same
            inner = ", ".join(expr(a) for a in t.args)
            return f"Struct({t.name!r}, ({inner}{',' if len(t.args) == 1 else ''}))"
        if tt is SEval:
            # evaluation reads slots; any slot it mentions gets created by build()
            return f"{em.const(t.fn, 'e')}(frame, ctx)"
        return em.const(t)

    def tuple_text(items: list[str]) -> str:
        return "(" + ", ".join(items) + ("," if len(items) == 1 else "") + ")"

    uses = _slot_uses(clause)
    for gi, g in enumerate(clause.goals):
        neg = _inline(g.inner) if isinstance(g, GNot) else None
        if neg is not None:
            # `not p(...)` of a relation or fact table: inline, no closures
            # (the positions of its arguments that are new variables met only there, when
            # the clause's slots are known: its locals)
            free = {i for i, t in enumerate(neg.args)
                    if em.local_slots and type(t) is Slot and t.i not in bound
                    and sum(type(u) is Slot and u.i == t.i for u in neg.args) == 1}
            if neg.kind is not CallKind.PRED and len(free) == len(neg.args) - 1 and neg.args \
                    and all(uses[neg.args[i].i] == 1 for i in free):
                # one argument can rule rows out, the others are new variables no other
                # goal reads (not made unless the table's `exists` needs them): its index
                # answers when it is a constant (a row unifies with it when it is equal and
                # of the same type), the table's `exists` otherwise
                nt = em.hoist(f"ctx.facts.get({neg.key!r})", "t")
                j = next(i for i in range(len(neg.args)) if i not in free)
                q, hit, ix = em.fresh("q"), em.fresh("hit"), em.index(nt, j)
                em.line(f"{q} = {expr(neg.args[j])}")
                with em.block(f"while type({q}) is Var:"):
                    em.line(f"r = {q}.ref")
                    em.line("if r is None: break")
                    em.line(f"{q} = r")
                full = tuple_text([q if i == j else f"Var({t.name!r})"
                                   for i, t in enumerate(neg.args)])
                em.line(f"if {nt} is None: {hit} = False")
                em.line(f"elif type({q}) is Var or type({q}) is Struct: "
                        f"{hit} = {nt}.exists({full}, trail)")
                with em.block("else:"):
                    em.line(f"if {ix} is None: {ix} = {nt}.index({j})")
                    em.line(f"{hit} = False")
                    with em.block(f"for row in {ix}.get({q}, ()):"):
                        with em.block(f"if type(row[{j}]) is type({q}):"):
                            em.line(f"{hit} = True")
                            em.line("break")
                em.open(f"if not {hit}:")
                continue
            argtext = tuple_text([expr(t) for t in neg.args])
            found, nm, nd = em.fresh("found"), em.fresh("nm"), em.fresh("nd")
            if neg.kind is not CallKind.PRED:
                # the arguments are built whether or not the table exists: a slot they
                # mention first is created here, and later goals read it
                na = em.fresh("na")
                em.line(f"{na} = {argtext}")
                nt = em.hoist(f"ctx.facts.get({neg.key!r})", "t")
                # a fact table answers `not` without a generator (its trail restored)
                em.open(f"if {nt} is None or not {nt}.exists({na}, trail):")
                continue
            pn, na = em.const(neg.pred, 'P'), em.fresh("na")
            em.line(f"{na} = {argtext}")
            em.line(f"{nm} = len(trail)")
            em.line(f"{nd} = ctx.depth")
            outer = em.depth
            if id(neg.pred) in detset:
                # the deterministic entry answers when it can; the search only if not
                dn = em.fresh("d")
                em.line(f"{dn} = {pn}.det({na}, ctx)")
                em.line(f"{found} = {dn}")
                em.line(f"if {dn} is None:")
                em.depth += 1
            em.line(f"{found} = False")
            with em.block(f"for _ in {pn}.solve({na}, ctx):"):
                em.line(f"{found} = True")
                em.line("break")
            em.depth = outer
            with em.block(f"if {found}:"):
                em.line(f"undo(trail, {nm})")
                em.line(f"ctx.depth = {nd}")
            em.open("else:")
            continue
        call = _inline(g)
        if det_mode and call is not None and call.kind is CallKind.PRED:
            ta, dn = em.fresh("ta"), em.fresh("d")
            if own_tail and gi == len(clause.goals) - 1:
                # the next level's arguments in the argument locals (no tuple)
                names = [em.argfmt.format(i) for i in range(len(call.args))]
                if names:
                    em.line(f"{', '.join(names)} = {', '.join(expr(t) for t in call.args)}")
                _emit_det_deeper(em)
                continue
            em.line(f"{ta} = {tuple_text([expr(t) for t in call.args])}")
            em.line(f"{dn} = {em.const(call.pred, 'P')}.det({ta}, ctx)")
            with em.block(f"if {dn} is None:"):
                _give_up(em)
            em.open(f"if {dn}:")
            continue
        if det_mode and call is not None:
            _emit_det_facts(em, call, [expr(t) for t in call.args])
            continue
        if det_mode:
            # a negation the generator does not write inline: at most one answer, and no
            # bindings
            ok = em.fresh("ok")
            em.line(f"{ok} = False")
            with em.block(f"for _ in {em.const(closure(g), 'g')}(frame, ctx):"):
                em.line(f"{ok} = True")
                em.line("break")
            em.open(f"if {ok}:")
            continue
        if call is not None and call.kind is CallKind.PRED and id(call.pred) in detset \
                and not (tail is not None and gi == len(clause.goals) - 1):
            # its deterministic entry first: one answer (or none) with no generator; the
            # bindings it leaves are undone after the goals that follow it
            ta, dn, dm = em.fresh("ta"), em.fresh("d"), em.fresh("dm")
            pn = em.const(call.pred, 'P')
            em.line(f"{ta} = {tuple_text([expr(t) for t in call.args])}")
            em.line(f"{dm} = len(trail)")
            em.line(f"{dn} = {pn}.det({ta}, ctx)")
            em.open(f"for _ in ((ONE if {dn} else NONE) if {dn} is not None "
                    f"else {pn}.solve({ta}, ctx)):",
                    after=[f"if len(trail) > {dm}: undo(trail, {dm})"])
            continue
        if call is not None and call.kind is CallKind.PRED:
            argtext = tuple_text([expr(t) for t in call.args])
            if tail is not None and gi == len(clause.goals) - 1:
                ta = em.fresh("ta")
                em.line(f"{ta} = {argtext}")
                own = em.hoist(f"ctx.facts.get({tail})", "t")
                last = " and ".join(["ci == lastci"] + [f"{n} == {t}" for n, t in counters]
                                    + [f"{own} is None"])
                with em.block(f"if {last}:"):
                    em.line(f"tail = {ta}")
                    em.line("break")
                argtext = ta
            em.open(f"for _ in {em.const(call.pred, 'P')}.solve({argtext}, ctx):")
            continue
        if call is not None:
            counted = em.fresh("ri"), em.fresh("rn")
            _emit_facts(em, call, [expr(t) for t in call.args],
                        counted if tail is not None else None)
            if tail is not None:
                counters.append(counted)
            continue
        # any other goal: its closure, on the same frame (its slots may stay unset: later
        # uses go through fresh_var)
        em.open(f"for _ in {em.const(closure(g), 'g')}(frame, ctx):")
    if det_mode:
        if not own_tail:
            if not det.quiet:   # type: ignore[union-attr]
                em.line("ctx.depth = d0")
            em.line("return True")
        em.close_to(base)
        em.local_slots = False
        return      # a failed clause: the entry fails (its bindings undone there)
    em.line("yield")
    em.close_to(base + 1)
    em.line("break")
    em.close_to(base)
    em.local_slots = False
    em.line("if tail is None and len(trail) > mark: undo(trail, mark)" if tail is not None
            else "if len(trail) > mark: undo(trail, mark)")


def _slot_uses(clause: "Clause") -> dict[int, int]:
    """How often each slot is mentioned in the clause's head and in the arguments of its
    inline goals (complete for a clause whose goals are all inline: see :func:`_plain`)."""
    out: dict[int, int] = {}

    def walk(t: Any) -> None:
        tt = type(t)
        if tt is Slot:
            out[t.i] = out.get(t.i, 0) + 1
        elif tt is SFun:
            for a in t.args:
                walk(a)
    for t in clause.head:
        walk(t)
    for g in clause.goals or ():
        call = _inline(g.inner) if isinstance(g, GNot) else _inline(g)
        for t in call.args if call is not None else ():
            walk(t)
    return out


def _has_eval(t: Any) -> bool:
    """Does template ``t`` compute something (an evaluator reads the frame)?"""
    tt = type(t)
    if tt is SEval:
        return True
    return tt is SFun and any(_has_eval(a) for a in t.args)


def _plain(clause: "Clause") -> bool:
    """Does nothing but the generated code read the clause's slots (no evaluated term, no
    goal run by a closure)?  Then they can be Python locals."""
    assert clause.goals is not None
    if any(_has_eval(t) for t in clause.head):
        return False
    for g in clause.goals:
        call = _inline(g.inner) if isinstance(g, GNot) else _inline(g)
        if call is None or any(_has_eval(t) for t in call.args):
            return False
    return True


def _emit_facts(em: Emitter, call: GCall, argexprs: list[str],
                counted: tuple[str, str] | None = None) -> None:
    """A call of a fact table: the first argument's index when it is bound, else the
    table's own choice of candidates; rows unified in place.  With ``counted``, the rows
    are counted (the first local: rows seen, the second: rows in all), and a ``tail`` set
    inside the loop leaves it."""
    tab = em.hoist(f"ctx.facts.get({call.key!r})", "t")
    em.open(f"if {tab} is not None:")
    if not argexprs:
        em.open(f"for _ in {tab}.rows:")
        return
    rows, conds = _fact_rows(em, tab, argexprs)
    m = em.fresh("m")
    # every row starts from the trail as it was before the loop: one mark for all
    em.line(f"{m} = len(trail)")
    undo_row = f"if len(trail) > {m}: undo(trail, {m})"
    if counted is None:
        em.open(f"for row in {rows}:", trailer=[undo_row])
    else:
        ri, rn = counted
        em.line(f"{ri} = 0")
        em.line(f"{rn} = len({rows})")
        em.open(f"for row in {rows}:", trailer=[undo_row], after=["if tail is not None: break"])
        em.line(f"{ri} += 1")
    em.open(f"if {conds}:")


def _emit_det_facts(em: Emitter, call: GCall, argexprs: list[str]) -> None:
    """A call of a fact table in a deterministic entry: no candidate row fails, one is
    unified in place, more give up (the entry cannot tell how many will unify)."""
    tab = em.hoist(f"ctx.facts.get({call.key!r})", "t")
    if not argexprs:
        em.open(f"if {tab} is not None:")
        with em.block(f"if len({tab}.rows) > 1:"):
            _give_up(em)
        em.open(f"if {tab}.rows:")
        return
    # the entry's clause is not in a loop of its own: `break` fails the entry, and the
    # goals that follow are written at this depth
    em.line(f"if {tab} is None: break")
    qs = [em.fresh("q") for _ in argexprs]
    for q, e_ in zip(qs, argexprs):
        em.line(f"{q} = {e_}")
    q0 = qs[0]
    rows = em.fresh("rows")

    def one_row() -> None:
        with em.block(f"if len({rows}) != 1:"):
            with em.block(f"if {rows}:"):
                _give_up(em)
            em.line("break")
        em.line(f"row = {rows}[0]")
    with em.block(f"while type({q0}) is Var:"):
        em.line(f"r = {q0}.ref")
        em.line("if r is None: break")
        em.line(f"{q0} = r")
    # a compound key with a bound variable inside is resolved first (index_key)
    key = em.fresh("key")
    em.line(f"{key} = index_key({q0}) if type({q0}) is Struct else {q0}")
    with em.block(f"if {key} is not None and type({key}) is not Var:"):
        ix = em.index(tab, 0)
        em.line(f"if {ix} is None: {ix} = {tab}.index(0)")
        em.line(f"{rows} = {ix}.get({key}, ())")
        one_row()
        em.line(f"if type(row[0]) is not type({q0}): break")
    with em.block("else:"):
        em.line(f"{rows} = {tab}.candidates(({', '.join(qs)},))")
        one_row()
        em.line(f"if not unify({q0}, row[0], trail): break")
    for i, q in enumerate(qs):
        if i:
            em.line(f"if not ({q} is row[{i}] or (type({q}) is type(row[{i}]) and {q} == row[{i}]) "
                    f"or unify({q}, row[{i}], trail)): break")


def _fact_rows(em: Emitter, tab: str, argexprs: list[str]) -> tuple[str, str]:
    """Lines choosing a fact table's candidate rows for a call (the first argument's index
    when it is bound, else the table's own choice); the local holding them and the
    condition unifying one ``row`` with the call."""
    qs = [em.fresh("q") for _ in argexprs]
    for q, e_ in zip(qs, argexprs):
        em.line(f"{q} = {e_}")
    q0 = qs[0]
    rows, skip = em.fresh("rows"), em.fresh("skip")
    with em.block(f"while type({q0}) is Var:"):
        em.line(f"r = {q0}.ref")
        em.line("if r is None: break")
        em.line(f"{q0} = r")
    key = em.fresh("key")   # a compound key with a bound variable inside: resolved
    em.line(f"{key} = index_key({q0}) if type({q0}) is Struct else {q0}")
    with em.block(f"if {key} is not None and type({key}) is not Var:"):
        ix = em.index(tab, 0)
        em.line(f"if {ix} is None: {ix} = {tab}.index(0)")
        em.line(f"{rows} = {ix}.get({key}, ())")
        em.line(f"{skip} = True")
    with em.block("else:"):
        em.line(f"{rows} = {tab}.candidates(({', '.join(qs)},))")
        em.line(f"{skip} = False")
    conds = [f"(type(row[0]) is type({q0}) if {skip} else unify({q0}, row[0], trail))"]
    # equal values (numbers past the small-int cache are not the same object) need no
    # unification: `==` on terms holds only where unifying binds nothing
    conds += [f"({q} is row[{i}] or (type({q}) is type(row[{i}]) and {q} == row[{i}]) "
              f"or unify({q}, row[{i}], trail))"
              for i, q in enumerate(qs) if i]
    return rows, " and ".join(conds)


def generate_clause(clause: "Clause", closure: Closures) -> Callable[[tuple[Term, ...], Context], Iterator[None]]:
    """One generator for a clause (raises :class:`CodegenError` when it cannot)."""
    em = Emitter(_base_env())
    try:
        with em.block("def run(args, ctx):"):
            em.line("trail = ctx.trail")
            em.mark_prologue()
            emit_clause(em, clause, closure)
    except RecursionError:
        raise CodegenError("a clause too deep to generate") from None
    return em.define("run", "a clause")  # type: ignore[no-any-return]


# ---------------------------------------------------------------- relations
def generate_pred(pred: "Pred", closure: Closures, relations: frozenset[int] = frozenset()
                  ) -> Callable[[tuple[Term, ...], Context], Iterator[None]]:
    """The whole relation as one generator: depth accounting, the first-argument index,
    every clause inline, then the facts of the same name (raises :class:`CodegenError`)."""
    clauses = pred.clauses
    missing = [i for i, c in enumerate(clauses) if c.goals is None]
    if not clauses or missing:
        raise CodegenError("a clause with a `::` commit is run by the closures"
                           if clauses else "no clauses")
    env = _pred_env(pred)
    tails = [tail_call(pred, c) for c in clauses]
    em = Emitter(env)
    try:
        with em.block("def solve(args, ctx):"):
            _emit_entry(em)
            if any(tails):
                _emit_looping(em, pred, closure, tails, relations)
            else:
                first = _emit_choice(em, pred)
                with em.block("for ci in chosen:"):
                    for i, c in enumerate(clauses):
                        with em.block(f"{'if' if i == 0 else 'elif'} ci == {i}:"):
                            emit_clause(em, c, closure, None, first,
                                        Det(None, relations) if relations else None)
                em.line("table = ctx.facts.get(KEY)")
                with em.block("if table is not None:"):
                    em.line("yield from table.solve(args, trail)")
                em.line("ctx.depth -= 1")
    except RecursionError:
        raise CodegenError("a relation too deep to generate") from None
    return em.define("solve", f"{pred.key[0]}/{pred.key[1]}")  # type: ignore[no-any-return]


def _pred_env(pred: "Pred") -> dict[str, Any]:
    """The constants a relation's generated code reads: its key and the first-argument
    index's choices, by clause position."""
    clauses = pred.clauses
    by = pred.index_table()
    pos = {id(c): i for i, c in enumerate(clauses)}
    env = _base_env()
    env.update({"KEY": pred.key, "IDX_ALL": list(range(len(clauses))),
                "IDX_BY": {k: [pos[id(c)] for c in v] for k, v in by.items()},
                "IDX_VAR": [pos[id(c)] for c in pred.var_first()]})
    for name, k in (("IDX_NIL", ("$s", ".", 2, "nil")), ("IDX_CONS", ("$s", ".", 2, "cons")),
                    ("IDX_LIST", ("$s", ".", 2))):
        env[name] = env["IDX_BY"].get(k, env["IDX_VAR"])
    return env


def _emit_entry(em: Emitter) -> None:
    """A relation's code begins: one level deeper (or the runaway-recursion error), the
    trail in a local, the place of the lines hoisted out of the clauses."""
    em.line("depth = ctx.depth = ctx.depth + 1")
    with em.block("if depth > MAX_DEPTH:"):
        em.line("ctx.depth -= 1")
        em.line(_TOO_DEEP)
    em.line("trail = ctx.trail")
    em.mark_prologue()


def _emit_deeper(em: Emitter) -> None:
    """Run the call ``tail`` in place: one more level, counted in ``ctx.depth`` as the
    nested call would be."""
    with em.block("if tail is not None:"):
        em.line("args = tail")
        em.line("levels += 1")
        em.line("depth = ctx.depth = ctx.depth + 1")
        with em.block("if depth > MAX_DEPTH:"):
            em.line("ctx.depth -= 1")
            em.line(_TOO_DEEP)
        em.line("continue")


def _emit_det_deeper(em: Emitter) -> None:
    """A deterministic entry runs its own last call (its arguments already in ``args``) in
    place: one more level, counted in ``ctx.depth`` as the nested call would be."""
    em.line("depth += 1")
    with em.block("if depth > MAX_DEPTH:"):
        em.line("ctx.depth = depth - 1")
        em.line(_TOO_DEEP)
    em.line("continue")


_TOO_DEEP = ("raise EvalError(f'calls nested deeper than {MAX_DEPTH} (in "
             "{KEY[0]}/{KEY[1]}): runaway recursion?')")


def _emit_looping(em: Emitter, pred: "Pred", closure: Closures, tails: list[bool],
                  relations: frozenset[int] = frozenset()) -> None:
    """The relation's body as a loop: a clause whose last call of the relation is all
    that is left at its level (:func:`tail_call`) hands its arguments back as ``tail``,
    and the loop runs the call in place (one more level counted in ``ctx.depth``, as the
    nested call would be; its bindings undone when the loop ends)."""
    em.line("base = len(trail)")
    em.line("levels = 1")
    with em.block("while True:"):
        em.line("tail = None")
        first = _emit_choice(em, pred)
        em.line("lastci = chosen[-1] if chosen else -1")
        with em.block("for ci in chosen:"):
            for i, c in enumerate(pred.clauses):
                with em.block(f"{'if' if i == 0 else 'elif'} ci == {i}:"):
                    emit_clause(em, c, closure, "KEY" if tails[i] else None, first,
                                Det(None, relations) if relations else None)
            em.line("if tail is not None: break")
        _emit_deeper(em)
        em.line("table = ctx.facts.get(KEY)")
        with em.block("if table is not None:"):
            em.line("yield from table.solve(args, trail)")
        em.line("break")
    em.line("if levels > 1: undo(trail, base)")
    em.line("ctx.depth -= levels")


def _emit_choice(em: Emitter, pred: "Pred") -> str | None:
    """``chosen``: the clauses (by position) the first argument's index leaves; the local
    then holding ``args[0]`` dereferenced (None: the index is not consulted)."""
    if pred.no_index() or not pred.key[1]:
        em.line("chosen = IDX_ALL")
        return None
    em.line("a = args[0]")
    with em.block("while type(a) is Var:"):
        em.line("r = a.ref")
        em.line("if r is None: break")
        em.line("a = r")
    em.line("if type(a) is Var: chosen = IDX_ALL")
    with em.block("elif type(a) is Struct:"):
        # lists (the common case) by precomputed choices: `[]` tail, cons tail, open tail
        with em.block("if a.name == '.' and len(a.args) == 2:"):
            em.line("tl = a.args[1]")
            with em.block("while type(tl) is Var:"):
                em.line("r = tl.ref")
                em.line("if r is None: break")
                em.line("tl = r")
            em.line("if tl is NIL: chosen = IDX_NIL")
            em.line("elif type(tl) is Struct and tl.name == '.': chosen = IDX_CONS")
            em.line("else: chosen = IDX_LIST")
        em.line("else: chosen = IDX_BY.get(('$s', a.name, len(a.args)), IDX_VAR)")
    em.line("else: chosen = IDX_BY.get(a, IDX_VAR)")
    return "a"


# ---------------------------------------------------------------- deterministic entries
def _one(chosen: list[int]) -> int:
    """A deterministic entry's choice: the one clause left, -1 none (the call fails), -2
    several (the entry gives up)."""
    return chosen[0] if len(chosen) == 1 else (-1 if not chosen else -2)


def _emit_det_choice(em: Emitter, pred: "Pred") -> tuple[str | None, int, int | None]:
    """``ci``: the one clause (by position) the first argument's index leaves (as
    :func:`_emit_choice` chooses them), else fail (none) or give up (several); the local
    then holding ``args[0]`` dereferenced (None: the index is not consulted), and the
    clause chosen only for a list whose tail is a cons (``tl`` then holds that tail), or
    -1; and the choice when it is the same for every call (no ``ci`` then), else None."""
    env = em.env
    cons_only = -1
    if pred.no_index() or not pred.key[1]:
        return None, -1, _one(env["IDX_ALL"])
    else:
        env["DET_BY"] = {k: _one(v) for k, v in env["IDX_BY"].items()}
        dvar = _one(env["IDX_VAR"])
        em.line(f"a = {em.argfmt.format(0)}")
        with em.block("while type(a) is Var:"):
            em.line("r = a.ref")
            em.line("if r is None: break")
            em.line("a = r")
        em.line(f"if type(a) is Var: ci = {_one(env['IDX_ALL'])}")
        with em.block("elif type(a) is Struct:"):
            with em.block("if a.name == '.' and len(a.args) == 2:"):
                nil, cons, open_ = (_one(env[k]) for k in ("IDX_NIL", "IDX_CONS", "IDX_LIST"))
                if nil == cons == open_:
                    em.line(f"ci = {nil}")      # the list's tail does not matter
                else:
                    em.line("tl = a.args[1]")
                    with em.block("while type(tl) is Var:"):
                        em.line("r = tl.ref")
                        em.line("if r is None: break")
                        em.line("tl = r")
                    em.line(f"if tl is NIL: ci = {nil}")
                    em.line(f"elif type(tl) is Struct and tl.name == '.': ci = {cons}")
                    em.line(f"else: ci = {open_}")
                    # (the list keys of DET_BY are not looked up: a list takes this branch)
                    others = {nil, open_, _one(env["IDX_ALL"]), dvar,
                              *(v for k, v in env["DET_BY"].items()
                                if not (type(k) is tuple and k[:3] == ("$s", ".", 2)))}
                    if cons >= 0 and cons not in others:
                        cons_only = cons
            em.line(f"else: ci = DET_BY.get(('$s', a.name, len(a.args)), {dvar})")
        em.line(f"else: ci = DET_BY.get(a, {dvar})")
        first = "a"
    return first, cons_only, None


class Det:
    """What :func:`emit_clause` needs for deterministic entries: the relation whose entry
    is being generated (None: the generator of a relation), and the relations (by ``id``)
    that have an entry worth trying."""

    __slots__ = ("pred", "relations", "quiet")

    def __init__(self, pred: "Pred | None", relations: frozenset[int]) -> None:
        self.pred = pred
        self.relations = relations
        # (an entry) are all its clauses quiet (:func:`_quiet`): then it never writes
        # `ctx.depth`, and need not put it back
        self.quiet = pred is not None and all(_quiet(c, pred) for c in pred.clauses)


def _quiet(clause: "Clause", pred: "Pred") -> bool:
    """Does nothing a clause of ``pred``'s deterministic entry runs read ``ctx.depth``:
    its slots are locals (no evaluation, no closure) and it calls no relation but
    ``pred`` itself as its last goal (in place)?  The entry then counts its levels in the
    local ``depth`` only; a clause that is not quiet sets ``ctx.depth`` first."""
    if clause.goals is None or not _plain(clause):
        return False
    last = len(clause.goals) - 1
    for gi, g in enumerate(clause.goals):
        call = _inline(g.inner) if isinstance(g, GNot) else _inline(g)
        if call is not None and call.kind is CallKind.PRED and \
                not (gi == last and call.pred is pred and not isinstance(g, GNot)):
            return False
    return True


def _is_self_call(g: GoalIR, pred: "Pred") -> bool:
    return isinstance(g, GCall) and g.kind is CallKind.PRED and g.pred is pred


def _give_up(em: Emitter) -> None:
    """A deterministic entry that cannot tell: its bindings undone, its levels uncounted,
    ``None`` (the caller runs the relation's generator instead, from the start)."""
    em.line("if len(trail) > base: undo(trail, base)")
    em.line("ctx.depth = d0")
    em.line("return None")


def _det_goal(g: GoalIR, relations: set[int]) -> bool:
    """Can goal ``g`` run in a deterministic entry (at most one answer, or it can tell at
    run time that it may have more)?"""
    if isinstance(g, GNot):
        return True
    if isinstance(g, GCall):
        if g.kind is CallKind.FACTS:
            return True
        return g.kind is CallKind.PRED and id(g.pred) in relations
    return False


def det_clause(clause: "Clause", relations: set[int]) -> bool:
    return clause.goals is not None and all(_det_goal(g, relations) for g in clause.goals)


def det_relations(preds: "list[Pred]") -> frozenset[int]:
    """The relations (by ``id``) given a deterministic entry: every clause without a
    commit, and some clause whose goals can all run deterministically (negations, fact
    tables, calls of such relations).  The greatest such set, so that recursion (`nrev`
    calling `nrev`) stays in; at run time the entry checks what it assumes."""
    out = {id(p) for p in preds if p.clauses and all(c.goals is not None for c in p.clauses)}
    changed = True
    while changed:
        changed = False
        for p in preds:
            if id(p) in out and not any(det_clause(c, out) for c in p.clauses):
                out.discard(id(p))
                changed = True
    return frozenset(out)


def generate_det(pred: "Pred", closure: Closures, relations: frozenset[int]
                 ) -> Callable[[tuple[Term, ...], Context], bool | None]:
    """The relation's deterministic entry: ``det(args, ctx)`` is True when the call has
    exactly one answer (its bindings left on the trail, for the caller to undo), False
    when it has none (trail as before), None when it cannot tell without search (trail
    and depth as before: the caller runs ``solve``).  It can tell when no facts of the
    relation's own name exist, the first-argument index leaves one clause, and each goal
    of that clause gives one answer or none: a negation, a fact table with at most one
    candidate row, a relation whose own entry tells; a last call of the relation itself
    runs in the entry's loop.  Its levels are counted as ``solve`` counts them (in a local,
    copied to ``ctx.depth`` before anything that may read it: see :func:`_quiet`), so
    runaway recursion stops at the same depth (raises :class:`CodegenError`)."""
    clauses = pred.clauses
    ok = [det_clause(c, set(relations)) for c in clauses]
    env = _pred_env(pred)
    em = Emitter(env)
    info = Det(pred, relations)
    try:
        with em.block("def det(args, ctx):"):
            em.line("if ctx.facts.get(KEY) is not None: return None")
            # the levels are counted in the local `depth`; `ctx.depth` is set from it
            # where something may read it (see :func:`_quiet`)
            em.line("d0 = ctx.depth")
            em.line("depth = d0 + 1")
            with em.block("if depth > MAX_DEPTH:"):
                em.line(_TOO_DEEP)
            em.line("trail = ctx.trail")
            em.mark_prologue()
            em.line("base = len(trail)")
            em.argfmt = "g{}"
            n = pred.key[1]
            if n:
                em.line(f"{', '.join(f'g{i}' for i in range(n))}{',' if n == 1 else ''} = args")
            # each pass of the loop is one level: the chosen clause fails (`break`: the
            # entry fails), answers (`return True`), gives up (`return None`) or runs its
            # last call of the relation itself in place (`continue`)
            with em.block("while True:"):
                first, cons_only, fixed = _emit_det_choice(em, pred)
                if fixed is not None:
                    # the one clause every call chooses (or: none, several)
                    if fixed >= 0 and ok[fixed]:
                        emit_clause(em, clauses[fixed], closure, None, None, info)
                    elif fixed != -1:
                        _give_up(em)
                # the clauses that continue the loop tested first (one test a level), then
                # several (-2: give up); none (-1) falls through (fails)
                order = sorted(range(len(clauses) if fixed is None else 0),
                               key=lambda i: not (ok[i] and tail_call(pred, clauses[i])))
                for n, i in enumerate(order):
                    with em.block(f"{'if' if n == 0 else 'elif'} ci == {i}:"):
                        if ok[i]:
                            emit_clause(em, clauses[i], closure, None, first, info,
                                        "tl" if i == cons_only else None)
                        else:
                            _give_up(em)
                if fixed is None:
                    with em.block("elif ci == -2:" if order else "if ci == -2:"):
                        _give_up(em)
                em.line("break")
            em.line("if len(trail) > base: undo(trail, base)")
            if not info.quiet:
                em.line("ctx.depth = d0")
            em.line("return False")
    except RecursionError:
        raise CodegenError("a relation too deep to generate") from None
    return em.define("det", f"{pred.key[0]}/{pred.key[1]} (deterministic entry)")  # type: ignore[no-any-return]
