"""The generic children walker covers every AST node class, derived from its fields."""

from __future__ import annotations

import dataclasses
import inspect
import types
import typing
from pathlib import Path
from typing import Any, Iterator

import pytest

from teleor.diagnostics import Span
from teleor.lang import ast as A
from teleor.lang.parser import parse_file
from tests.conftest import EXAMPLES

ALL_CLASSES = [c for _, c in inspect.getmembers(A, inspect.isclass)
               if dataclasses.is_dataclass(c) and c.__module__ == A.__name__]


def test_every_dataclass_of_the_ast_module_is_a_node() -> None:
    assert set(ALL_CLASSES) == set(A.NODE_TYPES)
    assert set(typing.get_args(A.Expr)) | set(typing.get_args(A.Cond)) == \
        set(typing.get_args(A.ExprOrCond))
    for union in (A.Expr, A.Cond, A.TypeExpr, A.Action, A.RHS, A.Item):
        assert set(typing.get_args(union)) <= set(A.NODE_TYPES)


class _Filler:
    """Builds an instance of a node class with a distinct marker node in every place a node
    can go, and records the markers in field order."""

    def __init__(self) -> None:
        self.markers: list[A.Node] = []

    def marker(self) -> A.Atom:
        m = A.Atom(f"m{len(self.markers)}")
        self.markers.append(m)
        return m

    def value(self, hint: Any) -> Any:
        origin = typing.get_origin(hint)
        args = typing.get_args(hint)
        if hint is Span:
            return Span(1, 2, 3, 4)
        if hint in (str,):
            return "s"
        if hint is bool:
            return True
        if hint is int:
            return 3
        if inspect.isclass(hint) and issubclass(hint, A._Kind):
            return next(iter(hint))
        if origin in (typing.Union, types.UnionType):
            nodes = [a for a in args if a in A.NODE_TYPES or typing.get_origin(a) is not None]
            if nodes or any(typing.get_args(a) for a in args):
                return self.marker()  # any node stands for a union of nodes
            plain = [a for a in args if a is not type(None)]
            return self.value(plain[0])
        if origin is tuple:
            if len(args) == 2 and args[1] is Ellipsis:
                return (self.value(args[0]), self.value(args[0]))
            return tuple(self.value(a) for a in args)
        if hint in A.NODE_TYPES:
            return self.marker()
        raise AssertionError(f"no sample value for a field of type {hint!r}: "
                             "teach this test (and check children()) about it")


@pytest.mark.parametrize("cls", ALL_CLASSES, ids=lambda c: c.__name__)
def test_children_yields_every_node_in_field_order(cls: type) -> None:
    hints = typing.get_type_hints(cls, vars(A))
    filler = _Filler()
    kwargs = {f.name: filler.value(hints[f.name]) for f in dataclasses.fields(cls)}
    node = cls(**kwargs)
    assert list(A.children(node)) == filler.markers
    assert all(type(c) is A.Atom for c in A.children(node))


def test_children_rejects_what_is_not_a_node() -> None:
    with pytest.raises(TypeError):
        list(A.children((A.Var("X"),)))  # type: ignore[arg-type]


def _reflect(x: Any) -> Iterator[Any]:
    """Every dataclass instance inside ``x``, by plain recursion over all fields."""
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        if not isinstance(x, Span):
            yield x
        for f in dataclasses.fields(x):
            yield from _reflect(getattr(x, f.name))
    elif isinstance(x, (tuple, list)):
        for v in x:
            yield from _reflect(v)


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_walk_visits_every_node_of_the_examples_parents_first(path: Path) -> None:
    prog = parse_file(str(path)).program
    walked = list(A.walk(prog))
    assert [id(x) for x in walked] == [id(x) for x in _reflect(prog)]
    assert sorted(v.name for v in A.variables(prog)) == \
        sorted(x.name for x in walked if isinstance(x, A.Var))


def test_walk_handles_deep_terms_without_recursion() -> None:
    term: A.Expr = A.Atom("z")
    for _ in range(5000):
        term = A.Call("s", (term,))
    assert sum(1 for _ in A.walk(term)) == 5001


def test_kinds_keep_their_words() -> None:
    decl = A.Decl(A.DeclKind.REL, "p", ())
    assert decl.kind == "rel" and str(decl.kind) == "rel" and f"{decl.kind}" == "rel"
    assert repr(decl) == repr(A.Decl("rel", "p", ()))  # type: ignore[arg-type]
    assert decl == A.Decl("rel", "p", ())  # type: ignore[arg-type]
