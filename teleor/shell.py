"""``teleor shell``: an interactive session with a program, after TeleoR 1.0's interpreter.

Type a condition to see its answers one at a time (``;`` for the next one, anything else
to stop), ``N of X, Y :: Cond`` for the first N answers showing X and Y, or a command:
``do Actions`` runs a QuLog action sequence (its belief updates are applied),
``start [Name =] Call`` / ``kill Name`` start and end tasks, ``step`` runs the agent's
tasks for one round, ``tasks`` shows the arbiter's state, ``bs`` the beliefs, ``show Name``
a definition, ``consult File`` / ``[File]`` loads a program, ``facts File`` loads facts,
``answers N`` sets how many answers to give before asking.  Lines are edited with readline
(with history in ``~/.teleor_history``) when it is available.

The 1.0 interpreter's commands that have no meaning here are named by ``help`` and, when
typed, answered with why (see :data:`UNSUPPORTED`).
"""

from __future__ import annotations

import argparse
import os
import re
import sys
from pathlib import Path
from typing import Callable, Iterator, TextIO

from teleor.diagnostics import DiagnosticError
from teleor.lang import ast as A
from teleor.lang import consult, printer
from teleor.lang.parser import ParseResult, parse_query, parse_text
from teleor.logic.builtins import EvalError
from teleor.logic.terms import Term, term_text
from teleor.runtime.task_types import task_call_problem

PROMPT = "| ?? "
UNSUPPORTED = {
    "prolog": "there is no Qu-Prolog underneath to drop into",
    "logging": "TeleoR 1.0's message logging: use `teleor trace` for a trace of a run",
    "unlog": "TeleoR 1.0's message logging: use `teleor trace` for a trace of a run",
    "types": "use `show Name` to see a name's declaration",
    "stypes": "use `show Name` to see a name's declaration",
    "watch": "watching beliefs change: use `step` and `bs`, or `teleor trace`",
    "unwatch": "watching beliefs change: use `step` and `bs`, or `teleor trace`",
    "watched": "watching beliefs change: use `step` and `bs`, or `teleor trace`",
    "pconsult": ("`pconsult F` loads Qu-Prolog code (F.ql), which this runtime does not "
                 "run: define the relations and actions in the program instead"),
}
HELP = """\
  Cond                       answers of a condition, one at a time (`;` for the next)
  N of X, Y :: Cond          the first N answers, showing X and Y
  do A1 ; A2                 run QuLog actions; their belief updates are applied
  start [Name =] Call        start a task      kill Name       end a task
  step                       run every task for one round (robot actions are printed)
  tasks                      the arbiter's state     bs        the beliefs
  show Name                  the declarations and rules of Name
  consult File | [File]      load a program    facts File      load facts
  answers N                  answers to give before asking for more (default 1)
  help | quit"""


