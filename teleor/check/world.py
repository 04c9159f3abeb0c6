"""World constraints: what the world guarantees about percepts and beliefs.

A program's constraints live in a side file next to it, so TeleoR 1.0 loads the program
unchanged: for ``towers.qlg`` the first of ``towers.qlg.constraints`` and
``towers.constraints`` that exists (``teleor check --constraints FILE`` names another).
The file holds

* ``never C`` items: no belief state the robot can be in makes the condition ``C`` hold
  (its variables range over their declared types), e.g. ``never on(B, B)``;
* ``rel`` declarations and relation rules for helper relations the constraints use (they
  may use the program's percepts, beliefs and relations, but add nothing to them).

Each item starts in column 0, as in a program; ``%`` and ``/* */`` are comments.  The
file is checked like program text (names, types, modes), and every problem is a
diagnostic at its own ``file:line:col``.  The guard analysis
(:mod:`teleor.check.analysis`) assumes every constraint.
"""

from __future__ import annotations

import dataclasses
import re
from dataclasses import dataclass, field
from pathlib import Path

from teleor import diagnostics as d
from teleor.diagnostics import Diagnostic, DiagnosticError, Span
from teleor.lang import ast as A
from teleor.lang import layout
from teleor.lang.parser import parse_query, parse_text, read_source
from teleor.model import key_of

BAD_CONSTRAINT = d.BAD_CONSTRAINT
CONTRADICTORY_CONSTRAINT = d.CONTRADICTORY_CONSTRAINT
_NEVER = re.compile(r"never\b")
SUFFIX = ".constraints"


@dataclass(frozen=True)
class Constraint:
    cond: A.Cond
    span: Span                 # in the constraints file
    text: str                  # as written, for messages


@dataclass
class World:
    """The constraints of one program (possibly none) and the helper relations."""
    path: str | None = None
    source: str = ""
    constraints: list[Constraint] = field(default_factory=list)
    helpers: list[A.Item] = field(default_factory=list)
    diagnostics: list[Diagnostic] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not any(x.is_error for x in self.diagnostics)


def side_file(program_path: str) -> str | None:
    """The constraints file of a program, if one exists next to it."""
    p = Path(program_path)
    for cand in (p.with_name(p.name + SUFFIX), p.with_suffix(SUFFIX)):
        if cand != p and cand.is_file():
            return str(cand)
    return None


def _shift(diag: Diagnostic, lines: int, file: str) -> Diagnostic:
    s = diag.span
    span = Span(max(0, s.line - lines), s.column, max(0, s.end_line - lines), s.end_column)
    return dataclasses.replace(diag, span=span, file=file)


def _program_lines(prog: A.Program) -> int:
    last = 0
    for it in prog.items:
        span = getattr(it, "span", None)
        if isinstance(span, Span):
            last = max(last, span.end_line)
    for c in prog.comments:
        last = max(last, c.line)
    return last + 1


def load(path: str, prog: A.Program) -> World:
    text, err = read_source(path)
    if text is None:
        assert err is not None
        return World(path, "", diagnostics=[err])
    return parse_world(text, path, prog)


