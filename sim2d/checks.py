"""What ``teleor run`` checks before anything runs, besides the task calls' types
(teleor.runtime.task_types, as every way of starting a task checks them): a layout's
blocks against the types of the program's percepts, and the world's percepts against the
program's percept declarations."""

from __future__ import annotations

import re
from typing import Iterable

from teleor.lang import ast as A
from teleor.logic.builtins import TypeTable
from teleor.logic.terms import Term
from teleor.runtime.evaluator import Program
from teleor.runtime.task_types import type_def

from sim2d.profiles import Profile, Signature, signature_text


def _decls(program: Program, kinds: Iterable[str]) -> dict[Signature, A.Decl]:
    ks = set(kinds)
    return {(it.name, len(it.params)): it for it in program.ast.items
            if isinstance(it, A.Decl) and it.kind in ks and it.params is not None}


_ARGS = re.compile(r"^([a-z_][A-Za-z0-9_]*)\((.*)\)$")


def _arg_names(decl_text: str) -> list[str]:
    m = _ARGS.match(decl_text)
    if not m or not m.group(2).strip():
        return []
    return [a.strip() for a in m.group(2).split(",")]


def check_things(program: Program, profile: Profile, kind: str,
                 things: Iterable[int | str]) -> str | None:
    """Why some of the world's ``things`` (block labels, say) fall outside the types the
    program's percepts give them, or None.  ``kind`` is the argument name the profile's
    percepts use for them (``block``)."""
    decls = _decls(program, ("percept",))
    types = TypeTable.from_program(program.ast)
    things = sorted(set(things), key=str)
    for sig, text in profile.percepts.items():
        decl = decls.get(sig)
        if decl is None or decl.params is None:
            continue
        for i, name in enumerate(_arg_names(text)):
            if name != kind or i >= len(decl.params):
                continue
            t = decl.params[i].type
            bad = [x for x in things if not types.member(x if isinstance(x, int) else
                                                         _atom(x), t)]
            if bad:
                return (f"the layout has {kind}s {', '.join(map(str, bad))} outside the "
                        f"program's types: argument {i + 1} of percept {signature_text(sig)} "
                        f"is of type {type_def(types, t)}")
    return None


def _atom(name: str) -> Term:
    from teleor.logic.terms import Atom
    return Atom(name)


def vocabulary_notes(program: Program, profile: Profile, path: str) -> list[str]:
    """One note per percept of the world the program does not declare (so the program
    never sees those facts), and per percept the program declares that the world never
    sends.  A program that declares no percepts accepts every fact: no notes."""
    decls = _decls(program, ("percept",))
    if not decls:
        return []
    notes = []
    for sig, text in profile.percepts.items():
        if sig in decls:
            continue
        same = sorted(signature_text(k) for k in decls if k[0] == sig[0])
        also = f" (it declares {', '.join(same)})" if same else ""
        notes.append(f"the {profile.world} world ({profile.name} profile) sends percept "
                     f"{signature_text(sig)}, `{text}`, which {path} does not declare{also}: "
                     f"those facts are rejected every batch")
    for sig in sorted(decls):
        if sig not in profile.percepts:
            notes.append(f"{path} declares percept {signature_text(sig)}, which the "
                         f"{profile.world} world ({profile.name} profile) never sends")
    return notes
