"""A loaded program compiled for the runtime, once: :class:`Program`.

It owns the logic engine's :class:`~teleor.logic.compile.Database` for the program's
relations and functions, the compiled TeleoR procedures (:mod:`teleor.runtime.rules`), the
QuLog action rules (compiled the first time they are called, then kept), the action
templates the action runner builds, the step-7 read sets (:mod:`teleor.runtime.reads`) and
the multi-tasking tables (task_atomic procedures and the resource positions of robot
actions and atomic calls).
"""

from __future__ import annotations

from typing import Any

from teleor.lang import ast as A
from teleor.logic.compile import Database, Goal, Scope
from teleor.logic.terms import Atom, Struct, Term, deref, resolve
from teleor.model import Model
from teleor.runtime.reads import Reads, procedure_reads
from teleor.runtime.shared import pure
from teleor.runtime.rules import ActRuleC, ProcC, compile_action_rule, compile_procedure

Key = tuple[str, int]
_ALL = frozenset({Atom("all__")})
_NONE: frozenset[Term] = frozenset()


def _declared(prog: A.Program, kind: str) -> set[Key]:
    """Every key some declaration of ``prog`` gives the kind ``kind``."""
    return {(it.name, len(it.params)) for it in prog.items
            if isinstance(it, A.Decl) and it.kind == kind and it.params is not None}


class Program:
    """A program's TeleoR procedures compiled for evaluation (relations via the engine)."""

    def __init__(self, prog: A.Program) -> None:
        self.ast = prog
        self.db = Database.load(prog)
        self.model = model = Model.of(prog)
        self.procs: dict[Key, ProcC] = {}
        # every declaration counts (a key may also be declared as something else, e.g. a
        # global: the robot-action kinds are not only the model's first declaration)
        self.discrete: set[Key] = _declared(prog, "discrete")
        self.durative: set[Key] = _declared(prog, "durative")
        self.act_rules: dict[Key, list[A.ActRule]] = dict(model.act_rules)
        self._act_compiled: dict[Key, list[ActRuleC]] = {}
        self._templates: dict[tuple[int, int], tuple[Any, Scope, object]] = {}
        self._goals: dict[tuple[int, int], tuple[Goal, Scope, object]] = {}
        self.discrete_keys = frozenset(self.discrete)
        # the spelling the trace prints rules in: TeleoR 1.0's for a .qlg file
        dialect = "teleor1" if prog.path.endswith(".qlg") else "paper"
        for it in prog.items:
            if isinstance(it, A.Procedure):
                proc = compile_procedure(self.db, it, dialect)
                self.procs[proc.key] = proc
        self.reads: dict[Key, Reads] = procedure_reads(prog)
        self._resources(model)
        for key, proc in self.procs.items():
            if not proc.while_timer and key not in self.atomic:
                proc.steady_reads = self.reads.get(key)
            if pure(self.reads.get(key)):
                proc.pure = True
                for rule in proc.rules:
                    rule.shared = True

    # -- QuLog action rules and action templates: compiled once
    def action_rules(self, key: Key) -> list[ActRuleC] | None:
        """The compiled rules of the action ``key`` (compiled on its first call: a fault in
        one is reported when the action is used, as a fault in any action is), or None."""
        done = self._act_compiled.get(key)
        if done is not None:
            return done
        rules = self.act_rules.get(key)
        if not rules:
            return None
        done = self._act_compiled[key] = [compile_action_rule(self.db, r) for r in rules]
        return done

    def template(self, e: A.Expr, scope: Scope) -> Any:
        """The term template of an action's expression in a rule's scope, compiled once
        (a `_` in it keeps the one slot it was given)."""
        k = (id(e), id(scope))
        hit = self._templates.get(k)
        if hit is None:
            # the scope and the node are kept with the template, so their ids stay theirs
            hit = self._templates[k] = (self.db.term(e, scope), scope, e)
        return hit[0]

    def goal(self, c: A.Cond, scope: Scope) -> Goal:
        """The goal of an action's condition (``forall``) in a rule's scope, compiled once."""
        k = (id(c), id(scope))
        hit = self._goals.get(k)
        if hit is None:
            hit = self._goals[k] = (self.db.goal(c, scope), scope, c)
        return hit[0]

    # -- multi-tasking: atomic procedures and their resource parameters
    def _resources(self, model: Model) -> None:
        """``atomic[key]``: the argument positions of a task_atomic procedure that are
        resources; ``action_resources[key]``: those of a robot action (its identity with its
        name, and what the safety monitor checks).  "Is a resource" is the semantic model's
        one definition (:meth:`teleor.model.Model.resource_positions`: the parameter's type
        lies inside the resource types), which the checker uses too.  With task_atomic
        procedures but no resource type, the whole agent is one implicit resource."""
        positions = model.resource_positions()
        self.resource_types = model.resource_types
        self.atomic: dict[Key, tuple[int, ...]] = {
            k: positions.get(k, ()) for k in sorted(_declared(self.ast, "tel_atomic"))}
        self.action_resources: dict[Key, tuple[int, ...]] = {
            k: positions[k] for k in sorted(self.discrete | self.durative) if positions.get(k)}
        self.implicit_resource = bool(self.atomic) and not self.resource_types
        self.arbitrated = bool(self.atomic) or bool(self.resource_types)

    def resources_used(self, action: Term) -> frozenset[Term]:
        """The resources a robot action uses: its resource-typed arguments (the implicit
        agent resource ``all__``, TeleoR 1.0's name for it, for every robot action when there
        is no resource type)."""
        a = deref(action)
        if self.implicit_resource:
            return _ALL
        if type(a) is not Struct:
            return _NONE
        pos = self.action_resources.get((a.name, len(a.args)), ())
        return frozenset(resolve(a.args[i]) for i in pos)

    def resources_of(self, call: Term) -> frozenset[Term]:
        """The resources an atomic call needs: its resource-typed arguments."""
        c = deref(call)
        if self.implicit_resource:
            return _ALL
        if not isinstance(c, Struct):
            return _NONE
        pos = self.atomic.get((c.name, len(c.args)), ())
        return frozenset(resolve(c.args[i]) for i in pos)

    def proc_of(self, t: Term) -> ProcC | None:
        """The procedure a term calls, or None."""
        t = deref(t)
        if type(t) is Struct:
            return self.procs.get((t.name, len(t.args)))
        if type(t) is Atom:
            return self.procs.get((t.name, 0))
        return None

    def is_procedure_call(self, t: Term) -> bool:
        return self.proc_of(t) is not None