def parse_world(text: str, path: str, prog: A.Program) -> World:
    """Parse and check a constraints file for program ``prog``; never raises."""
    world = World(path, text)
    lay = layout.split_items(text, path)
    world.diagnostics += lay.diagnostics
    # parse the file with its lines moved below the program's, so that the names, types
    # and modes checks can run on the program and the constraints together and each
    # diagnostic says which of the two it is about
    off = _program_lines(prog)
    rest = list(text)
    nevers: list[layout.ItemText] = []
    for it in lay.items:
        if it.failed:
            continue
        if _NEVER.match(text, it.start):
            nevers.append(it)
            for i in range(it.start, it.end):
                if rest[i] != "\n":
                    rest[i] = " "
    helpers_text = "\n" * off + "".join(rest)
    parsed = parse_text(helpers_text, path)
    world.diagnostics += [_shift(x, off, path) for x in parsed.diagnostics]
    declared = {(it.name, len(it.params)) for it in prog.items
                if isinstance(it, A.Decl) and it.params is not None}
    defined = declared | {key_of(it.head) for it in prog.items if isinstance(it, A.RelRule)}
    starts = sorted((it.line, it.column) for it in lay.items)
    for item in parsed.program.items:
        span = _shift_span(getattr(item, "span", Span(off, 0, off, 1)), off)
        # point at the item's first character (a declaration's span starts at its name)
        first = max([p for p in starts if p <= (span.line, span.column)], default=None)
        if first is not None:
            span = Span(first[0], first[1], first[0], first[1] + 1)
        if isinstance(item, A.Decl) and item.kind == "rel" and item.params is not None:
            world.helpers.append(item)
        elif isinstance(item, A.RelRule):
            key = key_of(item.head)
            if key in defined:
                world.diagnostics.append(Diagnostic.error(
                    BAD_CONSTRAINT, span, f"`{key[0]}/{key[1]}` belongs to the program: a "
                    "constraints file may define helper relations of its own, but add "
                    "nothing to the program's percepts, beliefs or relations", path))
            else:
                world.helpers.append(item)
        else:
            world.diagnostics.append(Diagnostic.error(
                BAD_CONSTRAINT, span, "a constraints file holds `never C` constraints, `rel` "
                "declarations and relation rules only", path))
    for it in nevers:
        start = it.start + len("never")
        body = text[start:it.end]
        last = it.last
        if not body.strip() or (last is not None and last.line == it.line
                                and last.end_column <= it.column + len("never")):
            world.diagnostics.append(Diagnostic.error(
                BAD_CONSTRAINT, Span(it.line, it.column, it.line, it.column + 5),
                "`never` needs a condition: `never C` says the world is never in a state "
                "where C holds", path))
            continue
        col = it.column + len("never")
        padded = "\n" * (off + it.line) + " " * col + body
        try:
            cond = parse_query(padded, path)
        except DiagnosticError as e:
            world.diagnostics += [_shift(x, off, path) for x in e.diagnostics]
            continue
        end = _last_code_line(text, it)
        world.constraints.append(Constraint(
            cond, Span(it.line, it.column, end[0], end[1]),
            " ".join(text[it.start:it.end].split()).split(" %")[0]))
    if world.ok:
        world.diagnostics += _check_together(prog, world, off)
    world.diagnostics.sort(key=lambda x: (x.span.line, x.span.column))
    return world


def _shift_span(s: Span, lines: int) -> Span:
    return Span(max(0, s.line - lines), s.column, max(0, s.end_line - lines), s.end_column)


def _last_code_line(text: str, it: layout.ItemText) -> tuple[int, int]:
    if it.last is not None:
        return it.last.end_line, it.last.end_column
    return it.line, it.column + 5


def _check_together(prog: A.Program, world: World, off: int) -> list[Diagnostic]:
    """Names, types and modes of the constraints, checked with the program.  The helper
    items and conditions were parsed ``off`` lines down, below the program's lines; each
    constraint is a clause ``never#k <= C`` here (a name no program can write)."""
    from teleor.check.modes import check_modes
    from teleor.check.symbols import check_names
    from teleor.check.types import check_types

    rules: list[A.Item] = []
    for k, c in enumerate(world.constraints):
        span = Span(c.span.line + off, c.span.column, c.span.end_line + off, c.span.end_column)
        rules.append(A.RelRule(head=A.Atom(f"never#{k + 1}", span), commit=None, body=c.cond,
                               span=span))
    both = A.Program(tuple(prog.items) + tuple(world.helpers) + tuple(rules), (), prog.path)
    file = world.path or "<constraints>"
    out: list[Diagnostic] = []
    for check in (check_names, check_types, check_modes):
        out += [_shift(x, off, file) for x in check(both, file) if x.span.line >= off]
        if any(x.is_error for x in out):
            break
    return out
