"""A program's relations, functions and types, compiled: :class:`Database`.

:meth:`Database.load` compiles every clause once: its head to templates, its body to the
goal representation, and that to closures (the reference semantics,
:mod:`teleor.logic.interp`) and, unless ``generate=False``, to generated Python source
(:mod:`teleor.logic.codegen`).  :meth:`Database.first` and :meth:`Database.holds` are the
one place a caller takes a goal's first answer and puts the trail and depth back.
"""

from __future__ import annotations

import sys
from typing import Any

from teleor.lang import ast as A
from teleor.logic import builtins as B
from teleor.logic.codegen import (CodegenError, det_relations, generate_clause, generate_det,
                                  generate_pred, matcher_with_reason)
from teleor.logic.context import RECURSION_LIMIT, Context, Goal, Key, first_answer, holds
from teleor.logic.goals import GoalIR, conjuncts
from teleor.logic.interp import ClosureCompiler, head_args, head_key
from teleor.logic.relations import Clause, Fun, FunRuleC, Pred
from teleor.logic.templates import ArgsFn, Scope, build, closure_matcher
from teleor.logic.terms import Term, resolve
from teleor.model import Model

DYNAMIC_KINDS = ("percept", "dyn")


class Database(ClosureCompiler):
    """A program's relations, functions and types, compiled.  Build with :meth:`load`."""

    def __init__(self, types: B.TypeTable) -> None:
        self.types = types
        self.preds: dict[Key, Pred] = {}
        self.funs: dict[Key, Fun] = {}
        self.fun_names: set[Key] = set()
        self.dynamic: set[Key] = set()
        self.declared: dict[Key, A.Decl] = {}
        self.global_keys: set[Key] = set()   # `int count := 0` reads as the relation count/1
        self.generated = True
        self.memo: dict[Key, Any] = {}       # mrel / mfun memo tables (teleor/logic/memo.py)
        # where the code generator gave up and the closures run instead, and why
        self.codegen_fallbacks: list[tuple[Key, str]] = []
        # relations whose generated generator runs but whose deterministic entry could
        # not be generated (every call then runs the generator), and why
        self.det_fallbacks: list[tuple[Key, str]] = []
        # facts of declared dyn / percept relations written in the program text: the
        # BeliefStore's initial beliefs (TeleoR 1.0 manual 4.10.2.1: dynamic relations are
        # defined by facts that actions update), not fixed clauses (:meth:`initial_facts`)
        self.initial_heads: list[A.Call | A.Atom] = []
        # `?- pconsult(F)`: the Qu-Prolog files (F.ql) that would define what the program
        # declares without defining; a call of such a name is an error naming them
        self.prolog_files: tuple[str, ...] = ()

    # -- loading
    @staticmethod
    def load(prog: A.Program, generate: bool = True) -> "Database":
        """Compile ``prog``.  ``generate=False`` keeps to the reference closures (no
        generated Python source): the property tests compare the two."""
        # Search nests Python generators (a few frames per call level): make room for
        # about MAX_DEPTH levels; beyond that, callers turn RecursionError into too_deep().
        if sys.getrecursionlimit() < RECURSION_LIMIT:
            sys.setrecursionlimit(RECURSION_LIMIT)
        db = Database(B.TypeTable.from_model(Model.of(prog)))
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
            db.fun_names.add(head_key(fr.head))
        db.global_keys = {(it.name, 1) for it in prog.items if isinstance(it, A.GlobalDecl)}
        db.prolog_files = tuple(f"{it.path}.ql" for it in prog.items
                                if isinstance(it, A.Consult) and it.kind == "pconsult")
        for key in db.fun_names:
            db.funs[key] = Fun(key)
        initial = [rr for rr in rel_rules if db._initial_fact(rr)]
        db.initial_heads = [rr.head for rr in initial]
        rel_rules = [rr for rr in rel_rules if not any(rr is x for x in initial)]
        for rr in rel_rules:
            key = head_key(rr.head)
            if key not in db.preds:
                db.preds[key] = Pred(key)
        for rr in rel_rules:
            db.preds[head_key(rr.head)].add(db._compile_clause(rr))
        for fr in fun_rules:
            db.funs[head_key(fr.head)].rules.append(db._compile_fun_rule(fr))
        if generate:
            dets = det_relations(list(db.preds.values()))
            for pred in db.preds.values():
                db._generate(pred, dets)
        from teleor.logic.memo import install   # mrel / mfun: their memo tables
        db.memo = install(db, prog)
        return db

    def _initial_fact(self, rr: A.RelRule) -> bool:
        """Is ``rr`` a fact of a declared dyn or percept relation (not a global's) whose
        arguments are plain data (no variable, global, arithmetic or function call, so
        its value is known at load time): an initial belief rather than a clause?"""
        key = head_key(rr.head)
        return (rr.body is None and rr.commit is None and key in self.dynamic
                and key not in self.global_keys and all(map(self._plain, head_args(rr.head))))

    def _plain(self, e: A.Expr) -> bool:
        """Is ``e`` a data term: atoms, numbers, strings, handles, and lists, tuples and
        compounds of them (a compound whose name is a function is a call, not data)?"""
        match e:
            case A.Atom() | A.Num() | A.Str() | A.Handle():
                return True
            case A.Call():
                return not self.is_function(e.name, len(e.args)) and all(map(self._plain, e.args))
            case A.ListExpr():
                return all(map(self._plain, e.items)) and (e.tail is None or self._plain(e.tail))
            case A.TupleExpr():
                return all(map(self._plain, e.items))
            case _:
                return False

    def initial_facts(self) -> tuple[list[Term], list[Term]]:
        """The program text's facts of dyn relations and of percept relations, as ground
        terms (arithmetic in them evaluated): the BeliefStore starts with them, so
        ``forget`` removes them and a percept batch replaces the percept ones."""
        beliefs: list[Term] = []
        percepts: list[Term] = []
        for head in self.initial_heads:
            fact = resolve(build(self.term(head, Scope()), [], Context({})))
            decl = self.declared.get(head_key(head))
            (percepts if decl is not None and decl.kind == "percept" else beliefs).append(fact)
        return beliefs, percepts

    def _matcher(self, key: Key, head: tuple[Any, ...]) -> ArgsFn:
        if not self.generated:
            return closure_matcher(head)
        fn, why = matcher_with_reason(head)
        if why is not None:
            self.codegen_fallbacks.append((key, why))
        return fn

    def _compile_clause(self, rr: A.RelRule) -> Clause:
        scope = Scope()
        key = head_key(rr.head)
        head = tuple(self.term(a, scope) for a in head_args(rr.head))
        commit = self.goal(rr.commit, scope) if rr.commit is not None else None
        body = None
        goals: list[GoalIR] | None = [] if rr.commit is None else None
        if rr.body is not None:
            ir = self.ir(rr.body, scope)
            body = self.run_ir(ir)
            if rr.commit is None:
                goals = conjuncts(ir)
        clause = Clause(scope.size, head, commit, body, rr.span, goals=goals)
        clause.match = self._matcher(key, head)
        if self.generated and goals is not None:
            try:
                clause.run = generate_clause(clause, self.run_ir)
            except CodegenError as err:
                self.codegen_fallbacks.append((key, err.reason))
        return clause

    def _generate(self, pred: Pred, dets: frozenset[int] = frozenset()) -> None:
        if any(c.goals is None for c in pred.clauses):
            return      # a `::` commit: the closures run the relation (by design)
        try:
            pred.solve = generate_pred(pred, self.run_ir, dets)  # type: ignore[method-assign,assignment]
            pred.generated = True
        except CodegenError as err:
            self.codegen_fallbacks.append((pred.key, err.reason))
            return
        if id(pred) in dets:
            try:
                pred.det = generate_det(pred, self.run_ir, dets)
            except CodegenError as err:
                self.det_fallbacks.append((pred.key, err.reason))

    def _compile_fun_rule(self, fr: A.FunRule) -> FunRuleC:
        scope = Scope()
        head = tuple(self.term(a, scope) for a in head_args(fr.head))
        guard = self.goal(fr.guard, scope) if fr.guard is not None else None
        result = self.term(fr.result, scope)
        rule = FunRuleC(scope.size, head, guard, result, fr.span)
        rule.match = self._matcher(head_key(fr.head), head)
        return rule

    # -- answers
    @staticmethod
    def first(goal: Goal | None, frame: list[Any], ctx: Context, size: int | None = None,
              match: ArgsFn | None = None, args: tuple[Term, ...] = (),
              copy: bool = True) -> list[Any] | None:
        """The first answer of "``match`` the head with ``args``, then ``goal``" on (a copy
        of) ``frame`` extended to ``size`` slots: the resolved frame, or None; the trail and
        ``ctx.depth`` are put back (:func:`teleor.logic.context.first_answer`)."""
        return first_answer(goal, frame, ctx, size, match, args, copy)

    @staticmethod
    def holds(goal: Goal, frame: list[Any], ctx: Context) -> bool:
        """Has ``goal`` an answer on a copy of ``frame``?  Trail and depth put back."""
        return holds(goal, frame, ctx)