class Shell:
    def __init__(self, out: TextIO = sys.stdout) -> None:
        from teleor.runtime.agent import Agent
        from teleor.runtime.evaluator import Program
        self.out = out
        self.program: Program | None = None
        self.agent: Agent | None = None
        self.result: ParseResult | None = None
        self.per_ask = 1
        self.time = 0.0
        self.path = "<shell>"

    # ---- output
    def say(self, text: str) -> None:
        print(text, file=self.out)

    # ---- loading
    def load(self, path: str, extra_items: tuple[A.Item, ...] = ()) -> bool:
        from teleor.check import check_program
        from teleor.runtime.agent import Agent
        from teleor.runtime.evaluator import Program
        result = consult.load_file(path)
        errors = [x for x in result.diagnostics if x.is_error]
        if not errors:
            errors = check_program(result.program, path, z3=False).errors
        if errors:
            for x in errors:
                self.say(f"{x.file}:{x.span}: error: {x.message} [{x.code.code}]")
            return False
        self.result = result
        self.path = path
        self.program = Program(result.program)
        self.agent = Agent(self.program)
        n = len(result.program.items)
        self.say(f"loaded {path} ({n} item{'s' if n != 1 else ''})")
        return True

    def load_facts(self, path: str) -> None:
        from teleor.facts import load_facts_file
        if self.program is None:
            self.say("load a program first: consult File")
            return
        assert self.agent is not None
        loaded = load_facts_file(path, self.program.db, self.agent.store)
        for x in loaded.diagnostics:
            self.say(f"{x.file}:{x.span}: {x.severity}: {x.message} [{x.code.code}]")
        self.say(f"{len(loaded.facts)} facts")

    # ---- queries
    def query(self, text: str, lines: Iterator[str]) -> None:
        from teleor.logic.solve import Query
        if self.program is None:
            self.say("load a program first: consult File")
            return
        assert self.agent is not None
        limit: int | None = None
        shown: list[str] | None = None
        m = re.match(r"\s*(\d+)\s+of\s+(.*)$", text, re.S)
        if m:
            limit, text = int(m.group(1)), m.group(2)
        m = re.match(r"\s*((?:[A-Z_][A-Za-z0-9_]*\s*,\s*)*[A-Z_][A-Za-z0-9_]*)\s*::(?!=)(.*)$",
                     text, re.S)
        if m:
            shown = [v.strip() for v in m.group(1).split(",")]
            text = m.group(2)
        try:
            cond = parse_query(text.strip())
        except DiagnosticError as err:
            for x in err.diagnostics:
                self.say(f"error: {x.message}")
            return
        snap = self.agent.store.snapshot()
        q = Query(self.program.db, cond)
        count = 0
        try:
            for answer in q.answers(snap, snap.globals, limit=limit):
                bindings = answer.bindings if shown is None else {
                    k: v for k, v in answer.bindings.items() if k in shown}
                self.say("yes" if not bindings else ", ".join(
                    f"{k} = {term_text(v)}" for k, v in bindings.items()))
                count += 1
                if limit is None and count % self.per_ask == 0:
                    more = next(lines, "").strip()
                    if more != ";":
                        if more:
                            self.pending = more
                        return
        except EvalError as err:
            self.say(f"error: {err.message}")
            return
        if count == 0:
            self.say("no")

    # ---- actions and tasks
    def do(self, text: str) -> None:
        from teleor.runtime.beliefs import Update
        from teleor.runtime.evaluator import Program, TaskError, run_action
        if self.program is None or self.result is None:
            self.say("load a program first: consult File")
            return
        assert self.agent is not None
        # the actions become the body of a throw-away action rule, so that variables
        # bound by one action (`?(p(X)) ; write_list([X])`) reach the next
        parsed = parse_text(f"shell_do__() ~> {text}", "<shell>")
        if not parsed.ok:
            for x in parsed.diagnostics:
                self.say(f"error: {x.message}")
            return
        prog = A.Program(self.result.program.items + parsed.program.items,
                         self.result.program.comments, self.path)
        snap = self.agent.store.snapshot()
        try:
            out = run_action(Program(prog), term_of("shell_do__"), snap, dict(snap.globals))
        except (TaskError, EvalError) as err:
            self.say(f"error: {err.message}")
            return
        if out.output:
            self.out.write("".join(out.output))
            if not out.output[-1].endswith("\n"):
                self.say("")
        self.agent.store.apply(Update(remember=out.remember, forget=out.forget,
                                      globals=out.globals))
        for msg, to in out.messages:
            self.say(f"sent {term_text(msg)} to {term_text(to)}")
        for kind, call, name in out.tasks:
            if kind == "start" and call is not None:
                self.start_named(term_text(name) if name is not None else None, call)
            elif kind == "kill" and name is not None:
                self.kill(term_text(name))
            elif kind == "kill_agent":
                for n in list(self.agent.tasks):
                    self.kill(n)

    def start(self, text: str) -> None:
        from teleor.facts import term_of as value_of
        if self.program is None:
            self.say("load a program first: consult File")
            return
        name = None
        head = text.split("=", 1)[0].strip()
        if "=" in text and head.isidentifier() and "(" not in head:
            name, text = head, text.split("=", 1)[1]
        try:
            call = value_of(parse_query(text.strip()), self.program.db)  # type: ignore[arg-type]
        except (DiagnosticError, EvalError) as err:
            self.say(f"error: {err}")
            return
        if not self.program.is_procedure_call(call):
            self.say(f"error: `{term_text(call)}` is not a call of a procedure")
            return
        why = task_call_problem(self.program, call)
        if why is not None:
            self.say(f"error: {why}")
            return
        self.start_named(name, call)

    def start_named(self, name: str | None, call: Term) -> None:
        assert self.agent is not None
        n = name or self.agent._fresh_name()
        if n in self.agent.tasks:
            self.say(f"error: a task named {n} exists already")
            return
        self.agent.start_task(n, call)
        self.say(f"started {n}: {term_text(call)}")

    def kill(self, name: str) -> None:
        if self.agent is None or name not in self.agent.tasks:
            self.say(f"error: no task named {name}")
            return
        stops = self.agent.kill_task(name)
        self.say(f"killed {name}" + (f" (stopped {len(stops)} action"
                                     f"{'s' if len(stops) != 1 else ''})" if stops else ""))

    def step(self) -> None:
        from teleor.runtime.beliefs import Update
        if self.agent is None:
            self.say("load a program first: consult File")
            return
        self.time += 1.0
        out = self.agent.step(self.time, None)
        for name, r in out.rounds.items():
            if r.error is not None:
                self.say(f"{name}: error: {r.error.message}")
            acts = ", ".join(term_text(a) for a in r.actions) or "()"
            self.say(f"{name}: {acts}")
            if r.output:
                self.out.write("".join(r.output))
            if r.remember or r.forget:
                self.agent.store.apply(Update(remember=r.remember, forget=r.forget))
        if not out.rounds:
            self.say("no tasks")

    def tasks(self) -> None:
        if self.agent is None or not self.agent.tasks:
            self.say("no tasks")
            return
        for name, info in self.agent.state().items():
            parts = ", ".join(f"{k}: {v}" for k, v in info.items())
            self.say(f"{name}: {term_text(self.agent.tasks[name].root)}  ({parts})")

    def beliefs(self) -> None:
        if self.agent is None:
            self.say("load a program first: consult File")
            return
        snap = self.agent.store.snapshot()
        facts = sorted(term_text(f) for f in snap.all_facts())
        for f in facts:
            self.say(f)
        for k, v in sorted(snap.globals.items()):
            self.say(f"{k} := {v}")
        if not facts and not snap.globals:
            self.say("no beliefs")

    def show(self, name: str) -> None:
        if self.result is None:
            self.say("load a program first: consult File")
            return
        p = printer.Printer("teleor1", printer.type_names_of(self.result.program))
        found = False
        for it in self.result.program.items:
            n = getattr(it, "name", None) or getattr(getattr(it, "head", None), "name", None)
            if n == name:
                for line in p.item_lines(it):
                    self.say(line)
                found = True
        if not found:
            self.say(f"nothing named {name}")

    # ---- the loop
    pending: str | None = None

    def run(self, lines: Iterator[str]) -> None:
        while True:
            if self.pending is not None:
                line, self.pending = self.pending, None
            else:
                try:
                    line = next(lines)
                except StopIteration:
                    return
            if not self.command(line.strip(), lines):
                return

    def command(self, line: str, lines: Iterator[str]) -> bool:
        if not line or line.startswith("%"):
            return True
        line = line.rstrip(".").strip() if not line.endswith("..") else line
        word, _, rest = line.partition(" ")
        if line in ("quit", "halt", "exit"):
            return False
        simple: dict[str, Callable[[], None]] = {
            "help": lambda: self.say(HELP + "\n  not supported here: " + ", ".join(
                f"{k} ({v})" for k, v in UNSUPPORTED.items())),
            "step": self.step, "tasks": self.tasks, "bs": self.beliefs,
        }
        if line in simple:
            simple[line]()
        elif word in UNSUPPORTED:
            self.say(f"`{word}` is not supported here: {UNSUPPORTED[word]}")
        elif word in ("consult", "load") and rest:
            self.load(rest.strip().strip("()'\""))
        elif re.fullmatch(r"\[\s*[^\]]+\]", line):
            for name in line.strip("[] ").split(","):
                self.load(_with_suffix(name.strip().strip("'\"")))
        elif word == "facts" and rest:
            self.load_facts(rest.strip())
        elif word == "answers" and rest.strip().isdigit():
            self.per_ask = max(1, int(rest))
            self.say(f"{self.per_ask} answer{'s' if self.per_ask != 1 else ''} at a time")
        elif word == "do" and rest:
            self.do(rest)
        elif word == "start" and rest:
            self.start(rest)
        elif word == "kill" and rest:
            self.kill(rest.strip())
        elif word == "show" and rest:
            for name in rest.replace(",", " ").split():
                self.show(name)
        else:
            self.query(line[2:].strip() if line.startswith("?-") else line, lines)
        return True


