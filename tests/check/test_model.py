"""The one semantic model: every stage knows the same built-ins, "is a resource" is one
definition, and the model is built once per program."""

from __future__ import annotations

import pytest

from teleor.check import modes as M
from teleor.check import symbols as S
from teleor.check.types import Types as CheckTypes
from teleor.lang import ast as A
from teleor.lang.parser import parse
from teleor.logic import builtins as B
from teleor.logic import qulog as Q
from teleor.logic.builtins import EvalError
from teleor.logic.compile import Database
from teleor.logic.terms import Atom, Struct
from teleor.model import (BUILTINS, COORDINATION_RELATIONS, UNSUPPORTED_ACTIONS, BuiltinKind,
                          Model, Runs, key_of, rhs_items)

EMPTY = parse("", "<empty>")


def test_checker_tables_are_the_registry() -> None:
    assert S.BUILTIN_RELATIONS == BUILTINS.relations
    assert S.BUILTIN_FUNCTIONS == BUILTINS.functions
    assert S.BUILTIN_ACTIONS == BUILTINS.actions
    assert M.BUILTIN_FUNCTIONS == BUILTINS.functions
    # no key is two kinds of built-in
    assert not (BUILTINS.relations & BUILTINS.functions)
    assert not (BUILTINS.relations & BUILTINS.actions)


def _engine_relations() -> set[tuple[str, int]]:
    """The relations the engine implements itself, from its own tables (not the registry):
    the list built-ins, the meta calls, true/false, and the constructs its goal compiler
    handles (type/2, not/1, once/1 called through a variable)."""
    from teleor.logic.goals import CONTROL_RELATIONS, META_CALLS
    from teleor.logic.meta import CONTEXT_RELATIONS
    return (set(B.LIST_RELATIONS) | set(META_CALLS) | set(CONTROL_RELATIONS)
            | set(CONTEXT_RELATIONS) | {("type", 2), ("not", 1), ("once", 1)})


def test_every_engine_relation_is_known_to_the_engine_and_back() -> None:
    db = Database.load(EMPTY)
    engine = BUILTINS.keys(BuiltinKind.RELATION, Runs.ENGINE)
    own = _engine_relations()
    missing = sorted(k for k in engine if k not in own)
    assert not missing, f"the registry says the engine solves these, the engine does not: {missing}"
    unknown = sorted(k for k in own if k not in engine)
    assert not unknown, f"the engine solves these but the registry does not list them: {unknown}"
    # and Database.knows (which asks the registry) answers for every one of them
    assert all(db.knows(k) for k in own)


def test_coordination_relations_are_the_agents() -> None:
    from teleor.runtime.agent import COORDINATION
    assert set(COORDINATION) == set(COORDINATION_RELATIONS)
    assert BUILTINS.keys(BuiltinKind.RELATION, Runs.AGENT) == COORDINATION_RELATIONS


def test_every_builtin_function_is_evaluated_by_the_engine_and_back() -> None:
    db = Database.load(EMPTY)
    # the engine's own tables of evaluated functions, not the registry it consults
    engine = set(B.BUILTIN_FUNCTIONS) | set(Q.TERM_FUNCTIONS) | set(Q.CONTEXT_FUNCTIONS)
    missing = sorted(BUILTINS.functions - engine)
    assert not missing, f"the checker accepts these functions, the engine does not evaluate them: {missing}"
    assert not sorted(engine - BUILTINS.functions)
    assert all(db.is_function(*k) for k in engine)
    numeric = {b.key for b in BUILTINS if b.numeric}
    assert numeric == set(B.BUILTIN_FUNCTIONS)


def test_every_builtin_relation_has_modes_and_every_function_a_result_type() -> None:
    special = {("not", 1), ("once", 1), ("call", 2), ("call", 3)}   # the mode pass's own cases
    for b in BUILTINS:
        if b.kind is BuiltinKind.RELATION and b.key not in special:
            assert b.modes is not None or (b.decl is not None and b.decl.params is not None), b
        if b.kind is BuiltinKind.FUNCTION and not b.numeric:
            assert b.decl is not None and b.decl.result is not None, b


PROBE_ARGS = {("do", 1): (Atom("kill_agent"),)}
"""Arguments for the probe where `a` would not reach the action itself (do/1 does its
argument)."""


