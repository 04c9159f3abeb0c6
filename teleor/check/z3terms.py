"""Values, domains and terms of the guard encoding (:mod:`teleor.check.guards`).

Every atom and integer of the program's finite types is one Z3 integer (integers stand
for themselves, atoms get codes of their own, from :data:`ATOM_BASE` up), ``num``
positions are Z3 reals, and a position that may hold any term is a value of one Z3
datatype of terms (atoms, numbers, lists and a constructor for every name/arity the
program uses).  A list of known length is a :class:`SList` of values.  Anything outside
this fragment raises :class:`Unsupported`.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field
from typing import Any, Union, assert_never

import z3

from teleor.lang import ast as A
from teleor.model import BUILTINS, INT, NAT, NUM, Key, Model, Shapes, Types, key_of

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



class TermEncoder:
    """Values, domains and terms as Z3 expressions (the base of :class:`Encoder`, which adds
    relations and conditions)."""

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

    # ---- terms
    def _bound_term(self, e: Any, env: dict[str, Sym]) -> bool:
        return not any(isinstance(v, A.Var) and (v.name == "_" or v.name not in env)
                       for v in A.variables(e))

    def term(self, e: A.Expr, env: dict[str, Sym], dom: Dom | None) -> Sym:
        match e:
            case A.Var():
                if e.name in env:
                    return env[e.name]
                raise Unsupported(f"its guards use `{e.name}` before anything gives it a value")
            case A.Atom():
                return z3.IntVal(self.code(e.name))
            case A.Num():
                return z3.IntVal(e.value) if isinstance(e.value, int) else z3.RealVal(e.value)
            case A.ListExpr():
                items = [self.term(x, env, None) for x in e.items]
                tail = self.term(e.tail, env, None) if e.tail is not None else None
                if isinstance(tail, SList):
                    return SList(items + tail.items, tail.tail)
                return SList(items, tail)
            case A.BinOp() if e.op in ("+", "-", "*", "/"):
                a, b = self.term(e.left, env, None), self.term(e.right, env, None)
                if isinstance(a, SList) or isinstance(b, SList):
                    raise Unsupported("its guards do arithmetic on a list")
                return {"+": a + b, "-": a - b, "*": a * b, "/": a / b}[e.op]
            case A.Neg():
                x = self.term(e.operand, env, None)
                if isinstance(x, SList):
                    raise Unsupported("its guards do arithmetic on a list")
                return -x
            case A.Str():
                return z3.IntVal(self.code(f'"{e.value}'))     # strings: compared for equality
            case A.GlobalRef():
                return z3.Real(f"${e.name}")                   # a global number: any value
            case A.Call():
                if key_of(e) in self.fun_rules or BUILTINS.is_function(key_of(e)):
                    return self.fun_call(e, env)
                got = self.constructor(e.name, len(e.args))
                assert got is not None
                return got[0](*[self.to_term(self.term(a, env, None)) for a in e.args])
            case (A.BinOp() | A.TupleExpr() | A.Handle() | A.Comprehension() | A.SetExpr()
                  | A.SetComprehension() | A.UnOp() | A.Apply()):
                raise Unsupported(f"its guards use {_TERM_WORDS[type(e).__name__]}, which the "
                                  "analysis does not model")
            case _:
                assert_never(e)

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
        if key_of(e) in self.fun_rules or BUILTINS.is_function(key_of(e)):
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


    def cond(self, c: Any, env: dict[str, Sym], pol: int, depth: int = 0,
             rec: Any = None) -> z3.BoolRef:
        """A condition as a formula (the encoding of conditions is :class:`Encoder`'s; a
        function's guard needs it)."""
        raise NotImplementedError


_TERM_WORDS = {
    "TupleExpr": "a tuple", "Handle": "an agent address",
    "Comprehension": "a list comprehension", "BinOp": "a list or string operation",
    "SetExpr": "a set", "SetComprehension": "a set comprehension",
    "UnOp": "`#` or another prefix operator", "Apply": "a call of a variable",
}

