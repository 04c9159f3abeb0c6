"""Guards as Z3 formulas over the program's finite domains.

Values: every atom and integer of the program's finite types is one Z3 integer (integers
stand for themselves, atoms get codes of their own), ``num`` positions are Z3 reals.
A belief state is an interpretation of the percept and dynamic relations: each is an
uninterpreted Z3 function, so a model is a belief state, and the declared types bound
what it may hold.

Defined relations are unfolded.  A relation whose arguments all have finite scalar types
becomes a Z3 function too, defined for every tuple of its domain by the disjunction of its
clauses; a recursive one is defined as the *least* fixpoint, by a rank that must decrease
along each recursive step (so a cycle of ``on`` facts supports nothing).  A relation over
lists is unfolded clause by clause on the concrete list shapes the analysis uses (a list
parameter is analysed at each length up to a bound); unfolding deeper than
:data:`MAX_UNFOLD` is taken to be false.  A local variable is a fresh constant of its type
where the condition holds positively and is expanded over its domain where it is negated.

A number local to a negated condition is a quantified real (Z3 decides it; a time-out
is inconclusive).  Anything outside this fragment (``term`` positions, constructors,
strings, arithmetic on atoms) raises :class:`Unsupported`; the analysis of that procedure
is skipped, and says so.
"""

from __future__ import annotations

import itertools
from typing import Any, assert_never, cast

import z3

from teleor.check.z3terms import (ATOM_BASE, MAX_EXPAND, MAX_GROUND, MAX_OPEN_LIST,
                                  MAX_UNFOLD, SCOPE, Dom, SList, Sym, TermEncoder,
                                  Unsupported)
from teleor.lang import ast as A
from teleor.model import Key, Types, condition_atoms, key_of

__all__ = ["ATOM_BASE", "MAX_EXPAND", "MAX_GROUND", "MAX_OPEN_LIST", "MAX_UNFOLD", "SCOPE",
           "Dom", "Encoder", "SList", "Sym", "Unsupported"]


