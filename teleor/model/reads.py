"""What a piece of a program can read, not following definitions: the one walk behind the
step-7 read sets (:mod:`teleor.runtime.reads`) and the dependencies of memo tables
(:mod:`teleor.logic.memo`)."""

from __future__ import annotations

from typing import Any, Collection, Mapping

from teleor.lang import ast as A

Key = tuple[str, int]


def by_name(defined: Collection[Key]) -> dict[str, list[Key]]:
    """The keys of ``defined`` by name (for :func:`direct_reads`)."""
    out: dict[str, list[Key]] = {}
    for key in defined:
        out.setdefault(key[0], []).append(key)
    return out


def direct_reads(node: Any, defined: Collection[Key],
                 names: Mapping[str, list[Key]] | None = None) -> tuple[set[Key], set[Key]]:
    """(facts read, definitions used) by a subtree (a node, or tuples and lists of them):
    every call, atom and global reference in it; a call whose key is in ``defined`` is a
    use, any other a read.  A call of one argument may also read the global of its name
    (``count(C)`` reads ``int count := 0``), written ``("$count", 0)``.  An atom or a
    term that is not a call of a definition but has a definition's name (``pick`` in
    ``call(pick, X)`` or ``map(double, L)``, ``p(A)`` in ``call(p(A), B)``) may be called
    through it: every definition of that name is a use.  ``names`` is
    :func:`by_name` of ``defined`` (made here if not given)."""
    reads: set[Key] = set()
    uses: set[Key] = set()
    index = names

    def named(name: str) -> None:
        nonlocal index
        if index is None:
            index = by_name(defined)
        uses.update(index.get(name, ()))

    stack = [node]
    while stack:
        x = stack.pop()
        if isinstance(x, A.Call):
            key = (x.name, len(x.args))
            if key in defined:
                uses.add(key)
            else:
                reads.add(key)
                named(x.name)
            if len(x.args) == 1:
                reads.add(("$" + x.name, 0))
            stack.extend(x.args)
        elif isinstance(x, A.Atom):
            reads.add((x.name, 0))
            named(x.name)
        elif isinstance(x, A.GlobalRef):
            reads.add(("$" + x.name, 0))
        elif isinstance(x, (tuple, list)):
            stack.extend(x)
        elif hasattr(x, "__dataclass_fields__") and not isinstance(x, A.Var):
            stack.extend(getattr(x, f) for f in x.__dataclass_fields__ if f != "span")
    return reads, uses
