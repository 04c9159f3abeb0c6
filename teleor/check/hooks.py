"""TeleoR 1.0 hooks this implementation never calls (``ignored-hook``, a warning).

TeleoR 1.0's runtime calls some user-defined actions and relations itself.  teleor calls
``handle_message``, ``handle_invalid_message``, ``resources_hook`` and
``post_process_percepts`` (docs/semantics.md section 8); the others below have no place in
this runtime, so a program that defines one is told so -- by ``teleor check`` and by a
``warning`` trace event when it runs -- instead of the definition being silently unused.
:data:`IGNORED_HOOKS` is the one list both use.
"""

from __future__ import annotations

from teleor import diagnostics as d
from teleor.diagnostics import Diagnostic
from teleor.lang import ast as A
from teleor.model import Key, key_of

IGNORED_HOOKS: dict[Key, str] = {
    ("init_message_handler", 0): "messages go to handle_message(Msg, From) directly",
    ("init_percept_handler", 0): "percept batches come from the robot interface or script",
    ("handle_template_message", 2): "messages go to handle_message / handle_invalid_message",
    ("control_device", 2): "controls go to the robot interface (RobotInterface); an "
                           "embedded agent (start_embedded_agent) calls it",
    ("handle_robotic_actions", 0): "controls go to the robot interface (RobotInterface)",
    ("poll_sensors", 1): "percept batches come from the robot interface or script; an "
                         "embedded agent (start_embedded_agent) calls it",
    ("qmain", 1): "it is the entry point of TeleoR 1.0's stand-alone programs; teleor "
                  "starts tasks (`--task`, `start_task`) instead",
}
"""A TeleoR 1.0 hook (name, arity) this runtime never calls, and what it does instead."""


EMBEDDED_HOOKS: frozenset[Key] = frozenset({("poll_sensors", 1), ("control_device", 2)})
"""The hooks an embedded agent calls (teleor/runtime/embedded.py): ignored only in a
program that never starts one (``start_embedded_agent``)."""


def starts_embedded_agent(prog: A.Program) -> bool:
    return any(isinstance(x, A.Call) and x.name == "start_embedded_agent"
               and len(x.args) == 1 for it in prog.items
               if isinstance(it, (A.ActRule, A.Directive, A.Procedure)) for x in A.walk(it))


def defined_ignored_hooks(prog: A.Program) -> list[tuple[Key, A.Item]]:
    """The ignored hooks the program defines (action or relation rules), each with its
    first definition, in program order."""
    seen: dict[Key, A.Item] = {}
    embedded = starts_embedded_agent(prog)
    for it in prog.items:
        if isinstance(it, (A.ActRule, A.RelRule)):
            key = key_of(it.head)
            if key in IGNORED_HOOKS and key not in seen and not (
                    embedded and key in EMBEDDED_HOOKS):
                seen[key] = it
    return list(seen.items())


def hook_message(key: Key) -> str:
    return (f"the program defines {key[0]}/{key[1]}, a TeleoR 1.0 hook this runtime never "
            f"calls: {IGNORED_HOOKS[key]}")


def check_hooks(prog: A.Program, file: str) -> list[Diagnostic]:
    """An ``ignored-hook`` warning for each ignored hook the program defines, and an
    ``ignored-directive`` warning for each ``?- Actions`` directive (TeleoR 1.0 runs them
    when the program loads; this runtime does not: ``?- [file]`` consults are loaded)."""
    out = [Diagnostic.warning(d.IGNORED_HOOK, it.span, hook_message(key), file)
           for key, it in defined_ignored_hooks(prog)]
    out += [Diagnostic.warning(d.IGNORED_DIRECTIVE, it.span,
                               "this runtime does not run `?-` directives of actions when "
                               "the program loads: run them from a task or an action rule",
                               file)
            for it in prog.items if isinstance(it, A.Directive)]
    return out