def _with_suffix(name: str) -> str:
    if Path(name).exists():
        return name
    for suffix in (".qlg", ".tr"):
        if Path(name + suffix).exists():
            return name + suffix
    return name


def term_of(name: str) -> Term:
    from teleor.logic.terms import Struct
    return Struct(name, ())


def _interactive_lines(prompt: str) -> Iterator[str]:
    history = os.path.expanduser("~/.teleor_history")
    try:
        import readline
        try:
            readline.read_history_file(history)
        except OSError:
            pass
    except ImportError:             # no line editing on this platform
        readline = None  # type: ignore[assignment]
    try:
        while True:
            try:
                yield input(prompt)
            except EOFError:
                print()
                return
            except KeyboardInterrupt:
                print()
                continue
    finally:
        if readline is not None:
            try:
                readline.write_history_file(history)
            except OSError:
                pass


def add_arguments(sub: "argparse._SubParsersAction[argparse.ArgumentParser]") -> None:
    """The ``teleor shell`` command line."""
    sh = sub.add_parser("shell", help="an interactive session: queries, actions, tasks, "
                        "beliefs (TeleoR 1.0's interpreter)",
                        description="Load FILE (optional) and read commands: conditions "
                        "(answers one at a time), `do Actions`, `start Call`, `kill Name`, "
                        "`step`, `tasks`, `bs`, `show Name`, `consult File`; `help` lists "
                        "them.")
    sh.add_argument("file", nargs="?", metavar="FILE")
    sh.add_argument("--facts", help="facts to load, one per line in program syntax")
    sh.set_defaults(func=lambda a: main(a.file, a.facts))


def main(program: str | None, facts: str | None, stdin: TextIO = sys.stdin,
         out: TextIO = sys.stdout) -> int:
    sh = Shell(out)
    if program is not None and not sh.load(program):
        return 2
    if facts is not None:
        sh.load_facts(facts)
    if stdin.isatty():
        sh.say("teleor shell: type `help` for the commands, `quit` to leave")
        sh.run(_interactive_lines(PROMPT))
    else:
        sh.run(line.rstrip("\n") for line in stdin)
    return 0
