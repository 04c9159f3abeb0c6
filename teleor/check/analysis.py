"""Z3 analysis of each procedure's guards: universality, dead rules, regression.

For every procedure, over every call its declaration allows (each parameter a value of
its type; a list parameter at each length up to :data:`MAX_LIST`) and every belief state
the declared types allow:

* **universality** -- some rule fires.  A parameter choice and belief state where no
  guard holds is a ``not-universal`` warning showing that state.  Calls that no rule head
  matches (a head ``p([X, ..Xs])`` called with ``[]``) are left out: no rule is meant for
  them.
* **dead rules** -- a rule whose guard holds only where an earlier one does never fires:
  ``dead-rule``.
* **regression** -- for a rule whose action is a procedure call, when the callee's goal
  (its first guard, for the call's arguments, if that rule is a goal ``G ~> ()``) holds
  together with the rule's guard, an earlier rule of the caller should hold: that is how
  the caller moves on.  A state
  where none does is a ``no-regression`` warning showing it.

Every query has a time limit; a query that runs out of it is reported as
``inconclusive``, and the check goes on.  Procedures outside the encoded fragment
(:mod:`teleor.check.guards`) are listed as not analysed.
"""

from __future__ import annotations

import itertools
import time
from dataclasses import dataclass, field
from typing import Any

import z3

from teleor import diagnostics as d
from teleor.check.guards import ATOM_BASE, SCOPE, Dom, Encoder, SList, Sym, Unsupported
from teleor.check.solver import TIMEOUT_MS, Z3
from teleor.check.types import expr_text
from teleor.check.world import World
from teleor.diagnostics import Diagnostic
from teleor.lang import ast as A
from teleor.model import Model, Types, key_of, rhs_items

MAX_LIST = 3
MIN_RLIMIT = 4_000_000      # Z3 resource limit of the search for a small counterexample
                            # (a count of steps, not a time: the same on every machine)


@dataclass
class Report:
    diagnostics: list[Diagnostic] = field(default_factory=list)
    analysed: list[str] = field(default_factory=list)
    skipped: dict[str, str] = field(default_factory=dict)
    queries: int = 0
    seconds: float = 0.0
    constraints: int = 0                 # world constraints assumed

    scope: list[str] = field(default_factory=list)   # ranges analysed in part

    def summary(self) -> str:
        """One line: procedures analysed and skipped (why), queries, what was assumed."""
        n = len(self.analysed) + len(self.skipped)
        extra = [f"{self.queries} quer{'ies' if self.queries != 1 else 'y'}"]
        if self.constraints:
            extra.append(f"{self.constraints} world constraint"
                         f"{'s' if self.constraints != 1 else ''} assumed")
        extra += self.scope
        line = (f"guards of {len(self.analysed)} of {n} procedure{'s' if n != 1 else ''} "
                f"analysed with Z3 ({', '.join(extra)})")
        if self.skipped:
            line += f"; {len(self.skipped)} not analysed: " + "; ".join(
                f"{name}, as {why}" for name, why in self.skipped.items())
        return line

    def to_json(self) -> dict[str, object]:
        return {"analysed": self.analysed, "skipped": self.skipped, "queries": self.queries,
                "constraints": self.constraints, "scope": self.scope,
                "seconds": round(self.seconds, 3)}


@dataclass
class _Session:
    """What the procedures of one program share: the encoder, one incremental solver that
    holds the definition axioms made so far, and the procedures by name."""
    enc: Encoder
    procs: dict[tuple[str, int], A.Procedure]
    ctx: Z3
    solver: z3.Solver
    added: int = 0
    callers: dict[tuple[str, int], list[tuple[A.Procedure, int, A.Call | A.Atom]]] = \
        field(default_factory=dict)
    free: set[tuple[str, int]] = field(default_factory=set)   # callable from outside
    computing: set[tuple[str, int]] = field(default_factory=set)


@dataclass
class _Param:
    name: str
    dom: Dom | None          # scalar
    elem: Dom | None = None  # list elements


