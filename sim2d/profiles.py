"""Percept-and-action profiles: the vocabulary a world speaks to a program.

A world (two-arm, one-arm, bottles) can speak more than one vocabulary: the paper's and
TeleoR 1.0's.  A :class:`Profile` names the percepts it sends and the actions it
understands (each with its argument types, as a program would declare them), turns a
*scene* (what the world's perception saw in one batch) into percept facts (terms, built
with :func:`fact`: the agent is handed them as they are, never as text), and turns an
action term into a :class:`Control` for its world.  Profiles only read scenes and decode
terms: the physics is the world's.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

from teleor.logic.terms import Atom, Struct, Term, deref, term_text


@dataclass(frozen=True)
class Control:
    """A decoded action: who does it (an arm or robot), what, and with what."""

    actor: str
    kind: str
    args: tuple[object, ...] = ()


def plain(t: Term) -> object:
    """An action argument as a Python value: an atom's name, a number, or its text."""
    t = deref(t)
    if type(t) is Atom:
        return t.name
    if isinstance(t, (int, float)) and not isinstance(t, bool):
        return t
    return term_text(t)


Signature = tuple[str, int]

Value = int | float | str


_facts: dict[tuple[str, tuple[Value, ...]], Struct] = {}


def fact(name: str, *args: Value) -> Struct:
    """A percept fact ``name(args...)``: numbers stay numbers, a string is an atom.  Facts
    without a float argument recur from batch to batch and are made once (a ground term
    is never changed); a float is kept out of the key, since 1.0 == 1 as a key."""
    if float in map(type, args):
        return Struct(name, tuple([Atom(a) if type(a) is str else a for a in args]))
    key = (name, args)
    t = _facts.get(key)
    if t is None:
        if len(_facts) > 50_000:
            _facts.clear()
        t = _facts[key] = Struct(name, tuple([Atom(a) if type(a) is str else a
                                              for a in args]))
    return t


@dataclass(frozen=True)
class Profile:
    """One vocabulary of one world.

    ``percepts`` and ``actions`` map each name/arity to its declaration as a program would
    write it (``holding(arm, block)``); ``facts`` turns a scene into percept facts (ground
    terms, see :func:`fact`); ``decode`` turns an action into a Control, or says why it cannot."""

    world: str
    name: str
    percepts: dict[Signature, str]
    actions: dict[Signature, str]
    facts: Callable[[Any, Any], list[Struct]]
    decode: Callable[[Any, Struct], "Control | str"]
    about: str = ""

    def decode_term(self, world: Any, action: Term) -> Control | str:
        a = deref(action)
        if type(a) is Atom:
            a = Struct(a.name, ())
        if type(a) is not Struct or (a.name, len(a.args)) not in self.actions:
            return f"the {self.world} world's {self.name} profile has no action " \
                   f"`{term_text(a)}`"
        return self.decode(world, a)


def signature_text(sig: Signature) -> str:
    return f"{sig[0]}/{sig[1]}"
