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
from teleor.check.guards import Dom, Encoder, SList, Sym, Unsupported
from teleor.check.symbols import key_of
from teleor.check.types import Types, expr_text
from teleor.diagnostics import Diagnostic
from teleor.lang import ast as A

MAX_LIST = 3
TIMEOUT_MS = 2000


@dataclass
class Report:
    diagnostics: list[Diagnostic] = field(default_factory=list)
    analysed: list[str] = field(default_factory=list)
    skipped: dict[str, str] = field(default_factory=dict)
    queries: int = 0
    seconds: float = 0.0


@dataclass
class _Session:
    """What the procedures of one program share: the encoder, one incremental solver that
    holds the definition axioms made so far, and the procedures by name."""
    enc: Encoder
    procs: dict[tuple[str, int], A.Procedure]
    solver: z3.Solver = field(default_factory=z3.Solver)
    added: int = 0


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

    def small_model(self, formulas: list[z3.BoolRef], model: z3.ModelRef) -> z3.ModelRef:
        """A model of ``formulas`` with fewer percept facts: the facts false in ``model``
        stay false, and as many of the true ones as Z3 can drop in the time limit go."""
        atoms = self._ground_atoms()
        true = [a for a in atoms if z3.is_true(model.eval(a, model_completion=True))]
        if len(true) <= 1:
            return model
        o = z3.Optimize()
        o.set("timeout", max(200, self.timeout // 2))
        o.add(*self.enc.axioms)
        o.add(*formulas)
        o.add(*[z3.Not(a) for a in atoms if not z3.is_true(model.eval(a, model_completion=True))])
        for a in true:
            o.add_soft(z3.Not(a))
        self.report.queries += 1
        return o.model() if o.check() == z3.sat else model

    def _ground_atoms(self) -> list[z3.BoolRef]:
        out = []
        for key, decl in sorted(self.enc.facts.items()):
            if key not in self.enc.funcs or decl.params is None:
                continue
            doms = [self.enc.dom_of(p.type) for p in decl.params]
            if all(dm.finite for dm in doms):
                f = self.enc.funcs[key]
                out += [f(*[z3.IntVal(v) for v in tup])
                        for tup in itertools.product(*[dm.values or [] for dm in doms])]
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
            if not all(dm.finite for dm in doms):
                continue
            f = enc.funcs[key]
            for tup in itertools.product(*[dm.values or [] for dm in doms]):
                if z3.is_true(model.eval(f(*[z3.IntVal(v) for v in tup]), model_completion=True)):
                    facts.append(f"{key[0]}({', '.join(enc.value_text(v) for v in tup)})")
        head = f"{self.name}({', '.join(call)})"
        return f"{head} with {', '.join(facts) if facts else 'no percept facts at all'}"

    def _value(self, model: z3.ModelRef, v: Sym) -> str:
        if isinstance(v, SList):
            return "[" + ", ".join(self._value(model, x) for x in v.items) + "]"
        val = model.eval(v, model_completion=True)
        if z3.is_int_value(val):
            return self.enc.value_text(val.as_long())
        return str(val)

    # ---- the checks
    def params(self) -> list[_Param]:
        assert self.decl.params is not None
        out = []
        for p, a in zip(self.decl.params, self.proc.head.args
                        if isinstance(self.proc.head, A.Call) else ()):
            t = p.type
            name = a.name if isinstance(a, A.Var) else expr_text(a)
            if isinstance(t, A.TypeApp) and t.name == "list" and len(t.args) == 1:
                elem = self.enc.dom_of(t.args[0])
                if not elem.finite:
                    raise Unsupported(f"parameter {name} is a list of numbers")
                out.append(_Param(name, None, elem))
            else:
                out.append(_Param(name, self.enc.dom_of(t)))
        return out

    def shapes(self, params: list[_Param]) -> list[tuple[list[tuple[str, Sym]], list[z3.BoolRef]]]:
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
                        v, ok = self.enc.fresh(f"{p.name}{k}", p.elem)
                        items.append(v)
                        doms.append(ok)
                    vals.append((p.name, SList(items)))
                else:
                    assert p.dom is not None
                    v, ok = self.enc.fresh(p.name, p.dom)
                    vals.append((p.name, v))
                    doms.append(ok)
            out.append((vals, doms))
        return out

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
            base = [*doms, head_ok]
            neg = [z3.Not(enc.cond(r.guard, dict(env), -1)) for r in rules]
            if not universal_done:
                res, model = self.solve(base + neg)
                if res == "sat" and model is not None:
                    model = self.small_model(base + neg, model)
                    universal_done = True
                    self.warn(d.NOT_UNIVERSAL, self.proc.head.span,
                              f"no rule of `{self.name}` fires for "
                              f"{self.state_text(model, vals)}")
                elif res == "unknown":
                    universal_done = True
                    self.inconclusive(self.proc.head.span, "universality")
            for i, r in enumerate(rules):
                pos_env = dict(env)
                g = enc.cond(r.guard, pos_env, +1)
                if not live[i]:
                    res, _ = self.solve(base + [g] + neg[:i])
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
                    model = self.small_model(base + [g, goal] + neg[:i], model)
                    regress_done.add(i)
                    self.warn(d.NO_REGRESSION, r.span,
                              f"when `{expr_text(call)}` achieves its goal, no earlier rule "
                              f"of `{self.name}` holds, e.g. {self.state_text(model, vals)}")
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


def _is_goal_rule(r: A.TRRule) -> bool:
    return isinstance(r.rhs, A.Actions) and not r.rhs.items


def analyse(prog: A.Program, file: str, timeout_ms: int = TIMEOUT_MS) -> Report:
    t0 = time.perf_counter()
    report = Report()
    types = Types.of(prog)
    enc = Encoder(prog, types)
    procs = {key_of(p.head): p for p in prog.items if isinstance(p, A.Procedure)}
    session = _Session(enc, procs)
    session.solver.set("timeout", timeout_ms)
    for key, proc in procs.items():
        decl = types.decls.get(key)
        name = f"{key[0]}/{key[1]}"
        if decl is None or decl.params is None:
            report.skipped[name] = "it has no type declaration"
            continue
        try:
            _Proc(session, proc, decl, file, report, timeout_ms).run()
            report.analysed.append(name)
        except Unsupported as err:
            report.skipped[name] = str(err)
        except z3.Z3Exception as err:
            report.skipped[name] = f"Z3: {err}"
    report.seconds = time.perf_counter() - t0
    return report