class _Proc:
    def __init__(self, session: _Session, proc: A.Procedure, decl: A.Decl, file: str,
                 report: Report, timeout_ms: int) -> None:
        self.session = session
        self.enc = session.enc
        self.procs = session.procs
        self.proc = proc
        self.decl = decl
        self.file = file
        self.report = report
        self.timeout = timeout_ms
        self.name = key_of(proc.head)[0]
        self._callers: list[tuple[str, z3.BoolRef]] = []

    # ---- solving
    def _sync(self) -> z3.Solver:
        """The shared solver, with every definition axiom made so far."""
        ax, ses = self.enc.axioms, self.session
        if ses.added < len(ax):
            ses.solver.add(*ax[ses.added:])
            ses.added = len(ax)
        return ses.solver

    def solve(self, formulas: list[z3.BoolRef]) -> tuple[str, z3.ModelRef | None]:
        s = self._sync()
        s.push()
        try:
            s.add(*formulas)
            self.report.queries += 1
            r = s.check()
            if r == z3.sat:
                return "sat", s.model()
            return ("unsat", None) if r == z3.unsat else ("unknown", None)
        finally:
            s.pop()

    def small_model(self, formulas: list[z3.BoolRef], model: z3.ModelRef,
                    params: list[tuple[str, Sym]]) -> z3.ModelRef:
        """The counterexample to show: among the models of ``formulas``, one whose list
        arguments repeat no element (where that is possible), with the fewest percept and
        belief facts, then the smallest values (in the order the types list them), for
        the parameters first.  The search has a step limit rather than a time limit, so
        the same program gives the same counterexample on every run and machine."""
        o = self.session.ctx.optimize(MIN_RLIMIT)
        o.add(*self.enc.axioms)
        o.add(*formulas)
        for _, v in params:
            if isinstance(v, SList) and len(v.items) > 1:
                o.add_soft(z3.Distinct(*v.items), 1, "distinct")
        for atom, rank in self._ground_atoms():
            o.add_soft(z3.Not(atom), 1000 + rank, "facts")
        for _, v in params:
            for x in (v.items if isinstance(v, SList) else [v]):
                if isinstance(x, z3.ArithRef) and x.is_int() and not z3.is_int_value(x):
                    o.minimize(self._rank(x))
        self.report.queries += 1
        if o.check() == z3.sat:
            return o.model()
        return model

    def _rank(self, v: z3.ArithRef) -> z3.ArithRef:
        """A value's place among the values of the program's types (atoms in the order
        the type definitions list them, after the integers)."""
        return z3.If(v >= ATOM_BASE, v - ATOM_BASE + 100_000, v)

    def _ground_atoms(self) -> list[tuple[z3.BoolRef, int]]:
        """Every percept or belief fact over finite types, with the sum of the places of
        its arguments among their type's values (small values first)."""
        out = []
        for key, decl in sorted(self.enc.facts.items()):
            if key not in self.enc.funcs or decl.params is None:
                continue
            doms = [self.enc.dom_of(p.type) for p in decl.params]
            if all(dm.finite for dm in doms):
                f = self.enc.funcs[key]
                for tup in itertools.product(*[dm.values or [] for dm in doms]):
                    rank = sum((dm.values or []).index(v) for v, dm in zip(tup, doms))
                    out.append((f(*[z3.IntVal(v) for v in tup]), rank))
        return out

    def state_text(self, model: z3.ModelRef, params: list[tuple[str, Sym]]) -> str:
        """The parameters and the percept facts that hold in a model."""
        enc = self.enc
        call = []
        for _name, v in params:
            call.append(self._value(model, v))
        facts = []
        for key, decl in sorted(enc.facts.items()):
            if key not in enc.funcs or decl.params is None:
                continue
            doms = [enc.dom_of(p.type) for p in decl.params]
            f = enc.funcs[key]
            if not all(dm.finite for dm in doms):
                facts += self._open_facts(model, key, f)
                continue
            for tup in itertools.product(*[dm.values or [] for dm in doms]):
                if z3.is_true(model.eval(f(*[z3.IntVal(v) for v in tup]), model_completion=True)):
                    facts.append(f"{key[0]}({', '.join(enc.value_text(v) for v in tup)})")
        head = f"{self.name}({', '.join(call)})"
        return f"{head} with {', '.join(facts) if facts else 'no percept facts at all'}"

    def _open_facts(self, model: z3.ModelRef, key: tuple[str, int],
                    f: z3.FuncDeclRef) -> list[str]:
        """The facts of a relation over numbers or terms that hold in a model."""
        interp = model[f]
        if interp is None or not isinstance(interp, z3.FuncInterp):
            return []
        out = []
        entries = interp.as_list()
        for e in entries[:-1]:
            if isinstance(e, list) and z3.is_true(e[-1]):
                out.append(f"{key[0]}({', '.join(self._shown(x) for x in e[:-1])})")
        rest = entries[-1] if entries else None
        if rest is not None and not z3.is_false(rest):
            # a set of facts given by a formula (over numbers): one of them, and say so
            # when there are more
            xs = [z3.Const(f"x{i}", f.domain(i)) for i in range(f.arity())]
            cond = rest if z3.is_true(rest) else z3.substitute_vars(rest, *xs)
            s = self.session.ctx.solver()
            s.add(cond)
            for x in xs:
                if x.is_real():
                    s.add(x >= 0)          # a plain number, where one will do
            if s.check() == z3.sat:
                m = s.model()
                vals = [m.eval(x, model_completion=True) for x in xs]
                text = f"{key[0]}({', '.join(self._shown(v) for v in vals)})"
                s.add(z3.Or([x != v for x, v in zip(xs, vals)]))
                if s.check() != z3.unsat:
                    text += f" (and other {key[0]} facts like it)"
                out.append(text)
        return out

    def _shown(self, val: Any) -> str:
        if z3.is_int_value(val):
            return self.enc.value_text(val.as_long())
        if z3.is_rational_value(val):
            return str(val.as_decimal(3)).rstrip("?")
        if z3.is_algebraic_value(val):
            return str(val.as_decimal(3)).rstrip("?")
        if self.enc.is_term(val):
            return self.enc.term_text(val)
        return str(val)

    def _value(self, model: z3.ModelRef, v: Sym) -> str:
        if isinstance(v, SList):
            return "[" + ", ".join(self._value(model, x) for x in v.items) + "]"
        return self._shown(model.eval(v, model_completion=True))

    # ---- the checks
    def params(self) -> list[_Param]:
        return _params(self.enc, self.proc, self.decl)

    def shapes(self, params: list[_Param]) -> list[tuple[list[tuple[str, Sym]], list[z3.BoolRef]]]:
        return _shapes(self.enc, params)

    # ---- the calls a procedure's callers make
    def context(self, key: tuple[str, int], vals: list[Sym],
                record: list[tuple[str, z3.BoolRef]] | None = None) -> z3.BoolRef:
        """Where procedure ``key`` runs with arguments ``vals``: some rule that calls it
        is active (its guard holds, or its while condition keeps it firing, and no
        earlier rule of the caller holds) and passes these arguments, in a state where
        that caller runs too.  A task_start procedure, and one called from outside (a
        ``trcall`` argument, ``start_task``), runs for any arguments."""
        ses = self.session
        if key in ses.free or key in ses.computing or key not in ses.callers:
            return z3.BoolVal(True)
        ses.computing.add(key)
        try:
            out = []
            for q, i, call in ses.callers[key]:
                try:
                    out.append(self._site(q, i, call, vals))
                    if record is not None:
                        record.append((f"rule {i + 1} of `{key_of(q.head)[0]}`", out[-1]))
                except (Unsupported, _Unbounded):
                    return z3.BoolVal(True)
            return z3.Or(out) if out else z3.BoolVal(False)
        finally:
            ses.computing.discard(key)

    def _called_from(self, model: z3.ModelRef) -> str:
        """Which calling rule makes the call of a counterexample (for a procedure that
        only other procedures call)."""
        for what, f in self._callers:
            if z3.is_true(model.eval(f, model_completion=True)):
                return f", as {what} calls it"
        return ""

    def _site(self, q: A.Procedure, i: int, call: A.Call | A.Atom,
              vals: list[Sym]) -> z3.BoolRef:
        enc = self.enc
        qkey = key_of(q.head)
        qdecl = enc.types.decls.get(qkey)
        if qdecl is None or qdecl.params is None:
            raise _Unbounded()
        r = q.rules[i]
        if r.commit_while is not None:
            raise _Unbounded()            # earlier rules do not pre-empt it
        heads = q.head.args if isinstance(q.head, A.Call) else ()
        alts = []
        for qvals, qdoms in _shapes(enc, _params(enc, q, qdecl)):
            env: dict[str, Sym] = {}
            head_ok = z3.And([enc.bind(h, v, env) for h, (_, v) in zip(heads, qvals)])
            if z3.is_false(z3.simplify(head_ok)):
                continue
            earlier = [z3.Not(enc.cond(q.rules[j].guard, dict(env), -1)) for j in range(i)]
            renv = dict(env)
            parts = [enc.cond(r.guard, renv, +1)]
            for inh in (r.while_, r.until):
                if inh is None:
                    continue
                if inh.min_time is not None:
                    parts.append(z3.BoolVal(True))   # it keeps firing for a while, whatever
                elif inh is r.while_ and inh.cond is not None:
                    parts.append(enc.cond(inh.cond, renv, +1))
                elif inh.cond is not None:
                    parts.append(z3.Not(enc.cond(inh.cond, dict(renv), -1)))
            args = call.args if isinstance(call, A.Call) else ()
            eq = [enc.unify(enc.term(a, renv, None), v, renv) for a, v in zip(args, vals)]
            alts.append(z3.And(*qdoms, head_ok, *earlier, z3.Or(parts), *eq,
                               self.context(qkey, [v for _, v in qvals])))
        return z3.Or(alts) if alts else z3.BoolVal(False)

    def warn(self, code: d.ErrorCode, span: Any, msg: str) -> None:
        self.report.diagnostics.append(Diagnostic.warning(code, span, msg, self.file))

    def run(self) -> None:
        enc = self.enc
        rules = self.proc.rules
        params = self.params()
        head_args = self.proc.head.args if isinstance(self.proc.head, A.Call) else ()
        live = [False] * len(rules)
        undecided = [False] * len(rules)
        universal_done = False
        regress_done: set[int] = set()
        for vals, doms in self.shapes(params):
            env: dict[str, Sym] = {}
            head_ok = z3.And([enc.bind(h, v, env) for h, (_, v) in zip(head_args, vals)])
            if z3.is_false(z3.simplify(head_ok)):
                continue                 # no rule is meant for calls of this shape
            plain = [*doms, head_ok]
            self._callers = []
            base = plain + [self.context(key_of(self.proc.head), [v for _, v in vals],
                                         self._callers)]
            neg = [z3.Not(enc.cond(r.guard, dict(env), -1)) for r in rules]
            if not universal_done:
                res, model = self.solve(base + neg)
                if res == "sat" and model is not None:
                    model = self.small_model(base + neg, model, vals)
                    universal_done = True
                    self.warn(d.NOT_UNIVERSAL, self.proc.head.span,
                              f"no rule of `{self.name}` fires for "
                              f"{self.state_text(model, vals)}{self._called_from(model)}")
                elif res == "unknown":
                    universal_done = True
                    self.inconclusive(self.proc.head.span, "universality")
            for i, r in enumerate(rules):
                pos_env = dict(env)
                g = enc.cond(r.guard, pos_env, +1)
                if not live[i]:
                    res, _ = self.solve(plain + [g] + neg[:i])
                    if res == "sat":
                        live[i] = True
                    elif res == "unknown":
                        undecided[i] = True
                if i in regress_done:
                    continue
                call = self._single_call(r)
                if call is None or i == 0 or z3.is_false(z3.simplify(g)):
                    continue
                goal = self._callee_goal(call, pos_env)
                if goal is None:
                    continue
                res, model = self.solve(base + [g, goal] + neg[:i])
                if res == "sat" and model is not None:
                    model = self.small_model(base + [g, goal] + neg[:i], model, vals)
                    regress_done.add(i)
                    self.warn(d.NO_REGRESSION, r.span,
                              f"when `{expr_text(call)}` achieves its goal, no earlier rule "
                              f"of `{self.name}` holds, e.g. {self.state_text(model, vals)}"
                              f"{self._called_from(model)}")
                elif res == "unknown":
                    regress_done.add(i)
                    self.inconclusive(r.span, f"regression of rule {i + 1}")
        for i, r in enumerate(rules):
            if not live[i] and not undecided[i]:
                why = ("its guard can never hold" if i == 0 else
                       "wherever its guard holds, an earlier rule's guard holds too")
                self.warn(d.DEAD_RULE, r.span, f"rule {i + 1} of `{self.name}` never fires: {why}")
            elif not live[i]:
                self.inconclusive(r.span, f"whether rule {i + 1} can fire")

    def inconclusive(self, span: Any, what: str) -> None:
        self.warn(d.INCONCLUSIVE, span, f"{what} of `{self.name}`: Z3 could not decide it "
                                        f"within {self.timeout} ms (inconclusive)")

    def _single_call(self, r: A.TRRule) -> A.Call | A.Atom | None:
        if isinstance(r.rhs, A.Actions) and len(r.rhs.items) == 1:
            x = r.rhs.items[0]
            if isinstance(x, (A.Call, A.Atom)) and key_of(x) in self.procs:
                return x
        return None

    def _callee_goal(self, call: A.Call | A.Atom, env: dict[str, Sym]) -> z3.BoolRef | None:
        callee = self.procs[key_of(call)]
        if not callee.rules or not _is_goal_rule(callee.rules[0]):
            return None               # no goal rule (`G ~> ()`): nothing to achieve
        args = call.args if isinstance(call, A.Call) else ()
        vals = [self.enc.term(a, env, None) for a in args]
        cenv: dict[str, Sym] = {}
        heads = callee.head.args if isinstance(callee.head, A.Call) else ()
        match = z3.And([self.enc.bind(h, v, cenv) for h, v in zip(heads, vals)])
        if z3.is_false(z3.simplify(match)):
            return None               # the callee has no rule for this call
        return z3.And(match, self.enc.cond(callee.rules[0].guard, cenv, +1))


