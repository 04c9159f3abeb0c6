"""The faster initialiser of frozen dataclasses (teleor/frozen.py) keeps their behaviour:
the same signature, defaults, equality, hashing and immutability."""

from __future__ import annotations

import dataclasses

import pytest

from teleor.diagnostics import NO_SPAN, Span
from teleor.frozen import fast_init
from teleor.lang import ast as A


@fast_init
@dataclasses.dataclass(frozen=True, slots=True)
class _Point:
    x: int
    y: str = "y"
    span: Span = dataclasses.field(default=NO_SPAN, compare=False)


def test_signature_defaults_and_keywords() -> None:
    assert _Point(1) == _Point(1, "y") == _Point(x=1, y="y")
    assert _Point(1, "z").y == "z"
    assert _Point(1).span is NO_SPAN
    assert dataclasses.replace(_Point(1), y="w") == _Point(1, "w")
    with pytest.raises(TypeError):
        _Point()  # type: ignore[call-arg]
    with pytest.raises(TypeError):
        _Point(1, "a", NO_SPAN, 4)  # type: ignore[call-arg]
    with pytest.raises(TypeError):
        _Point(1, z=2)  # type: ignore[call-arg]


def test_still_frozen_and_hashable() -> None:
    p = _Point(1, "a", Span(1, 2, 3, 4))
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.x = 2  # type: ignore[misc]
    assert hash(p) == hash(_Point(1, "a"))  # the span takes no part
    s = Span(1, 2, 3, 4)  # a named tuple (built in C), as immutable
    with pytest.raises(AttributeError):
        s.line = 0  # type: ignore[misc]
    assert s == Span(1, 2, 3, 4) and hash(s) == hash(Span(1, 2, 3, 4)) and str(s) == "2:3"
    assert s != Span(1, 2, 3, 5) and Span.point(1, 2) == Span(1, 2, 1, 3)
    assert repr(s) == "Span(line=1, column=2, end_line=3, end_column=4)"


def test_every_ast_node_class_has_it() -> None:
    """Every node class of the AST uses the faster initialiser, and builds the same node
    as the dataclass's own initialiser would."""
    classes = [c for c in vars(A).values() if isinstance(c, type)
               and dataclasses.is_dataclass(c) and c.__module__ == A.__name__]
    assert len(classes) >= 60
    for cls in classes:
        init = cls.__dict__["__init__"]
        assert "__dataclass_builtins_object__" not in init.__code__.co_names, cls
    call = A.Call("f", (A.Var("X", Span(0, 2, 0, 3)), A.Num(1)), Span(0, 0, 0, 6))
    assert call.args[0] == A.Var("X") and call.span == Span(0, 0, 0, 6)


def test_classes_it_does_not_cover_keep_their_initialiser() -> None:
    @dataclasses.dataclass(frozen=True)
    class NoSlots:
        x: int

    @dataclasses.dataclass(frozen=True, slots=True)
    class Factory:
        xs: list[int] = dataclasses.field(default_factory=list)

    before = NoSlots.__init__, Factory.__init__
    fast_init(NoSlots)
    fast_init(Factory)
    assert (NoSlots.__init__, Factory.__init__) == before
    assert Factory().xs == []
