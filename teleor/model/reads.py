"""What a piece of a program can read, not following definitions: the one walk behind the
step-7 read sets (:mod:`teleor.runtime.reads`) and the dependencies of memo tables
(:mod:`teleor.logic.memo`)."""

from __future__ import annotations

from typing import Any, Container

from teleor.lang import ast as A

Key = tuple[str, int]


def direct_reads(node: Any, defined: Container[Key]) -> tuple[set[Key], set[Key]]:
    """(facts read, definitions used) by a subtree (a node, or tuples and lists of them):
    every call, atom and global reference in it; a call whose key is in ``defined`` is a
    use, any other a read.  A call of one argument may also read the global of its name
    (``count(C)`` reads ``int count := 0``), written ``("$count", 0)``."""
    reads: set[Key] = set()
    uses: set[Key] = set()
    stack = [node]
    while stack:
        x = stack.pop()
        if isinstance(x, A.Call):
            key = (x.name, len(x.args))
            (uses if key in defined else reads).add(key)
            if len(x.args) == 1:
                reads.add(("$" + x.name, 0))
            stack.extend(x.args)
        elif isinstance(x, A.Atom):
            reads.add((x.name, 0))
        elif isinstance(x, A.GlobalRef):
            reads.add(("$" + x.name, 0))
        elif isinstance(x, (tuple, list)):
            stack.extend(x)
        elif hasattr(x, "__dataclass_fields__") and not isinstance(x, A.Var):
            stack.extend(getattr(x, f) for f in x.__dataclass_fields__ if f != "span")
    return reads, uses
