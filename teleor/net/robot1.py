"""TeleoR 1.0's robot-interface protocol, as its agents and simulators speak it over Pedro.

Both sides of it live here, as terms (no sockets): the agent side (:mod:`teleor.net.pedro`'s
robot link) and the robot side (sim2d's Pedro robot, ``sim2d serve --broker pedro://``).

- **Handshake**: the agent sends ``initialise_`` from its ``percepts`` thread
  (``percepts:agent@host``) to the robot, again every few seconds until percepts come;
  the robot answers with its first percept message, sent to that thread, and keeps
  sending percepts there.
- **Percepts**: a list of terms (or one term) in one of two conventions, the one the
  agent chose with ``start_agent(Robot, all | updates)``:

  - ``all``: the whole current percept set (an atom ``p`` stands for ``p()``);
  - ``updates``: changes, each wrapped: ``r_(P)`` remember P, ``f_(P)`` forget P,
    ``fa_(P)`` forget every percept matching P, ``u_(P)`` update: forget the percepts
    that match P in its ``!``-marked arguments (``u_(see(!bottle, left, 3))`` forgets
    ``see(bottle, _, _)``; without marks, every percept of P's name and arity) and
    remember P without its marks.

- **Controls**: ``actions(Task, List)``, each time a task's robotic actions change: the
  complete list it now wants (``[]``: none).  TeleoR 1.0 has no start/stop/modify: the
  robot works them out from two lists.
- **Goodbye**: ``finish`` when the agent stops.

The authors' simulators stop at any message they do not know, so an agent sends only
these (and the display messages a program sends itself).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

from teleor.logic.terms import (NIL, Atom, Struct, Term, Var, deref, list_items, make_list,
                                term_text)

INITIALISE = "initialise_"
FINISH = "finish"
ACTIONS = "actions"
PERCEPTS_THREAD = "percepts"
CONTROL_THREAD = "eval_handler_"       # TeleoR 1.0 sends its actions from this thread
CONVENTIONS = ("all", "updates")
WRAPPERS = ("r_", "f_", "fa_", "u_")


def percept(t: Term) -> Term:
    """A percept as TeleoR 1.0 reads it: an atom ``p`` is ``p()``."""
    t = deref(t)
    if type(t) is Atom and t is not NIL:
        return Struct(t.name, ())
    return t


def elements(msg: Term) -> list[Term]:
    """A percept message's terms (a list, or one term)."""
    items = list_items(msg)
    return items if items is not None else [msg]


def is_updates(items: Sequence[Term]) -> bool:
    """Does a percept message look like the ``updates`` convention (every term wrapped)?"""
    return bool(items) and all(_wrapper(t) is not None for t in items)


def _wrapper(t: Term) -> str | None:
    t = deref(t)
    if type(t) is Struct and len(t.args) == 1 and t.name in WRAPPERS:
        return t.name
    return None


def _unmark(t: Term) -> tuple[Term, Term]:
    """``u_``'s argument -> (the pattern to forget, the percept to remember)."""
    t = percept(t)
    if type(t) is not Struct:
        return t, t
    pattern: list[Term] = []
    fact: list[Term] = []
    for a in t.args:
        a = deref(a)
        if type(a) is Struct and a.name == "!" and len(a.args) == 1:
            pattern.append(a.args[0])
            fact.append(a.args[0])
        else:
            pattern.append(Var("_"))
            fact.append(a)
    return Struct(t.name, tuple(pattern)), Struct(t.name, tuple(fact))


@dataclass
class Decoded:
    kind: str                                   # "percepts" (all) or "delta" (updates)
    facts: list[Term] = field(default_factory=list)
    remove: list[Term] = field(default_factory=list)
    refused: list[str] = field(default_factory=list)   # what could not be read, and why


def decode(msg: Term, convention: str) -> Decoded:
    """A percept message in a convention (``all`` or ``updates``)."""
    items = elements(msg)
    if convention == "all":
        out = Decoded("percepts")
        for t in items:
            if _wrapper(t) is not None:
                out.refused.append(f"`{term_text(t)}` is an update (r_, f_, fa_, u_) in a "
                                   f"message of the `all` convention")
                continue
            out.facts.append(percept(t))
        return out
    out = Decoded("delta")
    for t in items:
        w = _wrapper(t)
        if w is None:
            out.refused.append(f"`{term_text(t)}` is not an update r_(P), f_(P), fa_(P) or "
                               f"u_(P) (the `updates` convention)")
            continue
        arg = deref(t).args[0]  # type: ignore[union-attr]
        if w == "r_":
            out.facts.append(percept(arg))
        elif w in ("f_", "fa_"):
            out.remove.append(percept(arg))
        else:
            pattern, fact = _unmark(arg)
            out.remove.append(pattern)
            out.facts.append(fact)
    return out


def encode_all(facts: Sequence[Term]) -> Term:
    return make_list(list(facts))


def encode_updates(before: Sequence[Term], after: Sequence[Term]) -> Term | None:
    """The ``updates`` message from one percept set to the next (None: no change): the
    facts gone are forgotten, the new ones remembered."""
    old = {term_text(f): f for f in before}
    new = {term_text(f): f for f in after}
    changes: list[Term] = [Struct("f_", (f,)) for k, f in old.items() if k not in new]
    changes += [Struct("r_", (f,)) for k, f in new.items() if k not in old]
    return make_list(changes) if changes else None


def actions_message(task: str, actions: Sequence[Term]) -> Term:
    return Struct(ACTIONS, (Atom(task), make_list(list(actions))))


def read_actions(msg: Term) -> tuple[str, list[Term]] | None:
    """``actions(Task, List)`` -> (task, the actions); None if ``msg`` is not one (a list
    that is not a list is no actions, as the authors' simulators take it)."""
    m = deref(msg)
    if type(m) is not Struct or m.name != ACTIONS or len(m.args) != 2:
        return None
    task = deref(m.args[0])
    name = task.name if type(task) is Atom else term_text(task)
    items = list_items(m.args[1])
    return name, [deref(a) for a in items] if items is not None else []
