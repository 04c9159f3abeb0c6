"""The one semantic model of a loaded program (docs/architecture.md).

Every stage after the parser asks this module what the program's names are:

* :func:`key_of` -- the ``(name, arity)`` key of a head or call, the one way to write it;
  :func:`rhs_items` (the actions of a TeleoR rule) and :func:`condition_atoms` (the atomic
  conditions inside a condition), each a match over every kind of node;
* :class:`Model` -- built once from the AST (:meth:`Model.of`): declarations by key (a
  global ``$count`` reads as the dynamic relation ``count/1``), procedures and the rules of
  relations, functions and actions by key, the type definitions, and which parameters are
  resources (:meth:`Model.resource_positions`: the one definition of "is a resource
  argument" that the checker, the runtime's ``Program`` and the arbiter share);
* :class:`Types` -- the type lattice (a type as a set of value *shapes*, :func:`meet`), and
  "is a resource type": a resource type, or a subtype of one;
* :data:`BUILTINS` -- the built-in registry: for every built-in relation, function and
  action its name, arity, declared types and modes, and the stage that implements it
  (:class:`Runs`).  The checker's name, type and mode passes read their lists from here,
  and the run-time type table (``teleor.logic.builtins.TypeTable``) its definitions; the
  test ``tests/check/test_model.py`` fails when a built-in is known to one stage (the
  checker, ``Database.knows``, the engine's functions, the agent's coordination facts, the
  evaluator's actions) and not another.

The model holds AST nodes and plain tables; it imports nothing above :mod:`teleor.lang`.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import assert_never

from teleor.lang import ast as A
from teleor.model.keys import (AtomicCond, Head, Key, RuleItem, condition_atoms, head_args,
                               key_of, rhs_items)
from teleor.model.lattice import (ANY, ATOM, BASE_TYPES, BUILTIN_TYPE_NAMES, EMPTY, FLOAT,
                                  INT, NAT, NUM, OPEN_TYPES, STRING, TOP, Shape, Shapes,
                                  Types, global_decl, meet)
from teleor.model.registry import (BUILTINS, COORDINATION_RELATIONS, EVALUATOR_ACTIONS,
                                   NUMERIC_FUNCTIONS, UNSUPPORTED_ACTIONS, Builtin,
                                   BuiltinKind, Registry, Runs, builtin_decls)

__all__ = ["ANY", "AtomicCond", "ATOM", "BASE_TYPES", "BUILTINS", "BUILTIN_TYPE_NAMES",
           "COORDINATION_RELATIONS", "EMPTY", "EVALUATOR_ACTIONS", "FLOAT", "INT", "NAT",
           "NUM", "NUMERIC_FUNCTIONS", "OPEN_TYPES", "STRING", "TOP", "UNSUPPORTED_ACTIONS",
           "Builtin", "BuiltinKind", "Head", "Key", "Model", "Registry", "RuleItem", "Runs",
           "Shape", "Shapes", "Types", "builtin_decls", "condition_atoms", "global_decl",
           "head_args", "key_of", "meet", "rhs_items"]


ROBOT_KINDS = ("durative", "discrete")
PROCEDURE_KINDS = ("tel", "tel_start", "tel_atomic")


@dataclass
class Model:
    """What a loaded program declares and defines, by key; built once (:meth:`of`)."""

    program: A.Program
    types: Types
    type_defs: dict[str, A.TypeDef]
    """Every type definition by name (``resource`` included): what ``type(X, T)`` and the
    BeliefStore's percept checks test values against."""
    procedures: dict[Key, A.Procedure]
    """The first definition of each procedure."""
    rel_rules: dict[Key, list[A.RelRule]]
    fun_rules: dict[Key, list[A.FunRule]]
    act_rules: dict[Key, list[A.ActRule]]

    @staticmethod
    def of(prog: A.Program) -> "Model":
        """The model of ``prog``: built on the first call, the same object afterwards
        (every stage that asks about one program shares one model)."""
        return _model_of(_Ident(prog))

    @staticmethod
    def build(prog: A.Program) -> "Model":
        types = Types.build(prog)
        type_defs: dict[str, A.TypeDef] = {}
        procs: dict[Key, A.Procedure] = {}
        rels: dict[Key, list[A.RelRule]] = {}
        funs: dict[Key, list[A.FunRule]] = {}
        acts: dict[Key, list[A.ActRule]] = {}
        for it in prog.items:
            match it:
                case A.TypeDef():
                    type_defs[it.name] = it
                case A.Procedure():
                    procs.setdefault(key_of(it.head), it)
                case A.RelRule():
                    rels.setdefault(key_of(it.head), []).append(it)
                case A.FunRule():
                    funs.setdefault(key_of(it.head), []).append(it)
                case A.ActRule():
                    acts.setdefault(key_of(it.head), []).append(it)
                case A.Decl() | A.GlobalDecl() | A.Directive() | A.Consult():
                    pass                      # (declarations: in ``types``)
                case _:
                    assert_never(it)
        return Model(prog, types, type_defs, procs, rels, funs, acts)

    # -- declarations
    @property
    def decls(self) -> dict[Key, A.Decl]:
        """The first declaration of each key (globals as dynamic relations)."""
        return self.types.decls

    def keys_of_kind(self, *kinds: str) -> set[Key]:
        return {k for k, v in self.decls.items() if v.kind in kinds}

    @property
    def robot_actions(self) -> set[Key]:
        """Declared robot actions (durative and discrete)."""
        return self.keys_of_kind(*ROBOT_KINDS)

    @property
    def task_starts(self) -> set[Key]:
        return self.keys_of_kind("tel_start")

    @property
    def atomic_procedures(self) -> set[Key]:
        return self.keys_of_kind("tel_atomic")

    @property
    def functions(self) -> set[Key]:
        """The program's functions: declared ``fun`` or defined by rules."""
        return self.keys_of_kind("fun") | set(self.fun_rules)

    # -- resources: the one definition of "is a resource argument"
    def is_resource_param(self, param: A.ArgType) -> bool:
        """Is a declared parameter a resource: does its type lie inside the resource types?"""
        return self.types.is_resource(param.type)

    def resource_positions(self) -> dict[Key, tuple[int, ...]]:
        """For every declaration with parameters (task-atomic procedures, robot actions,
        ...): the positions (from 0) of its parameters that are resources."""
        return {key: tuple(i for i, p in enumerate(decl.params) if self.is_resource_param(p))
                for key, decl in self.decls.items() if decl.params is not None}

    @property
    def resource_types(self) -> frozenset[str]:
        return frozenset(self.types.resource_types)

    def atomic_resources(self) -> dict[Key, tuple[int, ...]]:
        """The resource positions of each task_atomic procedure (what its call acquires)."""
        pos = self.resource_positions()
        return {k: pos.get(k, ()) for k in sorted(self.atomic_procedures)}

    def action_resources(self) -> dict[Key, tuple[int, ...]]:
        """The resource positions of each robot action that has any (what the safety monitor
        checks a task holds)."""
        pos = self.resource_positions()
        return {k: pos[k] for k in sorted(self.robot_actions) if pos.get(k)}

    @property
    def implicit_resource(self) -> bool:
        """task_atomic procedures but no resource type: the whole agent is one resource."""
        return bool(self.atomic_procedures) and not self.types.resource_types

    @property
    def arbitrated(self) -> bool:
        """Does the resource arbiter take part (atomic procedures or resource types)?"""
        return bool(self.atomic_procedures) or bool(self.types.resource_types)


class _Ident:
    """A program compared by identity (the model cache holds the program it was built for,
    so an id is never reused while its entry lives)."""

    __slots__ = ("prog",)

    def __init__(self, prog: A.Program) -> None:
        self.prog = prog

    def __hash__(self) -> int:
        return id(self.prog)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, _Ident) and other.prog is self.prog


@lru_cache(maxsize=16)
def _model_of(ident: _Ident) -> Model:
    return Model.build(ident.prog)