class _Unbounded(Exception):
    """A call site that constrains nothing about its callee's arguments."""


def _params(enc: Encoder, proc: A.Procedure, decl: A.Decl) -> list[_Param]:
    assert decl.params is not None
    out = []
    for p, a in zip(decl.params, proc.head.args if isinstance(proc.head, A.Call) else ()):
        t = p.type
        name = a.name if isinstance(a, A.Var) else expr_text(a)
        if isinstance(t, A.TypeApp) and t.name == "list" and len(t.args) == 1:
            elem = enc.dom_of(t.args[0])
            if not elem.finite:
                raise Unsupported(f"its parameter {name} is a list of numbers (list parameters are analysed element by element over listed values)")
            out.append(_Param(name, None, elem))
        else:
            out.append(_Param(name, enc.dom_of(t)))
    return out


def _shapes(enc: Encoder, params: list[_Param]
            ) -> list[tuple[list[tuple[str, Sym]], list[z3.BoolRef]]]:
    """Symbolic parameter values, one set per combination of list lengths."""
    lists = [p for p in params if p.elem is not None]
    out = []
    for lengths in itertools.product(range(MAX_LIST + 1), repeat=len(lists)):
        vals: list[tuple[str, Sym]] = []
        doms: list[z3.BoolRef] = []
        it = iter(lengths)
        for p in params:
            if p.elem is not None:
                items: list[Sym] = []
                for k in range(next(it)):
                    v, ok = enc.fresh(f"{p.name}{k}", p.elem)
                    items.append(v)
                    doms.append(ok)
                vals.append((p.name, SList(items)))
            else:
                assert p.dom is not None
                v, ok = enc.fresh(p.name, p.dom)
                vals.append((p.name, v))
                doms.append(ok)
        out.append((vals, doms))
    return out


