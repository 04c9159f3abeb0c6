"""Consulting: ``?- [file]``, ``?- consult file`` and ``?- pconsult file`` in a program
load other program files.  :func:`load_file` parses a file and splices in, where each
directive stands, the items of the files it consults (recursively; a file consulted twice
is loaded once).  ``teleor fmt`` keeps the directive itself (it formats one file)."""

from __future__ import annotations

from pathlib import Path

from teleor import diagnostics as d
from teleor.diagnostics import Diagnostic
from teleor.lang import ast as A
from teleor.lang import parser
from teleor.lang.defaults import default_items

SUFFIXES = ("", ".qlg", ".tr")


def resolve_path(base: str, name: str) -> Path | None:
    here = Path(base).parent
    for suffix in SUFFIXES:
        p = here / (name + suffix)
        if p.is_file():
            return p
    return None


def load_file(path: str) -> parser.ParseResult:
    """Parse ``path`` with every file it consults spliced in; the diagnostics of all."""
    seen: set[str] = set()
    diags: list[Diagnostic] = []
    result = parser.parse_file(path)
    seen.add(str(Path(path).resolve()))
    items = _expand(result.program, path, seen, diags, 0)
    prog = A.Program(tuple(items), result.program.comments, result.program.path)
    extra = default_items(prog)
    if extra:
        prog = A.Program(prog.items + tuple(extra), prog.comments, prog.path)
    return parser.ParseResult(prog, result.diagnostics + diags, result.source)


def _expand(prog: A.Program, path: str, seen: set[str], diags: list[Diagnostic],
            depth: int) -> list[A.Item]:
    out: list[A.Item] = []
    for it in prog.items:
        if not isinstance(it, A.Consult):
            out.append(it)
            continue
        if it.kind == "pconsult":
            # TeleoR 1.0 loads Qu-Prolog code (F.ql) that defines what the program only
            # declares; teleor does not run Qu-Prolog.  The directive stays in the program:
            # the runtime names the file when such a definition is called.
            found = (Path(path).parent / (it.path + ".ql")).is_file()
            diags.append(Diagnostic.warning(
                d.PROLOG_CODE, it.span, f"`pconsult({it.path})` loads Qu-Prolog code "
                f"({it.path}.ql{'' if found else ', not found next to the program'}), which "
                "this runtime does not run: what the program declares but does not define "
                "stays declared, and calling it at run time is an error naming the file",
                path))
            out.append(it)
            continue
        target = resolve_path(path, it.path)
        if target is None:
            diags.append(Diagnostic.error(
                d.CONSULT_FAILED, it.span, f"cannot consult `{it.path}`: no such file next to "
                f"{Path(path).name} (tried {', '.join(it.path + s for s in SUFFIXES)})", path))
            continue
        key = str(target.resolve())
        if key in seen:
            continue
        if depth > 50:
            diags.append(Diagnostic.error(d.CONSULT_FAILED, it.span,
                                          "files consult each other too deeply", path))
            continue
        seen.add(key)
        sub = parser.parse_file(str(target))
        diags.extend(sub.diagnostics)
        if not sub.ok:
            diags.append(Diagnostic.error(d.CONSULT_FAILED, it.span,
                                          f"`{it.path}` has errors (reported in that file)",
                                          path))
        out.extend(_expand(sub.program, str(target), seen, diags, depth + 1))
    return out
