"""The closure interpreter: the reference semantics of the engine.

Terms compile to templates (:mod:`teleor.logic.templates`), conditions to the goal
representation (:mod:`teleor.logic.goals`), and that to closures
``goal(frame, ctx) -> iterable``: each iteration is one answer (its bindings on
``ctx.trail``); a goal undoes its own bindings when it is exhausted.  Search is lazy and in
Prolog order: clauses top to bottom, conditions left to right.  :class:`ClosureCompiler`
is the part of :class:`~teleor.logic.database.Database` that does this.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Callable, Iterable, Iterator

from teleor.diagnostics import Span
from teleor.lang import ast as A
from teleor.logic import builtins as B
from teleor.logic import meta as M
from teleor.logic import qulog as Q
from teleor.logic.builtins import EvalError
from teleor.logic.context import NONE as _NONE
from teleor.logic.context import ONE as _ONE
from teleor.logic.context import Context, Goal, Key
from teleor.logic.goals import (META_CALLS, CallKind, GCall, GConj, GConst, GNot, GOnce, GoalIR,
                                GOther, classify)
from teleor.logic.templates import SEval, Slot, build, struct_template
from teleor.model.keys import key_of
from teleor.model.registry import BUILTINS, Runs
from teleor.logic.terms import (CONS, NIL, TUPLE, Atom, Struct, Term, Var, deref, make_list,
                                resolve, term_text, undo, unify)

if TYPE_CHECKING:
    from teleor.logic.relations import Fun, Pred
    from teleor.logic.templates import Scope

_META_CALLS = META_CALLS


class ClosureCompiler:
    """Terms, expressions and conditions of one program compiled to closures."""

    types: B.TypeTable
    preds: "dict[Key, Pred]"
    funs: "dict[Key, Fun]"
    fun_names: set[Key]
    declared: dict[Key, A.Decl]
    global_keys: set[Key]
    dynamic: set[Key]
    prolog_files: tuple[str, ...]

    # -- terms
    def is_function(self, name: str, arity: int) -> bool:
        key = (name, arity)
        return key in self.fun_names or BUILTINS.is_function(key)

    def call_function(self, name: str, args: tuple[Term, ...], ctx: Context,
                      span: Span | None) -> Term:
        """The value of function ``name`` on ready-made arguments; a name that is not a
        function gives the term ``name(args)``."""
        key = (name, len(args))
        if key in self.fun_names:
            if self.foreign(key, "fun"):
                raise EvalError(self.foreign_message(key), span)
            return self.funs[key].call(args, ctx, span)
        if key in B.BUILTIN_FUNCTIONS:
            vals = [B.num(a, f"an argument of `{name}`", span) for a in args]
            return B.BUILTIN_FUNCTIONS[key](*vals)
        if key in Q.TERM_FUNCTIONS:
            return Q.TERM_FUNCTIONS[key](*[resolve(a) for a in args])
        if key in Q.CONTEXT_FUNCTIONS:
            return Q.context_function(self, key, args, ctx, span)  # type: ignore[arg-type]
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
            return struct_template(e.name, [self.term(a, scope) for a in e.args])
        if isinstance(e, A.ListExpr):
            items = [self.term(item, scope) for item in e.items]  # slots in reading order
            tail = self.term(e.tail, scope) if e.tail is not None else NIL
            for item in reversed(items):
                tail = struct_template(CONS, [item, tail])
            return tail
        if isinstance(e, A.TupleExpr):
            return struct_template(TUPLE, [self.term(a, scope) for a in e.items])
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
            if key in self.fun_names and self.foreign(key, "fun"):
                message = self.foreign_message(key)
                return lambda frame, ctx: _raise_value(message, span)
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
        db: Any = self
        return lambda frame, ctx: Q.apply_fun(
            db, build(fn, frame, ctx), [build(a, frame, ctx) for a in args], ctx, span)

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
        """Condition ``c`` as a closure."""
        return self.run_ir(self.ir(c, scope))

    def ir(self, c: A.Cond, scope: Scope) -> GoalIR:
        """Condition ``c`` in the goal representation (its templates built now)."""
        if isinstance(c, A.Conj):
            return GConj(tuple(self.ir(x, scope) for x in c.items))
        if isinstance(c, (A.Not, A.NotExists)):
            return GNot(self.ir(c.cond, scope))
        if isinstance(c, A.Exists):
            return self.ir(c.cond, scope)
        if isinstance(c, A.Once):
            return GOnce(self.ir(c.cond, scope))
        if isinstance(c, A.Forall):
            cond = self.ir(c.cond, scope)
            then = self.ir(c.then, scope)
            return GNot(GConj((cond, GNot(then))))
        if isinstance(c, A.Atom):
            if c.name == "true":
                return GConst(True)
            if c.name == "false":
                return GConst(False)
            return self._call_ir(c.name, [], c.span, scope)
        if isinstance(c, A.Call):
            return self._call_ir(c.name, list(c.args), c.span, scope)
        return GOther(self._other(c, scope))

    def _call_ir(self, name: str, args: list[A.Expr], span: Span, scope: Scope) -> GoalIR:
        key = (name, len(args))
        if key == ("not", 1):
            return GNot(self.ir(args[0], scope))  # type: ignore[arg-type]
        if key == ("once", 1):
            return GOnce(self.ir(args[0], scope))  # type: ignore[arg-type]
        tmpls = tuple(self.term(a, scope) for a in args)
        if key in M.CONTEXT_RELATIONS and key not in self.preds:
            return GOther(self._context_goal(key, tmpls, span))
        if self.foreign(key, "rel"):
            message = self.foreign_message(key)
            return GOther(lambda frame, ctx: _raise(message, span))
        kind = classify(key, self.preds, self.global_keys)
        return GCall(kind, key, tmpls, span, self.preds.get(key) if kind is CallKind.PRED else None)

    def _context_goal(self, key: Key, tmpls: tuple[Any, ...], span: Span) -> Goal:
        """A call of a built-in relation that needs the program or the context
        (:data:`teleor.logic.meta.CONTEXT_RELATIONS`)."""
        rel = M.CONTEXT_RELATIONS[key]

        def goal(frame: list[Any], ctx: Context) -> Iterable[None]:
            return rel(self, [build(t, frame, ctx) for t in tmpls], ctx, span)
        return goal

    def _other(self, c: A.Cond, scope: Scope) -> Goal:
        if isinstance(c, A.PatternMatch):
            return Q.pattern_goal(self, c, scope)  # type: ignore[arg-type]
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
            return Q.query_at_goal(self, c, scope)  # type: ignore[arg-type]
        if isinstance(c, A.Compare):
            return self._compare(c, scope)
        if isinstance(c, A.Var):
            return self._meta_call(scope.slot(c.name), c.span)
        raise EvalError(f"`{type(c).__name__}` is not a condition", getattr(c, "span", None))

    def run_ir(self, g: GoalIR) -> Goal:
        """The closure running goal ``g``."""
        if isinstance(g, GCall):
            return self._call_goal(g)
        if isinstance(g, GConj):
            goals = [self.run_ir(x) for x in g.items]
            if len(goals) == 1:
                return goals[0]
            return _seq(goals[0], goals[1]) if len(goals) == 2 else _conj(goals)
        if isinstance(g, GNot):
            return _negate(self.run_ir(g.inner))
        if isinstance(g, GOnce):
            return _once(self.run_ir(g.inner))
        if isinstance(g, GConst):
            return (lambda frame, ctx: _ONE) if g.value else (lambda frame, ctx: _NONE)
        return g.goal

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

    def _call_goal(self, g: GCall) -> Goal:
        key, kind, span = g.key, g.kind, g.span
        tmpls = list(g.args)
        if kind is CallKind.GLOBAL:
            gname = key[0]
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
        if kind is CallKind.META:
            return lambda frame, ctx: self._meta_apply([build(t, frame, ctx) for t in tmpls],
                                                        ctx, span)
        if kind is CallKind.TYPE:
            types = self.types
            return lambda frame, ctx: B.rel_type(
                types, (build(tmpls[0], frame, ctx), build(tmpls[1], frame, ctx)), ctx.trail, span)
        if kind is CallKind.PRED:
            pred = g.pred
            assert pred is not None
            if len(tmpls) == 2:
                t0, t1 = tmpls
                return lambda frame, ctx: pred.solve(
                    (build(t0, frame, ctx), build(t1, frame, ctx)), ctx)
            return lambda frame, ctx: pred.solve(tuple([build(t, frame, ctx) for t in tmpls]), ctx)
        if kind is CallKind.LIST:
            rel = B.LIST_RELATIONS[key]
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
        crel = M.CONTEXT_RELATIONS.get(key)
        if crel is not None:
            return crel(self, args, ctx, span)
        if self.foreign(key, "rel"):
            raise EvalError(self.foreign_message(key), span)
        rel = B.LIST_RELATIONS.get(key)
        if rel is not None:
            return rel(args, ctx.trail, span)
        table = ctx.facts.get(key)
        return table.solve(args, ctx.trail) if table is not None else _NONE

    def foreign(self, key: Key, kind: str) -> bool:
        """Is ``key`` declared as code of ``kind`` (rel, fun, act) with no definition here,
        in a program that loads Qu-Prolog code (``?- pconsult(F)``) that would define it?"""
        if not self.prolog_files:
            return False
        decl = self.declared.get(key)
        if decl is None or decl.kind != kind:
            return False
        if kind == "rel":
            return key not in self.preds and key not in self.dynamic
        if kind == "fun":
            return key not in self.funs or not self.funs[key].rules
        return True

    def foreign_message(self, key: Key) -> str:
        files = " or ".join(self.prolog_files)
        return (f"`{key[0]}/{key[1]}` is declared but defined only by Qu-Prolog code ({files}, "
                f"loaded by `?- pconsult(...)`), which this runtime does not run")

    def knows(self, key: Key) -> bool:
        """Is ``key`` a relation this program defines, declares or has built in (the
        registry's relations the engine solves: teleor.model.BUILTINS)?"""
        b = BUILTINS.get(key)
        return (key in self.preds or key in self.declared or key in self.global_keys
                or BUILTINS.engine_relation(key) or (b is not None and b.runs is Runs.BELIEFS))


def _raise(message: str, span: Span) -> Iterable[None]:
    raise EvalError(message, span)


def _raise_value(message: str, span: Span | None) -> Term:
    raise EvalError(message, span)


# the ``(name, arity)`` of a head: the semantic model's one definition
head_key = key_of


def head_args(h: A.Call | A.Atom) -> tuple[A.Expr, ...]:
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
