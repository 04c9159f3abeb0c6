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
from dataclasses import dataclass, field
from typing import Any, Union

import z3

from teleor.lang import ast as A
from teleor.model import INT, NAT, NUM, Key, Model, Shapes, Types, key_of
MAX_UNFOLD = 12             # structural unfoldings of list relations, per call chain
MAX_OPEN_LIST = 3           # lengths of a list a relation gives back (an output argument)
MAX_GROUND = 4000           # tuples of a relation's domain that are defined one by one
MAX_EXPAND = 3000           # assignments of the locals of a negated condition
ATOM_BASE = 1_000_000
SCOPE = 5                   # values of an integer range the analysis ranges over (the
                            # first ones, and every one the program names)


class Unsupported(Exception):
    """The guard uses something the encoding does not cover."""


@dataclass
class SList:
    items: list["Sym"]
    tail: "Sym | None" = None      # None: a closed list


Sym = Union[z3.ArithRef, SList]


@dataclass
class Dom:
    """A finite scalar domain (its value codes), a real (``num``) position, or (``term``)
    a position that may hold any term: atoms, numbers, lists and constructor terms, as
    values of one Z3 datatype."""
    values: list[int] | None          # None: the reals, or terms
    term: bool = False
    set: frozenset[int] | None = field(init=False, default=None)

    def __post_init__(self) -> None:
        self.set = None if self.values is None else frozenset(self.values)

    @property
    def finite(self) -> bool:
        return self.values is not None