def _call_graph(session: _Session, types: Types, prog: A.Program) -> None:
    """Who calls each procedure, and which procedures run for any arguments."""
    meta = False
    for key, proc in session.procs.items():
        for i, r in enumerate(proc.rules):
            for x in rhs_items(r):
                if isinstance(x, A.Var):
                    meta = True           # a rule that calls whatever it is given
                elif isinstance(x, (A.Call, A.Atom)) and key_of(x) in session.procs:
                    session.callers.setdefault(key_of(x), []).append((proc, i, x))
    stack: list[Any] = list(prog.items)
    while stack and not meta:
        x = stack.pop()
        if isinstance(x, A.Call) and x.name in ("start_task", "start_named_task"):
            meta = True
        elif isinstance(x, (tuple, list)):
            stack.extend(x)
        elif hasattr(x, "__dataclass_fields__") and not isinstance(x, A.Decl):
            stack.extend(getattr(x, f) for f in x.__dataclass_fields__ if f != "span")
    for key in session.procs:
        decl = types.decls.get(key)
        if meta or decl is None or decl.kind == "tel_start":
            session.free.add(key)
        elif decl.params is not None and any(
                isinstance(p.type, A.TypeName) and p.type.name in ("trcall", "tel_term")
                for d2 in types.decls.values() if d2.kind == "tel_start" and d2.params
                for p in d2.params):
            session.free.add(key)


