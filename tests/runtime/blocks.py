"""A discrete blocks world for agent tests: durative pickup/putdown complete one percept
step after they start (no physics; sim2d is the real simulator)."""

from __future__ import annotations

from teleor.logic.terms import Atom, Struct, Term, deref, term_text
from teleor.runtime.controls import Control

A = Atom


class BlocksWorld:
    def __init__(self, on: dict[int, object], arms: list[str]) -> None:
        self.on: dict[int, object] = dict(on)          # block -> block number or table name
        self.holding: dict[str, int | None] = {a: None for a in arms}
        self.running: dict[str, Term] = {}             # arm -> its current durative action
        self.clashes: list[str] = []

    def control(self, c: Control) -> None:
        a = deref(c.action)
        assert isinstance(a, Struct)
        arm = a.args[0].name  # type: ignore[union-attr]
        if c.kind in ("start", "modify"):
            if c.kind == "start" and arm in self.running:
                self.clashes.append(f"{arm} given {term_text(a)} while busy with "
                                    f"{term_text(self.running[arm])}")
            self.running[arm] = a
        elif c.kind == "stop":
            self.running.pop(arm, None)

    def tick(self) -> None:
        """Each running action completes (if it still can)."""
        for arm, a in list(self.running.items()):
            assert isinstance(a, Struct)
            if a.name == "pickup":
                b = a.args[1]
                if self.holding[arm] is None and b in self.on and all(
                        v != b for v in self.on.values()):
                    del self.on[b]  # type: ignore[arg-type]
                    self.holding[arm] = b  # type: ignore[assignment]
            elif a.name == "putdown":
                loc = a.args[1]
                b = self.holding[arm]
                target = loc.name if isinstance(loc, Atom) else loc
                if b is not None and (isinstance(loc, Atom) or all(
                        v != loc for v in self.on.values())):
                    self.on[b] = target
                    self.holding[arm] = None
            del self.running[arm]

    def percepts(self) -> list[Term]:
        out: list[Term] = []
        for b, loc in sorted(self.on.items()):
            out.append(Struct("on", (b, A(loc) if isinstance(loc, str) else loc)))  # type: ignore[arg-type]
        for arm, b in sorted(self.holding.items()):
            if b is not None:
                out.append(Struct("holding", (A(arm), b)))
        return out

    def tower(self, blocks: list[int], table: str) -> bool:
        for top, below in zip(blocks, blocks[1:]):
            if self.on.get(top) != below:
                return False
        return self.on.get(blocks[-1]) == table and all(v != blocks[0] for v in self.on.values())