class Encoder(TermEncoder):
    """Guards as Z3 formulas: relations as Z3 functions or unfolded, and conditions."""

    def __init__(self, prog: A.Program, types: Types | None = None,
                 scope: int = SCOPE) -> None:
        super().__init__(prog, types, scope)
        self.recursive = self._recursive()

    # ---- relations as functions
    def _recursive(self) -> set[Key]:
        graph: dict[Key, set[Key]] = {}
        for k, cls in self.clauses.items():
            out: set[Key] = set()
            for c in cls:
                for atom in condition_atoms(c.body) if c.body is not None else []:
                    if isinstance(atom, (A.Call, A.Atom)):
                        out.add(key_of(atom))
            graph[k] = out
        rec: set[Key] = set()
        for k in graph:
            seen: set[Key] = set()
            stack: list[Key] = list(graph[k])
            while stack:
                x = stack.pop()
                if x == k:
                    rec.add(k)
                    break
                if x in seen or x not in graph:
                    continue
                seen.add(x)
                stack.extend(graph[x])
        return rec

    def fact_func(self, key: Key) -> z3.FuncDeclRef:
        f = self.funcs.get(key)
        if f is None:
            decl = self.facts[key]
            assert decl.params is not None
            sorts = [self._sort(self.dom_of(p.type)) for p in decl.params]
            f = self.funcs[key] = z3.Function(f"{key[0]}/{key[1]}", *sorts, z3.BoolSort())
        return f

    def scalar_relation(self, key: Key) -> list[Dom] | None:
        """The finite scalar domains of a defined relation's arguments, if it has them."""
        decl = self.types.decls.get(key)
        if decl is None or decl.params is None or key not in self.clauses:
            return None
        try:
            doms = [self.dom_of(p.type) for p in decl.params]
        except Unsupported:
            return None
        if not all(dm.finite for dm in doms):
            return None
        size = 1
        for dm in doms:
            size *= len(dm.values or [])
        return doms if size <= MAX_GROUND else None

    def rel_func(self, key: Key, doms: list[Dom]) -> z3.FuncDeclRef:
        f = self.funcs.get(key)
        if f is not None:
            return f
        f = self.funcs[key] = z3.Function(f"{key[0]}/{key[1]}", *[z3.IntSort()] * key[1],
                                          z3.BoolSort())
        rank = (z3.Function(f"rank:{key[0]}/{key[1]}", *[z3.IntSort()] * key[1], z3.IntSort())
                if key in self.recursive else None)
        self._defining.add(key)
        for tup in itertools.product(*[dm.values or [] for dm in doms]):
            args = [z3.IntVal(v) for v in tup]
            if rank is None:
                self.axioms.append(f(*args) == self._unfold_exact(key, args, None, 0))
            else:
                # the least fixpoint: closed under the clauses, and every fact that holds
                # has a support whose recursive steps go down in rank
                self.axioms.append(z3.Implies(self._unfold_exact(key, args, None, 0), f(*args)))
                self.axioms.append(z3.Implies(f(*args), self._unfold_exact(key, args, rank, 0)))
        self._defining.discard(key)
        return f

    def _unfold_exact(self, key: Key, args: list[Sym], rank: Any, depth: int) -> z3.BoolRef:
        out = []
        for cl in self.clauses[key]:
            env: dict[str, Sym] = {}
            head_args = cl.head.args if isinstance(cl.head, A.Call) else ()
            conds = [self.unify(self.term(h, env, None), a, env) if self._bound_term(h, env)
                     else self.bind(h, a, env) for h, a in zip(head_args, args)]
            if any(z3.is_false(z3.simplify(x)) for x in conds):
                continue
            body = (self.cond(cl.body, env, -1, depth, (key, rank, args))
                    if cl.body is not None else z3.BoolVal(True))
            out.append(z3.And(*conds, body))
        return z3.Or(out) if out else z3.BoolVal(False)

    # ---- conditions
    def cond(self, c: Any, env: dict[str, Sym], pol: int, depth: int = 0,
             rec: Any = None) -> z3.BoolRef:
        """``c`` under ``env``; ``pol`` > 0 where the condition holds positively (its
        locals may be fresh constants), < 0 where it may be negated (locals expanded)."""
        items = list(c.items) if isinstance(c, A.Conj) else [c]
        return self._conj(items, env, pol, depth, rec)

    def _conj(self, items: list[Any], env: dict[str, Sym], pol: int, depth: int,
              rec: Any) -> z3.BoolRef:
        if not items:
            return z3.BoolVal(True)
        first, rest = items[0], items[1:]
        negated = isinstance(first, (A.Not, A.NotExists, A.Forall)) or (
            isinstance(first, A.Call) and
                                               first.name == "not" and len(first.args) == 1)
        if not negated and isinstance(first, A.Call):
            got = self._open_list(first, items, env, pol, depth, rec)
            if got is not None:
                return got
        free = [] if negated else [v for v in A.variables(first) if v.name != "_"
                                   and v.name not in env and not self._binds(first, env)]
        if free and pol < 0:
            # locals that the first condition needs bound: expand them over their domains
            v = free[0]
            dom = self._dom_of_var(v.name, items)
            if dom is None:
                raise Unsupported(f"nothing says what `{v.name}` ranges over (no typed argument "
                                  "position or `type(X, T)` test gives it a type)")
            if not dom.finite:
                # a number or a term: quantified (Z3 decides; a time-out is inconclusive)
                x = z3.Const(f"{v.name}#{next(self._fresh)}", self._sort(dom))
                e2 = dict(env)
                e2[v.name] = x
                return z3.Exists([x], self._conj(items, e2, pol, depth, rec))
            if len(dom.values or []) > MAX_EXPAND:
                raise Unsupported(f"`{v.name}` has too many values to try one by one")
            out = []
            for val in dom.values or []:
                e2 = dict(env)
                e2[v.name] = z3.IntVal(val)
                out.append(self._conj(items, e2, pol, depth, rec))
            return z3.Or(out) if out else z3.BoolVal(False)
        f = self.atom(first, env, pol, depth, rec, items)
        if z3.is_false(f):
            return f          # (a pattern that does not match binds nothing after it)
        return z3.And(f, self._conj(rest, env, pol, depth, rec))

    def _open_list(self, first: A.Call, items: list[Any], env: dict[str, Sym], pol: int,
                   depth: int, rec: Any) -> z3.BoolRef | None:
        """A list relation called with a list argument nothing has bound yet (an output,
        ``tower(L)``): the list at each length up to :data:`MAX_OPEN_LIST`, its elements
        quantified over the position's element type."""
        key = key_of(first)
        if key not in self.clauses or self.scalar_relation(key) is not None:
            return None
        decl = self.types.decls.get(key)
        if decl is None or decl.params is None:
            return None
        for i, (a, p) in enumerate(zip(first.args, decl.params)):
            if not (isinstance(a, A.Var) and (a.name == "_" or a.name not in env)):
                continue
            t = p.type
            if not (isinstance(t, A.TypeApp) and t.name == "list" and len(t.args) == 1):
                continue
            elem = self.dom_of(t.args[0])
            name = a.name if a.name != "_" else f"_list#{next(self._fresh)}"
            call = first
            if a.name == "_":
                args = list(first.args)
                args[i] = A.Var(name)
                call = A.Call(first.name, tuple(args), first.span)
            todo = [call, *items[1:]]
            out = []
            for k in range(MAX_OPEN_LIST + 1):
                xs = [z3.Const(f"{name}[{j}]#{next(self._fresh)}", self._sort(elem))
                      for j in range(k)]
                e2 = dict(env)
                e2[name] = SList(list(xs))
                inside = [self.member(x, elem) for x in xs] if elem.finite else []
                body = z3.And(*inside, self._conj(todo, e2, pol, depth, rec))
                out.append(z3.Exists(xs, body) if xs else body)
            return z3.Or(out)
        return None

    def _binds(self, c: Any, env: dict[str, Sym]) -> bool:
        """Does condition ``c`` bind its unbound variables functionally (``X = T`` with
        ``T`` bound), so that no choice of values is made?"""
        return isinstance(c, A.Compare) and c.op == "=" and (
            self._bound_term(c.left, env) or self._bound_term(c.right, env))

    def _dom_of_var(self, name: str, items: list[Any]) -> Dom | None:
        """The values a local variable ranges over, from its uses: a typed position of a
        percept, belief, relation or function call (or an element of a typed list
        there), ``type(X, T)``, and arithmetic comparisons (a number)."""
        numeric = False
        for c in items:
            for x in condition_atoms(c) if not isinstance(c, (A.Call, A.Atom)) else [c]:
                if isinstance(x, A.Compare):
                    found = self._dom_in_terms(name, (x.left, x.right))
                    if found is not None:
                        return found
                    if x.op in ("<", ">", "=<", "<=", ">=", "=:=", "=\\=") and any(
                            v.name == name for v in A.variables((x.left, x.right))):
                        numeric = True
                    continue
                if isinstance(x, A.Call):
                    key = key_of(x)
                    if key == ("type", 2) and isinstance(x.args[0], A.Var) and \
                            x.args[0].name == name and isinstance(x.args[1], A.Atom):
                        return self.dom(self.types.named(x.args[1].name))
                    found = self._dom_at(name, x)
                    if found is not None:
                        return found
        return Dom(None) if numeric else None

    def _dom_at(self, name: str, x: A.Call) -> Dom | None:
        decl = self.types.decls.get(key_of(x))
        if decl is not None and decl.params is not None:
            for a, p in zip(x.args, decl.params):
                if isinstance(a, A.Var) and a.name == name:
                    return self.dom_of(p.type)
                if isinstance(a, A.ListExpr) and any(
                        isinstance(i, A.Var) and i.name == name for i in a.items) \
                        and isinstance(p.type, A.TypeApp) and p.type.args:
                    return self.dom_of(p.type.args[0])
                if not isinstance(a, A.Var) and any(v.name == name for v in A.variables(a)):
                    dm = self.dom_of(p.type)
                    if dm.term:
                        return dm         # inside a pattern at a position of terms
        return self._dom_in_terms(name, x.args)

    def _dom_in_terms(self, name: str, terms: Any) -> Dom | None:
        """The type of ``name`` as an argument of a typed function call inside terms."""
        stack = list(terms)
        while stack:
            t = stack.pop()
            if isinstance(t, A.Call):
                decl = self.types.decls.get(key_of(t))
                if decl is not None and decl.kind == "fun" and decl.params is not None:
                    for a, p in zip(t.args, decl.params):
                        if isinstance(a, A.Var) and a.name == name:
                            return self.dom_of(p.type)
                stack.extend(t.args)
            elif isinstance(t, (A.BinOp, A.Neg)):
                stack.extend([t.left, t.right] if isinstance(t, A.BinOp) else [t.operand])
        return None

    def arg_dom(self, key: Key, i: int) -> Dom | None:
        decl = self.types.decls.get(key)
        if decl is None or decl.params is None:
            return None
        return self.dom_of(decl.params[i].type)

    def atom(self, c: A.Cond, env: dict[str, Sym], pol: int, depth: int, rec: Any,
             context: list[Any]) -> z3.BoolRef:
        match c:
            case A.Not():
                return z3.Not(self.cond(c.cond, dict(env), -1, depth, rec))
            case A.Call() if c.name == "not" and len(c.args) == 1:
                return z3.Not(self.cond(cast(A.Cond, c.args[0]), dict(env), -1, depth, rec))
            case A.Once():
                return self.cond(c.cond, env, pol, depth, rec)
            case A.Call() if c.name == "once":
                return self.cond(cast(A.Cond, c.args[0]), env, pol, depth, rec)
            case A.Conj():
                return self.cond(c, env, pol, depth, rec)
            case A.NotExists() | A.Forall() | A.Exists():
                # variables local to the condition: a scope of their own
                own = {v.name for v in c.vars}
                scope: dict[str, Sym] = {k: v for k, v in env.items() if k not in own}
                if isinstance(c, A.NotExists):
                    return z3.Not(self.cond(c.cond, scope, -1, depth, rec))
                if isinstance(c, A.Forall):          # no X with C1 and not C2
                    return z3.Not(self.cond(A.Conj((c.cond, A.Not(c.then, c.span)), c.span),
                                            scope, -1, depth, rec))
                return self.cond(c.cond, scope, pol, depth, rec)
            case A.Compare() if c.op == "in":
                return self.list_builtin(A.Call("member", (c.left, c.right), c.span), env)
            case A.Compare():
                return self.compare(c, env, pol, context)
            case A.Atom() if c.name in ("true", "false"):
                return z3.BoolVal(c.name == "true")
            case A.Call() | A.Atom():
                return self.call(c, env, pol, depth, rec, context)
            case A.Var() | A.PatternMatch() | A.QueryAt() | A.Apply():
                raise Unsupported(f"its guards use {_COND_WORDS[type(c).__name__]}, which the "
                                  "analysis does not model")
            case _:
                assert_never(c)

    def compare(self, c: A.Compare, env: dict[str, Sym], pol: int,
                context: list[Any]) -> z3.BoolRef:
        if c.op == "=":
            if self._bound_term(c.left, env):
                return self.bind(c.right, self.term(c.left, env, None), env)
            if self._bound_term(c.right, env):
                return self.bind(c.left, self.term(c.right, env, None), env)
            raise Unsupported("its guards compare two terms with `=` before either has a value")
        a, b = self.term(c.left, env, None), self.term(c.right, env, None)
        if c.op in ("\\=", "\\=="):
            return z3.Not(self.unify(a, b, env))
        if c.op == "==":
            return self.unify(a, b, env)
        if isinstance(a, SList) or isinstance(b, SList):
            raise Unsupported("its guards compare a list with `<`")
        ops = {"<": lambda x, y: x < y, ">": lambda x, y: x > y, "=<": lambda x, y: x <= y,
               "<=": lambda x, y: x <= y, ">=": lambda x, y: x >= y,
               "=:=": lambda x, y: x == y, "=\\=": lambda x, y: x != y}
        if c.op not in ops:
            raise Unsupported(f"its guards use the comparison `{c.op}`, which the analysis does not "
                              "model")
        # an order compares numbers only: an atom (a code at or above ATOM_BASE) is not
        # less or greater than anything
        nums = [x < ATOM_BASE for x in (a, b) if x.is_int() and not z3.is_int_value(x)]
        nums += [z3.BoolVal(False) for x in (a, b) if z3.is_int_value(x)
                 and x.as_long() >= ATOM_BASE]
        return z3.And(*nums, ops[c.op](a, b)) if nums else ops[c.op](a, b)

    def _args(self, c: A.Call | A.Atom, env: dict[str, Sym], key: Key,
              pol: int) -> tuple[list[Sym], list[z3.BoolRef]]:
        """The call's arguments; unbound variables become fresh constants of the position's
        type (only where ``pol`` > 0; negated positions have been expanded)."""
        args = c.args if isinstance(c, A.Call) else ()
        out: list[Sym] = []
        side: list[z3.BoolRef] = []
        for i, a in enumerate(args):
            if isinstance(a, A.Var) and (a.name == "_" or a.name not in env):
                dom = self.arg_dom(key, i)
                if dom is None:
                    raise Unsupported(f"`{a.name}` fills an argument of {key[0]} that has no declared type")
                if pol < 0 and a.name == "_":
                    raise _Anon(i, dom)
                v, ok = self.fresh(a.name, dom)
                side.append(ok)
                if a.name != "_":
                    env[a.name] = v
                out.append(v)
            elif not self._bound_term(a, env):
                # a pattern with unbound parts (`error(A, wait(T, _))`): a value of the
                # position's type that matches it (quantified where it may be negated)
                dom = self.arg_dom(key, i)
                if dom is None or not dom.term:
                    raise Unsupported(f"its guards match a pattern at an argument of "
                                      f"{key[0]} that holds no terms")
                v = z3.Const(f"arg#{next(self._fresh)}", self.tsort())
                if pol < 0:
                    self._quantified.append(v)
                side.append(self.bind(a, v, env))
                out.append(v)
            else:
                out.append(self.term(a, env, None))
        return out, side

    def call(self, c: A.Call | A.Atom, env: dict[str, Sym], pol: int, depth: int, rec: Any,
             context: list[Any]) -> z3.BoolRef:
        key = key_of(c)
        args = c.args if isinstance(c, A.Call) else ()
        if key == ("type", 2) and isinstance(args[1], A.Atom):
            dom = self.dom(self.types.named(args[1].name))
            if isinstance(args[0], A.Var) and args[0].name not in env:
                v, ok = self.fresh(args[0].name, dom)
                env[args[0].name] = v
                return ok
            x = self.term(args[0], env, None)
            if isinstance(x, SList):
                return z3.BoolVal(False)
            if dom.values is None:
                return z3.BoolVal(True)
            return self.member(x, dom)
        if key in (("member", 2), ("length", 2)):
            return self.list_builtin(c, env)
        if key in self.facts:
            got = self._scalar_args(c, env, key, pol, depth, rec, context)
            if not isinstance(got, tuple):
                return got
            vals, side = got
            f = self.fact_func(key)
            decl = self.facts[key]
            assert decl.params is not None
            doms = [self.dom_of(p.type) for p in decl.params]
            if any(isinstance(v, SList) or self.is_term(v)
                   for v, dm in zip(vals, doms) if not dm.term):
                return z3.BoolVal(False)  # a list or term where a scalar goes
            vals = [self.to_term(v) if dm.term else v for v, dm in zip(vals, doms)]
            fin = [(v, dm) for v, dm in zip(vals, doms) if dm.finite]
            inside = self._inside([v for v, _ in fin], [dm for _, dm in fin])
            if z3.is_false(inside):
                return inside             # a fact outside its declared types never holds
            out = z3.And(*side, inside, f(*vals))
            return z3.Exists(self._quantified, out) if self._quantified else out
        if key in self.clauses:
            sdoms = self.scalar_relation(key)
            if sdoms is not None:
                doms = sdoms
                got = self._scalar_args(c, env, key, pol, depth, rec, context)
                if not isinstance(got, tuple):
                    return got
                vals, side = got
                inside = self._inside(vals, doms)
                if z3.is_false(inside):
                    return inside
                if rec is not None and rec[1] is not None and key == rec[0]:
                    # a recursive step inside the definition: the rank decreases
                    f = self.funcs[key]
                    return z3.And(*side, inside, f(*vals), rec[1](*rec[2]) > rec[1](*vals))
                if key in self._defining:
                    f = self.funcs[key]
                else:
                    f = self.rel_func(key, doms)
                return z3.And(*side, inside, f(*vals))
            return self.unfold(c, env, pol, depth)
        raise Unsupported(f"its guards call `{key[0]}/{key[1]}`, which the analysis does not "
                          "model")

    def list_builtin(self, c: A.Call | A.Atom, env: dict[str, Sym]) -> z3.BoolRef:
        """``member(X, L)`` and ``length(L, N)`` on a list of known length."""
        assert isinstance(c, A.Call)
        lst = self.term(c.args[1] if c.name == "member" else c.args[0], env, None)
        if not isinstance(lst, SList) or lst.tail is not None:
            raise Unsupported(f"its guards apply {c.name} to a list whose length is not known")
        if c.name == "length":
            return self.bind(c.args[1], z3.IntVal(len(lst.items)), env)
        x = c.args[0]
        if isinstance(x, A.Var) and (x.name == "_" or x.name not in env):
            if not lst.items:
                return z3.BoolVal(False)
            first = lst.items[0]
            if isinstance(first, SList):
                raise Unsupported("its guards look for a member of a list of lists")
            v = z3.Int(f"{x.name}#{next(self._fresh)}") if first.is_int() else \
                z3.Real(f"{x.name}#{next(self._fresh)}")
            if x.name != "_":
                env[x.name] = v
            return z3.Or([self.unify(v, it, env) for it in lst.items])
        val = self.term(x, env, None)
        return z3.Or([self.unify(val, it, env) for it in lst.items]) if lst.items \
            else z3.BoolVal(False)

    def _scalar_args(self, c: A.Call | A.Atom, env: dict[str, Sym], key: Key, pol: int,
                     depth: int, rec: Any, context: list[Any]
                     ) -> tuple[list[Sym], list[z3.BoolRef]] | z3.BoolRef:
        """The arguments of a call of a scalar relation, or the call's whole formula when
        a `_` under a negation expands it, or false when a list fills a scalar position."""
        self._quantified = []
        try:
            vals, side = self._args(c, env, key, pol)
        except _Anon as an:
            self._quantified = []
            return self._expand_anon(c, env, pol, depth, rec, context, an)
        if key not in self.facts and any(isinstance(v, SList) or self.is_term(v)
                                         for v in vals):
            return z3.BoolVal(False)
        return vals, side

    def _inside(self, vals: list[Sym], doms: list[Dom]) -> z3.BoolRef:
        """Each value lies in its domain (decided here for constants)."""
        parts = []
        for v, dm in zip(vals, doms):
            assert not isinstance(v, SList)
            if z3.is_int_value(v):
                if v.as_long() not in (dm.set or set()):
                    return z3.BoolVal(False)
                continue
            parts.append(self.member(v, dm))
        return z3.And(parts) if parts else z3.BoolVal(True)

    def _expand_anon(self, c: Any, env: dict[str, Sym], pol: int, depth: int, rec: Any,
                     context: list[Any], an: "_Anon") -> z3.BoolRef:
        """``p(X, _)`` under a negation: one disjunct per value of the ``_``."""
        assert isinstance(c, A.Call)
        if an.dom.values is None:
            # a number: one quantified real stands for the `_`
            name = f"_#{next(self._fresh)}"
            x = z3.Const(name, self._sort(an.dom))
            args = list(c.args)
            args[an.index] = A.Var(name)
            e2 = dict(env)
            e2[name] = x
            return z3.Exists([x], self.call(A.Call(c.name, tuple(args)), e2, pol, depth, rec,
                                            context))
        if len(an.dom.values) > MAX_EXPAND:
            raise Unsupported("a `_` under `not` has too many values to try one by one")
        out = []
        for val in an.dom.values:
            args = list(c.args)
            args[an.index] = A.Num(val) if val < ATOM_BASE else A.Atom(self.names[val])
            out.append(self.call(A.Call(c.name, tuple(args)), dict(env), pol, depth, rec,
                                 context))
        return z3.Or(out) if out else z3.BoolVal(False)

    def unfold(self, c: A.Call | A.Atom, env: dict[str, Sym], pol: int,
               depth: int) -> z3.BoolRef:
        """A relation over lists: its clauses on the call's (concrete) arguments."""
        if depth >= MAX_UNFOLD:
            return z3.BoolVal(False)
        key = key_of(c)
        args = c.args if isinstance(c, A.Call) else ()
        vals = []
        decl = self.types.decls.get(key)
        quantified: list[Any] = []
        side: list[z3.BoolRef] = []
        for i, a in enumerate(args):
            if isinstance(a, A.Var) and (a.name == "_" or a.name not in env):
                raise Unsupported(f"its guards call the list relation {key[0]} with an "
                                  "argument nothing has given a value yet, at a position "
                                  "that is not a list")
            ptype = decl.params[i].type if decl is not None and decl.params is not None \
                else None
            if isinstance(a, A.ListExpr) and not self._bound_term(a, env) and \
                    isinstance(ptype, A.TypeApp) and ptype.args:
                # a list pattern with unbound elements (`tower([_, _, B])`): each one a
                # value of the element type
                elem = self.dom_of(ptype.args[0])
                items: list[Sym] = []
                for x in a.items:
                    if isinstance(x, A.Var) and (x.name == "_" or x.name not in env):
                        v, ok = self.fresh(x.name, elem)
                        side.append(ok)
                        if x.name == "_":
                            quantified.append(v)
                        if x.name != "_":
                            env[x.name] = v
                        items.append(v)
                    else:
                        items.append(self.term(x, env, None))
                if a.tail is not None:
                    raise Unsupported(f"its guards call the list relation {key[0]} with a "
                                      "list whose length is not known")
                vals.append(SList(items))
                continue
            vals.append(self.term(a, env, None))
        if quantified or side:
            inner = z3.And(*side, self._unfold_clauses(key, vals, pol, depth))
            return z3.Exists(quantified, inner) if quantified else inner
        return self._unfold_clauses(key, vals, pol, depth)

    def _unfold_clauses(self, key: Key, vals: list[Sym], pol: int,
                        depth: int) -> z3.BoolRef:
        out = []
        for cl in self.clauses[key]:
            local: dict[str, Sym] = {}
            head_args = cl.head.args if isinstance(cl.head, A.Call) else ()
            conds = [self.bind(h, v, local) for h, v in zip(head_args, vals)]
            if any(z3.is_false(x) for x in conds):
                continue                  # the clause's head does not fit this call
            body = (self.cond(cl.body, local, pol, depth + 1)
                    if cl.body is not None else z3.BoolVal(True))
            out.append(z3.And(*conds, body))
        return z3.Or(out) if out else z3.BoolVal(False)



_COND_WORDS = {
    "PatternMatch": "a `=?` pattern match", "QueryAt": "a query of another agent (`query_at`)",
    "Apply": "a call of a variable", "Var": "a variable as a condition",
}


class _Anon(Exception):
    def __init__(self, index: int, dom: Dom) -> None:
        self.index = index
        self.dom = dom