def _is_goal_rule(r: A.TRRule) -> bool:
    return isinstance(r.rhs, A.Actions) and not r.rhs.items


def analyse(prog: A.Program, file: str, timeout_ms: int = TIMEOUT_MS,
            world: World | None = None, scope: int = SCOPE,
            model: Model | None = None) -> Report:
    """Analyse every procedure's guards, assuming the world constraints ``world``; an
    integer range of more than ``scope`` values ranges over its first ``scope`` values
    and those the program names (the summary says so).  Every solver has the time limit
    ``timeout_ms`` (the one Z3 context of the check, :mod:`teleor.check.solver`)."""
    t0 = time.perf_counter()
    report = Report()
    ctx = Z3(True, timeout_ms)
    if world is not None and world.helpers:
        prog = A.Program(tuple(prog.items) + tuple(world.helpers), prog.comments, prog.path)
        model = None                      # (the helpers are part of what is analysed)
    model = model if model is not None else Model.of(prog)
    types = model.types
    enc = Encoder(prog, types, scope)
    procs = dict(model.procedures)
    session = _Session(enc, procs, ctx, ctx.solver())
    _call_graph(session, types, prog)
    if world is not None and world.constraints:
        if not _assume(enc, world, report, ctx):
            for key in procs:
                report.skipped[f"{key[0]}/{key[1]}"] = ("the world constraints contradict "
                                                        "each other")
            report.seconds = time.perf_counter() - t0
            return report
    for key, proc in procs.items():
        decl = types.decls.get(key)
        name = f"{key[0]}/{key[1]}"
        if decl is None or decl.params is None:
            report.skipped[name] = "it has no type declaration"
            continue
        found = Report()
        try:
            _Proc(session, proc, decl, file, found, timeout_ms).run()
            report.analysed.append(name)
            report.diagnostics += found.diagnostics
        except Unsupported as err:
            report.skipped[name] = str(err)
        except z3.Z3Exception as err:
            report.skipped[name] = f"Z3 could not take it ({err})"
        except (RecursionError, ValueError, TypeError, AttributeError, KeyError,
                IndexError, AssertionError) as err:
            # a fault of the analysis, not of the program: said, never a traceback
            report.skipped[name] = (f"the analysis failed on it ({type(err).__name__}: "
                                    f"{err}); please report this")
        report.queries += found.queries
    for (lo, hi), vals in sorted(enc.cut.items()):
        names = [n for n, td in types.defs.items() if isinstance(td.body, A.Range)
                 and (td.body.lo, td.body.hi) == (lo, hi)]
        report.scope.append(f"{' and '.join(names) or f'{lo}..{hi}'} over {_ints(vals)} of "
                            f"{lo}..{hi}")
    report.seconds = time.perf_counter() - t0
    return report


