"""Multi-task constraints (docs/semantics.md section 7): what makes the arbiter's guarantees hold.

* The resources of a ``task_atomic`` procedure are its parameters of resource type.  Every
  resource argument of every robot action, and of every nested task-atomic call, reachable
  from it (through calls of ordinary procedures, following each argument from caller to
  callee, and through ``X = Param`` equalities of guards; where that is not syntactic,
  Z3 decides whether the guard makes the argument equal to a parameter in every state)
  must be one of those parameters: otherwise the task would use a resource it did not
  acquire (``resource-escape``).
* Between a ``task_start`` procedure and the first task-atomic call of any call chain there
  is no robot action or timed sequence (``action-outside-atomic``): everything a task does
  with the robot happens inside an atomic call.
* A resource declaration or a ``task_atomic`` procedure without any ``task_start``
  procedure is an error (``missing-task-start``).
* The first rule of a task-atomic procedure must be its goal with ``()``
  (``atomic-without-goal``, an error, as in TeleoR 1.0): the agent decides entry by that goal.

What "is a resource" means is decided once, by the model
(:meth:`teleor.model.Model.resource_positions`), for the checker and the runtime alike: a
parameter is a resource when its declared type lies inside the resource types (a resource
type, or a subtype of one: with ``resource arm | table`` and ``table ::= table1 | table2 |
shared``, a parameter of type ``side ::= table1 | table2`` is a resource).  Where a guard
would have to be asked of Z3 and the check runs without it (``--no-z3``), the argument is
reported: nothing proves it is a parameter.
"""

from __future__ import annotations

from typing import Any

from teleor import diagnostics as d
from teleor.check.solver import Z3
from teleor.check.types import expr_text
from teleor.diagnostics import Diagnostic
from teleor.lang import ast as A
from teleor.model import Key, Model, Types, condition_atoms, key_of, rhs_items


def is_resource_param(types: Types, param: A.ArgType) -> bool:
    """Is a declared parameter a resource: does its type lie inside the resource types?"""
    return types.is_resource(param.type)


def resource_positions(prog: A.Program, types: Types | None = None) -> dict[Key, tuple[int, ...]]:
    """For every declaration with parameters: the positions (from 0) of its parameters that
    are resources (the model's one definition, :meth:`Model.resource_positions`)."""
    return Model.of(prog).resource_positions()


def _aliases(cond: A.Cond, allowed: set[str]) -> set[str]:
    """Variables a guard makes equal to an allowed one (``X = Arm``)."""
    out = set(allowed)
    changed = True
    atoms = [x for x in condition_atoms(cond) if isinstance(x, A.Compare) and x.op == "="]
    while changed:
        changed = False
        for x in atoms:
            if isinstance(x.left, A.Var) and isinstance(x.right, A.Var):
                for a, b in ((x.left.name, x.right.name), (x.right.name, x.left.name)):
                    if a in out and b not in out:
                        out.add(b)
                        changed = True
    return out


class _GuardEquality:
    """Asks Z3 whether a rule's guard makes an argument equal to one of the allowed
    parameters in every belief state and call (over the declared finite types)."""

    def __init__(self, model: Model, z3ctx: Z3) -> None:
        self.model = model
        self.z3 = z3ctx
        self._enc: Any = None

    def equal(self, proc: A.Procedure, rule: A.TRRule, arg: A.Expr,
              allowed: frozenset[str]) -> bool:
        """False when the guard does not, when the question is outside what the encoding
        covers, or when the check runs without Z3."""
        if not self.z3.enabled:
            return False
        import z3

        from teleor.check.guards import Encoder, Sym, Unsupported
        decl = self.model.decls.get(key_of(proc.head))
        if decl is None or decl.params is None or not isinstance(proc.head, A.Call):
            return False
        try:
            if self._enc is None:
                self._enc = Encoder(self.model.program, self.model.types)
            enc = self._enc
            env: dict[str, Sym] = {}
            doms = []
            for h, p in zip(proc.head.args, decl.params):
                if not isinstance(h, A.Var):
                    return False
                v, ok = enc.fresh(h.name, enc.dom_of(p.type))
                env[h.name] = v
                doms.append(ok)
            g = enc.cond(rule.guard, env, +1)
            value = enc.term(arg, env, None)
            others = [env[n] for n in sorted(allowed) if n in env]
            s = self.z3.solver()
            s.add(*enc.axioms, *doms, g, *[value != o for o in others])
            return bool(s.check() == z3.unsat)
        except (Unsupported, z3.Z3Exception):
            return False


