"""teleor check: names, types, modes, multi-task resource constraints, unused definitions,
and the Z3 analysis of guards (universality, dead rules, regression)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from teleor.diagnostics import Diagnostic
from teleor.lang import ast as A

if TYPE_CHECKING:
    from teleor.check.analysis import Report
    from teleor.check.world import World


@dataclass
class CheckResult:
    diagnostics: list[Diagnostic] = field(default_factory=list)
    guards: "Report | None" = None       # the guard analysis, when Z3 ran
    z3_skipped: str | None = None        # why the guard analysis did not run
    world: "World | None" = None         # the world constraints (a side file), if any

    @property
    def errors(self) -> list[Diagnostic]:
        return [x for x in self.diagnostics if x.is_error]


def check_program(prog: A.Program, file: str, z3: bool = True,
                  timeout_ms: int = 2000, constraints: str | None = None,
                  scope: int | None = None) -> CheckResult:
    """Every check, in order; later passes run only when the earlier ones found no error
    (a type check of an undefined relation would only repeat the name error).

    The world constraints come from ``constraints`` (a file), or else from the program's
    side file (``prog.tr.constraints`` or ``prog.constraints``, :mod:`teleor.check.world`);
    the guard analysis assumes them.

    The program's model (:class:`teleor.model.Model`) is built once and handed to every
    pass; ``z3`` and ``timeout_ms`` make the one Z3 context (:mod:`teleor.check.solver`):
    with ``z3=False`` no pass makes a solver."""
    from teleor.check import world as w
    from teleor.check.hooks import check_hooks
    from teleor.check.messages import check_messages
    from teleor.check.nested_modes import check_nested_modes
    from teleor.check.modes import check_modes
    from teleor.check.resources import check_resources
    from teleor.check.symbols import check_names, check_unused
    from teleor.check.solver import Z3
    from teleor.check.types import check_types
    from teleor.model import Model

    model = Model.of(prog)
    ctx = Z3(z3, timeout_ms)
    out = CheckResult(check_names(prog, file))
    if not out.errors:
        out.diagnostics += check_unused(prog, file)
        out.diagnostics += check_types(prog, file, model)
        out.diagnostics += check_modes(prog, file, model)
        out.diagnostics += check_nested_modes(prog, file)
        out.diagnostics += check_resources(prog, file, model, ctx)
        out.diagnostics += check_hooks(prog, file)
        out.diagnostics += check_messages(prog, file, model)
    path = constraints if constraints is not None else w.side_file(file)
    if path is not None and not out.errors:
        out.world = w.load(path, prog)
        out.diagnostics += out.world.diagnostics
    if not z3:
        out.z3_skipped = "--no-z3"
    elif out.errors:
        out.z3_skipped = ("the world constraints have errors" if out.world is not None
                          and not out.world.ok else "the program has errors")
    else:
        from teleor.check.analysis import analyse
        report = (analyse(prog, file, timeout_ms, out.world, model=model) if scope is None
                  else analyse(prog, file, timeout_ms, out.world, scope, model=model))
        out.guards = report
        out.diagnostics += report.diagnostics
    out.diagnostics.sort(key=lambda x: (x.file != file, x.file, x.span.line, x.span.column))
    return out