def _ints(vals: list[int]) -> str:
    """``1..5`` or ``1..5 and 8``."""
    runs: list[list[int]] = []
    for v in vals:
        if runs and runs[-1][1] == v - 1:
            runs[-1][1] = v
        else:
            runs.append([v, v])
    return " and ".join(f"{a}..{b}" if b > a else str(a) for a, b in runs)


def _assume(enc: Encoder, world: World, report: Report, ctx: Z3) -> bool:
    """Add the world constraints to the axioms every query assumes; ``False`` (and an
    error at the constraints at fault) when no belief state satisfies them all."""
    file = world.path or "<constraints>"
    lits: list[tuple[z3.BoolRef, Any]] = []
    for k, c in enumerate(world.constraints):
        try:
            f = z3.Not(enc.cond(c.cond, {}, -1))
        except (Unsupported, z3.Z3Exception, RecursionError, ValueError, TypeError,
                AttributeError, KeyError, IndexError, AssertionError) as err:
            report.diagnostics.append(Diagnostic.warning(
                d.BAD_CONSTRAINT, c.span, f"the guard analysis cannot use this constraint: "
                f"{str(err).replace('its guards ', 'it ')}", file))
            continue
        lits.append((z3.Bool(f"constraint#{k}"), (c, f)))
    s = ctx.solver()
    s.add(*enc.axioms)
    for lit, (_, f) in lits:
        s.add(z3.Implies(lit, f))
    report.queries += 1
    res = s.check(*[lit for lit, _ in lits])
    if res == z3.unsat:
        core = {str(x) for x in s.unsat_core()}
        bad = [c for lit, (c, _) in lits if str(lit) in core]
        last = bad[-1]
        others = [f"line {c.span.line + 1}" for c in bad[:-1]]
        why = (f"together with the constraint{'s' if len(others) > 1 else ''} at "
               f"{', '.join(others)}" if others else "on its own")
        report.diagnostics.append(Diagnostic.error(
            d.CONTRADICTORY_CONSTRAINT, last.span,
            f"no belief state satisfies `{last.text}` {why}, given the program's types and "
            "facts: the constraints contradict each other", file))
        return False
    for _, (_, f) in lits:
        enc.axioms.append(f)
    report.constraints = len(lits)
    return True