def check_resources(prog: A.Program, file: str, model: Model | None = None,
                    z3ctx: Z3 = Z3()) -> list[Diagnostic]:
    model = model if model is not None else Model.of(prog)
    types = model.types
    guards = _GuardEquality(model, z3ctx)
    diags: list[Diagnostic] = []
    procs = model.procedures
    decls = model.decls
    atomic = model.atomic_procedures
    starts = model.task_starts
    robot = model.robot_actions
    resource_def = next((it for it in prog.items if isinstance(it, A.TypeDef)
                         and it.name == "resource"), None)

    if (atomic or resource_def is not None) and not starts:
        where = resource_def.span if resource_def is not None else decls[sorted(atomic)[0]].span
        what = "a resource declaration" if resource_def is not None else "task_atomic procedures"
        diags.append(Diagnostic.error(
            d.MISSING_TASK_START, where,
            f"the program has {what} but no task_start procedure: tasks are started by "
            "calls of task_start procedures, and only they take part in resource arbitration",
            file))

    for key in sorted(atomic):
        p = procs.get(key)
        if p is None or not p.rules:
            continue
        first = p.rules[0]
        if not (isinstance(first.rhs, A.Actions) and not first.rhs.items):
            diags.append(Diagnostic.error(
                d.ATOMIC_WITHOUT_GOAL, first.span,
                f"the first rule of task-atomic `{key[0]}` must be its goal, with action "
                "`()`: the agent enters the call only while that goal does not hold, and "
                "releases its resources when that rule fires", file))

    # -- robot actions between task_start and the first atomic call
    if atomic or resource_def is not None:
        for start in sorted(starts):
            seen: set[Key] = set()
            stack: list[tuple[Key, list[str]]] = [(start, [start[0]])]
            while stack:
                k, path = stack.pop()
                if k in seen or k not in procs:
                    continue
                seen.add(k)
                for rule in procs[k].rules:
                    for x in rhs_items(rule):
                        if not isinstance(x, (A.Call, A.Atom)):
                            continue
                        xk = key_of(x)
                        if xk in robot:
                            via = " > ".join(path)
                            diags.append(Diagnostic.error(
                                d.ACTION_OUTSIDE_ATOMIC, x.span,
                                f"robot action `{expr_text(x)}` runs outside any task-atomic "
                                f"call: task_start `{start[0]}` reaches it through {via} "
                                "without entering one, so no resource guards it", file))
                        elif xk in procs and xk not in atomic:
                            stack.append((xk, path + [xk[0]]))
                    if isinstance(rule.rhs, A.TimedSeq) and not any(
                            isinstance(a, (A.Call, A.Atom)) and key_of(a) in robot
                            for a in rhs_items(rule)):
                        diags.append(Diagnostic.error(
                            d.ACTION_OUTSIDE_ATOMIC, rule.rhs.span,
                            f"a timed sequence runs outside any task-atomic call (reached "
                            f"from task_start `{start[0]}` through {' > '.join(path)})", file))

    # -- resources used inside atomic calls
    for key in sorted(atomic):
        decl = decls[key]
        p = procs.get(key)
        if p is None or decl.params is None or not isinstance(p.head, A.Call):
            continue
        allowed0 = {a.name for a, t in zip(p.head.args, decl.params)
                    if isinstance(a, A.Var) and is_resource_param(types, t)}
        names = ", ".join(sorted(allowed0)) or "none"
        seen2: set[tuple[Key, frozenset[str]]] = set()
        work: list[tuple[A.Procedure, frozenset[str], list[str]]] = [
            (p, frozenset(allowed0), [key[0]])]
        while work:
            proc, allowed, path = work.pop()
            pk = key_of(proc.head)
            if (pk, allowed) in seen2:
                continue
            seen2.add((pk, allowed))
            for rule in proc.rules:
                ok = _aliases(rule.guard, set(allowed))
                for x in rhs_items(rule):
                    if not isinstance(x, A.Call):
                        continue
                    xk = key_of(x)
                    xdecl = decls.get(xk)
                    if xdecl is None or xdecl.params is None:
                        continue
                    if xk in robot or (xk in atomic and xk != pk):
                        for i, (a, t) in enumerate(zip(x.args, xdecl.params)):
                            if not is_resource_param(types, t):
                                continue
                            if isinstance(a, A.Var) and a.name in ok:
                                continue
                            if allowed and guards.equal(proc, rule, a, allowed):
                                continue
                            what = "robot action" if xk in robot else "task-atomic call"
                            via = "" if len(path) == 1 else f" (reached through {' > '.join(path)})"
                            diags.append(Diagnostic.error(
                                d.RESOURCE_ESCAPE, a.span,
                                f"`{expr_text(a)}`, argument {i + 1} of {what} "
                                f"`{expr_text(x)}`, is a resource that task-atomic "
                                f"`{key[0]}` did not acquire: its resources are its "
                                f"parameters {names}{via}", file))
                    elif xk in procs:
                        callee = procs[xk]
                        if isinstance(callee.head, A.Call):
                            passed = frozenset(
                                h.name for h, a in zip(callee.head.args, x.args)
                                if isinstance(h, A.Var) and isinstance(a, A.Var)
                                and a.name in ok)
                            work.append((callee, passed, path + [xk[0]]))
    return diags