def _do(action: tuple[str, int]) -> Exception | None:
    """Run built-in action ``action`` (every argument the atom ``a``) in an agent's
    evaluator; the error it stops with, if any."""
    from teleor.runtime.evaluator import Program, TaskError, run_action
    prog = Program(EMPTY)
    name, n = action
    args = PROBE_ARGS.get(action, tuple(Atom("a") for _ in range(n)))
    term = Struct(name, args) if n else Atom(name)
    try:
        run_action(prog, term, {}, {})
    except (TaskError, EvalError) as err:
        return err
    return None


@pytest.mark.parametrize("key", sorted(BUILTINS.actions))
def test_every_builtin_action_is_done_by_the_runtime(key: tuple[str, int]) -> None:
    err = _do(key)
    message = getattr(err, "message", "")
    assert "is not an action this agent can do" not in message, \
        f"the checker accepts {key[0]}/{key[1]}, the runtime does not know it"
    # the registry's "unsupported" is the runtime's, both ways
    stops = err is not None and getattr(err, "code", None) == "unsupported"
    assert stops == (key in UNSUPPORTED_ACTIONS), key


def test_every_runtime_action_is_in_the_registry() -> None:
    from teleor.runtime.actions import BUILTIN_ACTIONS
    assert not sorted(set(BUILTIN_ACTIONS) - BUILTINS.actions)
    assert BUILTINS.keys(BuiltinKind.ACTION, Runs.ACTIONS) == set(BUILTIN_ACTIONS)


def test_an_action_unknown_to_the_registry_is_unknown_to_the_runtime() -> None:
    # (the probe above can tell a known action from an unknown one)
    err = _do(("no_such_action", 1))
    assert err is not None and "is not an action this agent can do" in getattr(err, "message", "")


RESOURCES = """
arm ::= arm1 | arm2
table ::= table1 | table2 | shared
side ::= table1 | table2
loc ::= table1 | elsewhere
resource arm | table
percept on: (loc)
durative move: (arm, side, loc)
task_start go: ()
go() {
  true ~> use(arm1, table1)
}
task_atomic use
use: (arm, side)
use(A, S) {
  on(table1) ~> ()
  true ~> move(A, S, table1)
}
"""


def test_resource_positions_are_one_definition() -> None:
    prog = parse(RESOURCES, "<r>")
    model = Model.of(prog)
    pos = model.resource_positions()
    assert pos[("use", 2)] == (0, 1)            # `side` is a subtype of the resource `table`
    assert pos[("move", 3)] == (0, 1)           # `loc` holds a value that is no resource
    assert model.atomic_resources() == {("use", 2): (0, 1)}
    assert model.action_resources() == {("move", 3): (0, 1)}
    from teleor.check.resources import resource_positions
    assert resource_positions(prog) == pos
    from teleor.runtime.evaluator import Program
    rt = Program(prog)
    assert rt.atomic == model.atomic_resources()
    assert rt.action_resources == model.action_resources()


def test_the_model_is_built_once_per_program() -> None:
    prog = parse(RESOURCES, "<r>")
    assert Model.of(prog) is Model.of(prog)
    assert CheckTypes.of(prog) is Model.of(prog).types
    other = parse(RESOURCES, "<r>")     # an equal program, another object
    assert Model.of(other) is not Model.of(prog)
    # the run-time type table: the program's types, and TeleoR 1.0's own (type_kind_, ...)
    table = B.TypeTable.from_program(prog).defs
    assert Model.of(prog).type_defs.items() <= table.items()
    from teleor.model.lattice import builtin_types
    assert set(table) == set(Model.of(prog).type_defs) | set(builtin_types().defs)


def test_key_of_and_rhs_items() -> None:
    assert key_of(A.Atom("go")) == ("go", 0)
    assert key_of(A.Call("p", (A.Var("X"), A.Num(1)))) == ("p", 2)
    prog = parse("p: ()\np() {\n  true ~> a, b\n}\n", "<p>")
    proc = next(it for it in prog.items if isinstance(it, A.Procedure))
    assert [key_of(x) for x in rhs_items(proc.rules[0]) if isinstance(x, (A.Call, A.Atom))] \
        == [("a", 0), ("b", 0)]


def test_the_condition_walker_agrees_with_the_parsers_on_every_example() -> None:
    from teleor.model import condition_atoms
    from tests.conftest import ROOT
    checked = 0
    for path in sorted((ROOT / "examples").glob("*.tr")):
        prog = parse(path.read_text(), str(path))
        for it in prog.items:
            conds = ([r.guard for r in it.rules] if isinstance(it, A.Procedure) else
                     [it.body] if isinstance(it, A.RelRule) and it.body is not None else [])
            for c in conds:
                assert condition_atoms(c) == A.condition_atoms(c)
                checked += 1
    assert checked > 50
