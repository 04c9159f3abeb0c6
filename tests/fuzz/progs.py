"""A seeded generator of relation programs for the compiled-code property tests: nested
compound heads, head subterms repeated in the body, calls with unbound arguments, and
recursive list relations, over program facts and dynamic fact tables."""

from __future__ import annotations

import random
from dataclasses import dataclass, field

ATOMS = ["a", "b", "c"]
VARS = ["X", "Y", "Z", "W"]


@dataclass
class GenProgram:
    source: str
    queries: list[str]
    dynamic: dict[str, list[str]] = field(default_factory=dict)   # name -> fact texts


class _Gen:
    def __init__(self, rng: random.Random) -> None:
        self.rng = rng

    def term(self, depth: int, vars_: list[str]) -> str:
        r = self.rng.random()
        if depth <= 0 or r < 0.3:
            return self.rng.choice(vars_ + ["_"]) if self.rng.random() < 0.6 else self.const()
        kind = self.rng.choice(["f", "g", "list", "list_open", "tuple"])
        if kind == "f":
            return f"f({self.term(depth - 1, vars_)}, {self.term(depth - 1, vars_)})"
        if kind == "g":
            return f"g({self.term(depth - 1, vars_)})"
        if kind == "tuple":
            return f"({self.term(depth - 1, vars_)}, {self.term(depth - 1, vars_)})"
        items = [self.term(depth - 1, vars_) for _ in range(self.rng.randint(1, 2))]
        if kind == "list_open":
            return f"[{', '.join(items)}, ..{self.rng.choice(vars_)}]"
        return f"[{', '.join(items)}]"

    def const(self) -> str:
        return self.rng.choice(ATOMS + ["1", "2", "[]"])

    def ground(self, depth: int) -> str:
        r = self.rng.random()
        if depth <= 0 or r < 0.4:
            return self.const()
        kind = self.rng.choice(["f", "g", "list"])
        if kind == "f":
            return f"f({self.ground(depth - 1)}, {self.ground(depth - 1)})"
        if kind == "g":
            return f"g({self.ground(depth - 1)})"
        return f"[{', '.join(self.ground(depth - 1) for _ in range(self.rng.randint(0, 3)))}]"


def subterms(text: str) -> list[str]:
    """The compound subterms of a term's text (balanced brackets starting at a functor or
    a bracket), for reuse in clause bodies."""
    out = []
    for i, ch in enumerate(text):
        if ch in "([" and (ch == "[" or (i > 0 and text[i - 1].isalpha())):
            start = i - 1 if ch == "(" else i
            depth = 0
            for j in range(i, len(text)):
                if text[j] in "([":
                    depth += 1
                elif text[j] in ")]":
                    depth -= 1
                    if depth == 0:
                        out.append(text[start:j + 1])
                        break
    return out


def program(seed: int) -> GenProgram:
    rng = random.Random(seed)
    g = _Gen(rng)
    lines: list[str] = []
    arity: dict[str, int] = {}
    dynamic = {"t": [g.ground(2) for _ in range(rng.randint(0, 3))],
               "u": [f"{g.ground(2)}, {g.ground(1)}" for _ in range(rng.randint(0, 3))]}
    arity["t"], arity["u"] = 1, 2
    # program facts
    for name in ("pf", "pq"):
        arity[name] = rng.randint(1, 2)
        for _ in range(rng.randint(1, 3)):
            lines.append(f"{name}({', '.join(g.term(2, VARS) for _ in range(arity[name]))})")
    # recursive list relations
    rec = []
    for i in range(rng.randint(1, 2)):
        name = f"r{i}"
        kind = rng.choice(["acc", "walk", "app", "last", "stack"])
        if kind == "acc":
            lines += [f"{name}([], A, A)", f"{name}([H, ..T], A, R) <= {name}(T, f(H, A), R)"]
            arity[name] = 3
        elif kind == "walk":
            lines += [f"{name}([])", f"{name}([H, ..T]) <= pf({', '.join(['H'] + ['_'] * (arity['pf'] - 1))}) & {name}(T)"]
            arity[name] = 1
        elif kind == "app":
            lines += [f"{name}([], L, L)", f"{name}([H, ..T], L, [H, ..R]) <= {name}(T, L, R)"]
            arity[name] = 3
        elif kind == "last":
            lines += [f"{name}([X], X)", f"{name}([_, ..T], X) <= {name}(T, X)"]
            arity[name] = 2
        else:
            lines += [f"{name}([B]) <= t(B)", f"{name}([B, C, ..R]) <= u(B, C) & {name}([C, ..R])"]
            arity[name] = 1
        rec.append(name)
    # relations with nested compound heads whose subterms the body reuses
    for i in range(rng.randint(2, 4)):
        name = f"s{i}"
        arity[name] = rng.randint(1, 3)
        lower = [n for n in arity if n != name and not (n.startswith("s") and int(n[1:]) >= i)]
        for _ in range(rng.randint(1, 3)):
            head_args = [g.term(3, VARS) for _ in range(arity[name])]
            reuse = [s for a in head_args for s in subterms(a)]
            body = []
            for _ in range(rng.randint(0, 3)):
                callee = rng.choice(lower)
                args = []
                for _ in range(arity[callee]):
                    if reuse and rng.random() < 0.5:
                        args.append(rng.choice(reuse))
                    else:
                        args.append(g.term(2, VARS))
                call = f"{callee}({', '.join(args)})"
                r = rng.random()
                if r < 0.15:
                    call = f"not {call}"
                elif r < 0.3:
                    left = rng.choice(reuse) if reuse else g.term(2, VARS)
                    op = rng.choice(["=", "=", "\\="])
                    call = f"{left} {op} {g.term(2, VARS)}"
                body.append(call)
            head = f"{name}({', '.join(head_args)})"
            lines.append(head + (f" <= {' & '.join(body)}" if body else ""))
    queries = []
    for name, n in arity.items():
        for _ in range(2):
            args = []
            for _ in range(n):
                r = rng.random()
                if r < 0.45:
                    args.append(rng.choice(["Q1", "Q2", "Q3"]))
                elif r < 0.75:
                    args.append(g.term(2, ["Q1", "Q2"]))
                else:
                    args.append(g.ground(2))
            queries.append(f"{name}({', '.join(args)})")
        if name in rec:
            queries.append(f"{name}({', '.join(['[a, b, c]'] + ['Q1', 'Q2'][:n - 1])})")
    return GenProgram("\n".join(lines) + "\n", queries, dynamic)
