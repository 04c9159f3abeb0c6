"""The facts of dynamic predicates (percepts, beliefs, facts given at run time): rows in
insertion order, indexed lazily on every argument; a call uses the smallest candidate list
among its bound arguments."""

from __future__ import annotations

from typing import Iterable, Iterator

from teleor.logic.terms import Struct, Term, Var, deref, index_key, undo, unify

_NONE: tuple[()] = ()


class FactTable:
    """The facts of one dynamic predicate, in insertion order, indexed on every argument."""

    __slots__ = ("rows", "_index")

    def __init__(self, rows: Iterable[tuple[Term, ...]]) -> None:
        self.rows: tuple[tuple[Term, ...], ...] = tuple(rows)
        self._index: dict[int, dict[Term, list[tuple[Term, ...]]]] = {}

    def __len__(self) -> int:
        return len(self.rows)

    def index(self, i: int) -> dict[Term, list[tuple[Term, ...]]]:
        idx = self._index.get(i)
        if idx is None:
            idx = {}
            for row in self.rows:
                idx.setdefault(row[i], []).append(row)
            self._index[i] = idx
        return idx

    def candidates(self, args: tuple[Term, ...]) -> Iterable[tuple[Term, ...]]:
        best: Iterable[tuple[Term, ...]] | None = None
        best_n = len(self.rows)
        for i, a in enumerate(args):
            while type(a) is Var:
                r = a.ref
                if r is None:
                    break
                a = r
            ta = type(a)
            if ta is Var:
                continue
            if ta is Struct:
                key = index_key(a)   # a bound variable inside would miss the row
                if key is None:
                    continue
                a = key
            lst = self.index(i).get(a, _NONE)
            n = len(lst)
            if n < best_n or best is None:
                best, best_n = lst, n
                if n == 0:
                    return _NONE
        return self.rows if best is None else best

    def solve(self, args: tuple[Term, ...], trail: list[Var]) -> Iterator[None]:
        if len(args) == 2:
            return self._solve2(args[0], args[1], trail)
        return self._solve(args, trail)

    def _solve2(self, a0: Term, a1: Term, trail: list[Var]) -> Iterator[None]:
        """The common case, two arguments: use the index of whichever is bound, and skip
        unifying the argument the index already matched."""
        k = index_key(a0)
        if k is not None:
            return self._indexed(0, k, a1, trail)
        k = index_key(a1)
        if k is not None:
            return self._indexed(1, k, a0, trail)
        return self._solve((a0, a1), trail)

    def _indexed(self, i: int, key: Term, other: Term, trail: list[Var]) -> Iterator[None]:
        """The rows whose argument ``i`` is ``key`` (ground), the other argument unified
        with ``other``."""
        j = 1 - i
        tk = type(key)
        for row in self.index(i).get(key, _NONE):
            if type(row[i]) is not tk:  # 1 and 1.0 share an index entry
                continue
            mark = len(trail)
            if unify(other, row[j], trail):
                yield
            undo(trail, mark)

    def exists(self, args: tuple[Term, ...], trail: list[Var]) -> bool:
        """Does some row unify with ``args``?  (What ``not`` asks: no generator, and the
        trail is as before whatever the answer.)"""
        mark = len(trail)
        for row in self.candidates(args):
            for a, v in zip(args, row):
                if not unify(a, v, trail):
                    break
            else:
                undo(trail, mark)
                return True
            undo(trail, mark)
        return False

    def _solve(self, args: tuple[Term, ...], trail: list[Var]) -> Iterator[None]:
        for row in self.candidates(args):
            mark = len(trail)
            for a, v in zip(args, row):
                if not unify(a, v, trail):
                    break
            else:
                yield
            undo(trail, mark)

