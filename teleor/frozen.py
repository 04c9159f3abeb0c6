"""Faster constructors for frozen, slotted dataclasses (the AST's nodes and ``Span``).

A frozen dataclass's generated ``__init__`` sets each field with
``object.__setattr__(self, name, value)`` (its own ``__setattr__`` refuses): a global
look-up, an attribute look-up and a generic call per field, about 1 µs for a ``Span``.
The parser makes a node and a span for most reductions, so this was a tenth of the parse
time.  :func:`fast_init` gives such a class an ``__init__`` that calls each slot's own
setter (the member descriptor's ``__set__``) instead: the same signature, defaults and
result, in about half the time.  The class stays frozen: assigning to a field afterwards
still raises ``FrozenInstanceError``.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Callable, TypeVar

T = TypeVar("T")


def fast_init(cls: type[T]) -> type[T]:
    """Give the frozen, slotted dataclass ``cls`` the faster ``__init__`` (decorator; put
    it above ``@dataclass``).  A class this does not cover (a field that is not in the
    initialiser, keyword-only or with a default factory, a ``__post_init__``, no slots)
    keeps the dataclass's own initialiser."""
    fields = dataclasses.fields(cls)  # type: ignore[arg-type]
    if (not getattr(cls, "__dataclass_params__").frozen or "__slots__" not in cls.__dict__
            or hasattr(cls, "__post_init__")
            or any(not f.init or f.kw_only or f.default_factory is not dataclasses.MISSING
                   for f in fields)):
        return cls
    setters = [getattr(cls, f.name).__set__ for f in fields]
    defaults = [f.default for f in fields]
    args = []
    for i, f in enumerate(fields):
        args.append(f.name if f.default is dataclasses.MISSING else f"{f.name}=_d{i}")
    body = "".join(f"        _s{i}(self, {f.name})\n" for i, f in enumerate(fields))
    outer = ", ".join([f"_s{i}" for i in range(len(fields))] + [f"_d{i}" for i in range(len(fields))])
    src = (f"def _make({outer}):\n"
           f"    def __init__(self, {', '.join(args)}):\n"
           f"{body or '        pass' + chr(10)}"
           f"    return __init__\n")
    namespace: dict[str, Any] = {}
    exec(src, namespace)  # noqa: S102 -- generated from the class's own field names
    make: Callable[..., Any] = namespace["_make"]
    init = make(*setters, *defaults)
    init.__qualname__ = f"{cls.__qualname__}.__init__"
    init.__module__ = cls.__module__
    setattr(cls, "__init__", init)
    return cls