class Encoder:
    def __init__(self, prog: A.Program, types: Types | None = None,
                 scope: int = SCOPE) -> None:
        model = Model.of(prog)
        self.types = types or model.types
        self.atoms: dict[str, int] = {}
        self.names: dict[int, str] = {}
        self.scope = scope
        self._tsort: Any = None
        self._quantified: list[Any] = []
        self.functors: set[tuple[str, int]] = set()
        self.cut: dict[tuple[int, int], list[int]] = {}   # ranges analysed in part
        self.named_ints: set[int] = set()
        stack: list[Any] = list(prog.items)
        while stack:
            x = stack.pop()
            if isinstance(x, A.Num) and isinstance(x.value, int):
                self.named_ints.add(x.value)
            elif isinstance(x, A.Call):
                self.functors.add((x.name, len(x.args)))
                stack.extend(x.args)
            elif isinstance(x, (tuple, list)):
                stack.extend(x)
            elif hasattr(x, "__dataclass_fields__") and not isinstance(x, (A.TypeDef, A.Decl)):
                stack.extend(getattr(x, f) for f in x.__dataclass_fields__ if f != "span")
        # atoms get their codes in the order the type definitions list them, so that the
        # same program gives the same values (and counterexamples) on every run
        for it in prog.items:
            if isinstance(it, A.TypeDef) and isinstance(it.body, A.Alternatives):
                for alt in it.body.items:
                    if isinstance(alt, A.TypeName) and alt.name not in self.types.defs:
                        self.code(alt.name)
        self.clauses: dict[Key, list[A.RelRule]] = model.rel_rules
        self.fun_rules: dict[Key, list[A.FunRule]] = model.fun_rules
        self._calling: set[Key] = set()
        self.facts: dict[Key, A.Decl] = {k: dcl for k, dcl in self.types.decls.items()
                                         if dcl.kind in ("percept", "dyn")}
        self.funcs: dict[Key, z3.FuncDeclRef] = {}
        self.axioms: list[z3.BoolRef] = []
        self.recursive = self._recursive()
        self._fresh = itertools.count()
        self._defining: set[Key] = set()

    # ---- values and domains
    def code(self, name: str) -> int:
        c = self.atoms.get(name)
        if c is None:
            c = self.atoms[name] = ATOM_BASE + len(self.atoms)
            self.names[c] = name
        return c

    def value_text(self, v: int) -> str:
        return self.names.get(v, str(v))

    def dom(self, shapes: Shapes) -> Dom:
        vals: set[int] = set()
        real = False
        for s in sorted(shapes, key=repr):
            if s[0] == "a":
                vals.add(self.code(s[1]))
            elif s[0] == "i":
                vals.add(s[1])
            elif s[0] == "range" and s[2] - s[1] < 10_000:
                vals |= set(self.scoped(s[1], s[2]))
            elif s in (INT, NAT) or s == ("float",):
                real = True
            elif s[0] == "s":
                vals.add(self.code(f'"{s[1]}'))
            else:
                # term, constructor terms, lists, strings: any term (a superset of the
                # type's values: the analysis then also considers terms outside it)
                return Dom(None, term=True)
        if real:
            if vals or shapes != NUM and not shapes <= NUM | {NAT}:
                return Dom(None, term=True)      # numbers and atoms: terms
            return Dom(None)
        return Dom(sorted(vals))

    def member(self, v: Any, dom: Dom) -> z3.BoolRef:
        """``v`` is one of the domain's values (as ranges of consecutive codes)."""
        vals = dom.values or []
        if not vals:
            return z3.BoolVal(False)
        runs: list[list[int]] = []
        for x in vals:
            if runs and runs[-1][1] == x - 1:
                runs[-1][1] = x
            else:
                runs.append([x, x])
        return z3.Or([v == a if a == b else z3.And(v >= a, v <= b) for a, b in runs])

    def scoped(self, lo: int, hi: int) -> list[int]:
        """The values of range ``lo..hi`` the analysis ranges over: all of them when there
        are at most :attr:`scope`, else the first ones and those the program names."""
        if hi - lo < self.scope:
            return list(range(lo, hi + 1))
        out = sorted(set(range(lo, lo + self.scope)) |
                     {n for n in self.named_ints if lo <= n <= hi})
        self.cut[(lo, hi)] = out
        return out

    def dom_of(self, t: A.TypeExpr) -> Dom:
        return self.dom(self.types.expand(t))

    def fresh(self, name: str, dom: Dom) -> tuple[Any, z3.BoolRef]:
        n = f"{name}#{next(self._fresh)}"
        if dom.term:
            return z3.Const(n, self.tsort()), z3.BoolVal(True)
        if dom.values is None:
            return z3.Real(n), z3.BoolVal(True)
        v = z3.Int(n)
        return v, self.member(v, dom)

    # ---- relations as functions
    def _recursive(self) -> set[Key]:
        graph: dict[Key, set[Key]] = {}
        for k, cls in self.clauses.items():
            out: set[Key] = set()
            for c in cls:
                for atom in A.condition_atoms(c.body) if c.body is not None else []:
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

    def _sort(self, dom: Dom) -> z3.SortRef:
        return z3.IntSort() if dom.finite else self.tsort() if dom.term else z3.RealSort()

    # ---- terms as values of one datatype
    def tsort(self) -> Any:
        """The datatype of terms: atoms (by code), numbers, lists and a constructor for
        every name/arity the program uses as a term."""
        if self._tsort is None:
            t = z3.Datatype("Term")
            t.declare("atom", ("code", z3.IntSort()))
            t.declare("num", ("val", z3.RealSort()))
            t.declare("nil")
            t.declare("cons", ("hd", t), ("tl", t))
            for name, n in sorted(self.functors):
                t.declare(f"{name}/{n}", *[(f"{name}/{n}#{i}", t) for i in range(n)])
            self._tsort = t.create()
        return self._tsort

    def is_term(self, v: Any) -> bool:
        # (the datatype of terms is the only datatype the encoding makes)
        return not isinstance(v, SList) and self._tsort is not None and \
            v.sort_kind() == z3.Z3_DATATYPE_SORT

    def to_term(self, v: Any) -> Any:
        """A value of any sort as a term."""
        T = self.tsort()
        if isinstance(v, SList):
            out = T.nil if v.tail is None else self.to_term(v.tail)
            for x in reversed(v.items):
                out = T.cons(self.to_term(x), out)
            return out
        if v.sort_kind() == z3.Z3_DATATYPE_SORT:
            return v
        if v.is_int():
            if z3.is_int_value(v):
                c = v.as_long()
                return T.atom(c) if c >= ATOM_BASE else T.num(z3.RealVal(c))
            return z3.If(v >= ATOM_BASE, T.atom(v), T.num(z3.ToReal(v)))
        return T.num(v)

    def constructor(self, name: str, n: int) -> Any:
        T = self.tsort()
        for i in range(T.num_constructors()):
            if T.constructor(i).name() == f"{name}/{n}":
                return T.constructor(i), T.recognizer(i), [T.accessor(i, k) for k in range(n)]
        return None

    def term_text(self, v: Any) -> str:
        """A term value of a model as the program would write it."""
        T = self.tsort()
        d = v.decl().name()
        if d == "atom":
            c = v.arg(0)
            return self.value_text(c.as_long()) if z3.is_int_value(c) else "_"
        if d == "num":
            return str(v.arg(0))
        if d in ("nil", "cons"):
            items: list[str] = []
            while v.decl().name() == "cons" and len(items) < 50:
                items.append(self.term_text(v.arg(0)))
                v = v.arg(1)
            tail = "" if v.decl().name() == "nil" else f", ..{self.term_text(v)}"
            return "[" + ", ".join(items) + tail + "]"
        if "/" in d and v.num_args() == int(d.rsplit("/", 1)[1]):
            name = d.rsplit("/", 1)[0]
            args = ", ".join(self.term_text(v.arg(i)) for i in range(v.num_args()))
            return f"{name}({args})" if v.num_args() else name
        del T
        return "_"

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

    # ---- terms
    def _bound_term(self, e: Any, env: dict[str, Sym]) -> bool:
        return not any(isinstance(v, A.Var) and (v.name == "_" or v.name not in env)
                       for v in A.variables(e))

    def term(self, e: Any, env: dict[str, Sym], dom: Dom | None) -> Sym:
        if isinstance(e, A.Var):
            if e.name in env:
                return env[e.name]
            raise Unsupported(f"its guards use `{e.name}` before anything gives it a value")
        if isinstance(e, A.Atom):
            return z3.IntVal(self.code(e.name))
        if isinstance(e, A.Num):
            return z3.IntVal(e.value) if isinstance(e.value, int) else z3.RealVal(e.value)
        if isinstance(e, A.ListExpr):
            items = [self.term(x, env, None) for x in e.items]
            tail = self.term(e.tail, env, None) if e.tail is not None else None
            if isinstance(tail, SList):
                return SList(items + tail.items, tail.tail)
            return SList(items, tail)
        if isinstance(e, A.BinOp) and e.op in ("+", "-", "*", "/"):
            a, b = self.term(e.left, env, None), self.term(e.right, env, None)
            if isinstance(a, SList) or isinstance(b, SList):
                raise Unsupported("its guards do arithmetic on a list")
            return {"+": a + b, "-": a - b, "*": a * b, "/": a / b}[e.op]
        if isinstance(e, A.Neg):
            a = self.term(e.operand, env, None)
            if isinstance(a, SList):
                raise Unsupported("its guards do arithmetic on a list")
            return -a
        if isinstance(e, A.Str):
            return z3.IntVal(self.code(f'"{e.value}'))     # strings: compared for equality
        if isinstance(e, A.GlobalRef):
            return z3.Real(f"${e.name}")                   # a global number: any value
        if isinstance(e, A.Call):
            if key_of(e) in self.fun_rules or key_of(e) in _FUNCTIONS:
                return self.fun_call(e, env)
            got = self.constructor(e.name, len(e.args))
            assert got is not None
            return got[0](*[self.to_term(self.term(a, env, None)) for a in e.args])
        raise Unsupported(f"its guards use {_TERM_WORDS.get(type(e).__name__, 'a kind of term')}, "
                          "which the analysis does not model")

    def fun_call(self, e: A.Call, env: dict[str, Sym]) -> Sym:
        """A function call: a built-in (abs, min, max) or the program's own function, its
        rules tried in order (the first whose head matches and guard holds gives the
        result; where none does, the value is left open)."""
        key = key_of(e)
        if key in self.fun_rules:
            if key in self._calling:
                raise Unsupported(f"function {e.name} calls itself (the analysis does not unfold "
                                  "recursive functions)")
            decl = self.types.decls.get(key)
            args = [self.term(a, env, None) for a in e.args]
            res_dom = self.dom_of(decl.result) if decl is not None and decl.result else None
            if res_dom is None:
                raise Unsupported(f"function {e.name} has no declared result type")
            out, ok = self.fresh(f"{e.name}()", res_dom)
            self._calling.add(key)
            try:
                for fr in reversed(self.fun_rules[key]):
                    local: dict[str, Sym] = {}
                    heads = fr.head.args if isinstance(fr.head, A.Call) else ()
                    conds = [self.bind(h, v, local) for h, v in zip(heads, args)]
                    if fr.guard is not None:
                        conds.append(self.cond(fr.guard, local, -1))
                    val = self.term(fr.result, local, None)
                    if isinstance(val, SList) or isinstance(out, SList):
                        raise Unsupported(f"function {e.name} returns a list")
                    if val.sort_kind() != out.sort_kind():
                        val = z3.ToReal(val) if val.is_int() else val
                        out = z3.ToReal(out) if out.is_int() else out
                    out = z3.If(z3.And(*conds), val, out)
            finally:
                self._calling.discard(key)
            if not z3.is_true(ok):
                self.axioms.append(ok)
            return out
        args2 = [self.term(a, env, None) for a in e.args]
        if any(isinstance(a, SList) for a in args2):
            raise Unsupported(f"its guards apply {e.name} to a list")
        xs = [a for a in args2 if not isinstance(a, SList)]
        if key == ("abs", 1):
            return z3.If(xs[0] >= 0, xs[0], -xs[0])
        if key in (("min", 2), ("max", 2)):
            a, b = xs
            if a.sort_kind() != b.sort_kind():
                a, b = (z3.ToReal(a) if a.is_int() else a), (z3.ToReal(b) if b.is_int() else b)
            return z3.If(a <= b, a, b) if e.name == "min" else z3.If(a >= b, a, b)
        raise Unsupported(f"its guards use the function {e.name}/{len(e.args)}, which the "
                          "analysis does not model")

    def bind(self, e: Any, value: Sym, env: dict[str, Sym]) -> z3.BoolRef:
        """Match pattern ``e`` (which may hold unbound variables) against ``value``."""
        if isinstance(e, A.Var):
            if e.name == "_":
                return z3.BoolVal(True)
            if e.name in env:
                return self.unify(env[e.name], value, env)
            env[e.name] = value
            return z3.BoolVal(True)
        if self.is_term(value) and isinstance(e, (A.ListExpr, A.Call)) and \
                not self._bound_term(e, env):
            return self._bind_term(e, value, env)
        if isinstance(e, A.ListExpr):
            if not isinstance(value, SList):
                return z3.BoolVal(False)
            n = len(e.items)
            if len(value.items) < n:
                if value.tail is None:
                    return z3.BoolVal(False)
                raise Unsupported("its guards take apart a list whose length is not known")
            conds = [self.bind(x, v, env) for x, v in zip(e.items, value.items)]
            rest = SList(value.items[n:], value.tail)
            if e.tail is None:
                if rest.items or rest.tail is not None:
                    return z3.BoolVal(False)
            else:
                conds.append(self.bind(e.tail, rest, env))
            return z3.And(conds) if conds else z3.BoolVal(True)
        return self.unify(self.term(e, env, None), value, env)

    def _bind_term(self, e: A.ListExpr | A.Call, value: Any, env: dict[str, Sym]
                   ) -> z3.BoolRef:
        """Match a list or constructor pattern against a term value."""
        T = self.tsort()
        conds: list[z3.BoolRef] = []
        if isinstance(e, A.ListExpr):
            cur = value
            for item in e.items:
                conds.append(T.is_cons(cur))
                conds.append(self.bind(item, T.hd(cur), env))
                cur = T.tl(cur)
            conds.append(T.is_nil(cur) if e.tail is None else self.bind(e.tail, cur, env))
            return z3.And(conds)
        if key_of(e) in self.fun_rules or key_of(e) in _FUNCTIONS:
            raise Unsupported(f"its guards match a term against a call of function {e.name}")
        got = self.constructor(e.name, len(e.args))
        assert got is not None
        _, test, parts = got
        conds.append(test(value))
        for a, acc in zip(e.args, parts):
            conds.append(self.bind(a, acc(value), env))
        return z3.And(conds)

    def unify(self, a: Sym, b: Sym, env: dict[str, Sym]) -> z3.BoolRef:
        if self.is_term(a) or self.is_term(b):
            return self.to_term(a) == self.to_term(b)
        if isinstance(a, SList) or isinstance(b, SList):
            if not (isinstance(a, SList) and isinstance(b, SList)):
                return z3.BoolVal(False)
            if a.tail is not None or b.tail is not None:
                raise Unsupported("its guards take apart a list whose length is not known")
            if len(a.items) != len(b.items):
                return z3.BoolVal(False)
            return z3.And([self.unify(x, y, env) for x, y in zip(a.items, b.items)]) \
                if a.items else z3.BoolVal(True)
        if a.sort_kind() != b.sort_kind():
            a, b = z3.ToReal(a) if a.is_int() else a, z3.ToReal(b) if b.is_int() else b
        return a == b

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
            for x in A.condition_atoms(c) if not isinstance(c, (A.Call, A.Atom)) else [c]:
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

    def atom(self, c: Any, env: dict[str, Sym], pol: int, depth: int, rec: Any,
             context: list[Any]) -> z3.BoolRef:
        if isinstance(c, A.Not) or (isinstance(c, A.Call) and c.name == "not"
                                    and len(c.args) == 1):
            inner = c.cond if isinstance(c, A.Not) else c.args[0]
            return z3.Not(self.cond(inner, dict(env), -1, depth, rec))
        if isinstance(c, A.Once) or (isinstance(c, A.Call) and c.name == "once"):
            inner = c.cond if isinstance(c, A.Once) else c.args[0]
            return self.cond(inner, env, pol, depth, rec)
        if isinstance(c, A.Conj):
            return self.cond(c, env, pol, depth, rec)
        if isinstance(c, (A.NotExists, A.Forall)) or type(c).__name__ == "Exists":
            # variables local to the condition: a scope of their own
            own = {v.name for v in c.vars}
            scope: dict[str, Sym] = {k: v for k, v in env.items() if k not in own}
            if isinstance(c, A.NotExists):
                return z3.Not(self.cond(c.cond, scope, -1, depth, rec))
            if isinstance(c, A.Forall):          # no X with C1 and not C2
                return z3.Not(self.cond(A.Conj((c.cond, A.Not(c.then, c.span)), c.span),
                                        scope, -1, depth, rec))
            return self.cond(c.cond, scope, pol, depth, rec)
        if isinstance(c, A.Compare) and c.op == "in":
            return self.list_builtin(A.Call("member", (c.left, c.right), c.span), env)
        if isinstance(c, A.Compare):
            return self.compare(c, env, pol, context)
        if isinstance(c, A.Atom) and c.name in ("true", "false"):
            return z3.BoolVal(c.name == "true")
        if isinstance(c, (A.Call, A.Atom)):
            return self.call(c, env, pol, depth, rec, context)
        raise Unsupported(f"its guards use {_COND_WORDS.get(type(c).__name__, 'a kind of condition')}, "
                          "which the analysis does not model")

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
    "Exists": "an `exists` condition", "PatternMatch": "a `=?` pattern match",
    "QueryAt": "a query of another agent (`query_at`)", "Apply": "a call of a variable",
    "Var": "a variable as a condition", "Comprehension": "a list comprehension",
}
_TERM_WORDS = {
    "TupleExpr": "a tuple", "GlobalRef": "a $global", "Handle": "an agent address",
    "Comprehension": "a list comprehension", "BinOp": "a list or string operation",
    "SetExpr": "a set", "SetComprehension": "a set comprehension",
    "UnOp": "`#` or another prefix operator", "Apply": "a call of a variable",
}


_FUNCTIONS = {("abs", 1), ("min", 2), ("max", 2), ("sqrt", 1), ("exp", 1), ("log", 1),
              ("sin", 1), ("cos", 1), ("tan", 1), ("atan2", 2), ("round", 1), ("floor", 1),
              ("ceiling", 1), ("truncate", 1), ("float", 1)}


class _Anon(Exception):
    def __init__(self, index: int, dom: Dom) -> None:
        self.index = index
        self.dom = dom
