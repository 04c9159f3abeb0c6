"""The QuLog action language, run inside one evaluation round.

An action sequence (an action rule's body, a rule's ``++`` part, a directive, a message
handler) runs to its end within the round that fired it, against the beliefs of that
round: its belief updates, messages and task requests are collected in the round's
:class:`~teleor.runtime.evaluator.Round` and take effect after it, as ``++`` actions do.
So a condition inside the sequence (``case``, ``?(C)``, ``until``) sees the beliefs as they
were when the sequence started, and the global numbers as the sequence has set them.

An action that would have to *block* -- ``wait(C)`` whose condition does not hold,
``receive`` with no matching message waiting and no ``timeout``, ``thread_sleep`` -- stops
the sequence with a ``would-block`` error naming it: an agent here never suspends a
sequence between rounds.  ``receive`` takes messages from the evaluator's mailbox (the
messages handed to the agent and not yet handled).

The built-in actions of the TeleoR 1.0 listing run here are in :data:`BUILTIN_ACTIONS`.
"""

from __future__ import annotations

import random
from typing import TYPE_CHECKING, Any, Callable

from teleor.lang import ast as A
from teleor.logic import qulog as Q
from teleor.logic.builtins import EvalError
from teleor.logic.compile import Context, Scope
from teleor.logic.terms import (Atom, Struct, Term, Var, deref, list_items, resolve, term_text,
                                undo, unify)

if TYPE_CHECKING:
    from teleor.runtime.evaluator import Evaluator, Round, TaskError

MAX_REPEAT = 10_000
"""``repeat`` loops at most this many times in one round (then a ``repeat-limit`` error)."""

QULOG_NODES = (A.Block, A.Case, A.WaitCond, A.Try, A.Repeat, A.AtomicAction, A.QueryAct,
               A.ReceiveOne, A.Apply, A.Str)


def _error(code: str, message: str, exception: Term | None = None) -> "TaskError":
    from teleor.runtime.evaluator import TaskError
    err = TaskError(code, message)
    err.exception = exception  # type: ignore[attr-defined]
    return err


def _first(ev: "Evaluator", cond: A.Cond, scope: Scope, frame: list[Any],
           ctx: Context) -> list[Any] | None:
    """The frame extended by the first answer of ``cond``, or None."""
    goal = ev.program.db.goal(cond, scope)
    work = list(frame) + [None] * max(0, scope.size - len(frame))
    found = None
    mark = len(ctx.trail)
    for _ in goal(work, ctx):
        found = [resolve(v) if v is not None else None for v in work]
        break
    undo(ctx.trail, mark)
    ctx.depth = 0
    return found


def _match(ev: "Evaluator", pattern: A.Expr, value: Term, scope: Scope, frame: list[Any],
           ctx: Context, test: A.Cond | None = None, sender: A.Expr | None = None,
           from_: Term | None = None) -> list[Any] | None:
    db = ev.program.db
    tmpl = db.term(pattern, scope)
    stmpl = db.term(sender, scope) if sender is not None else None
    work = list(frame) + [None] * max(0, scope.size - len(frame))
    mark = len(ctx.trail)
    from teleor.logic.compile import build
    ok = unify(build(tmpl, work, ctx), value, ctx.trail)
    if ok and stmpl is not None and from_ is not None:
        ok = unify(build(stmpl, work, ctx), from_, ctx.trail)
    result = None
    if ok:
        if test is None:
            result = [resolve(v) if v is not None else None for v in work]
        else:
            goal = db.goal(test, scope)
            for _ in goal(work, ctx):
                result = [resolve(v) if v is not None else None for v in work]
                break
    undo(ctx.trail, mark)
    ctx.depth = 0
    return result


def run(ev: "Evaluator", act: Any, scope: Scope, frame: list[Any], ctx: Context,
        out: "Round", globals_: dict[str, int | float], depth: int) -> list[Any]:
    """Run one QuLog action; return the frame as the action leaves it (``?(C)``,
    ``wait(C)`` and received messages bind variables for the actions after them)."""
    from teleor.runtime.evaluator import TaskError
    do = ev._do_actions
    if isinstance(act, A.Block):
        do(act.actions, scope, frame, ctx, out, globals_, depth + 1)
        return frame
    if isinstance(act, A.AtomicAction):
        # a round is atomic already: no other task's updates come in between
        do([act.action], scope, frame, ctx, out, globals_, depth + 1)
        return frame
    if isinstance(act, (A.QueryAct, A.WaitCond)):
        found = _first(ev, act.cond, scope, frame, ctx)
        if found is None:
            if isinstance(act, A.QueryAct):
                raise _error("action-failure", "`?(...)`: the condition does not hold",
                             Struct("action_failure", ("?(...) failed",)))
            raise _error("would-block", "`wait(...)`: the condition does not hold, and an "
                         "agent here cannot suspend an action sequence until it does")
        frame[:] = found
        return frame
    if isinstance(act, A.Case):
        return _case(ev, act, scope, frame, ctx, out, globals_, depth)
    if isinstance(act, A.ReceiveOne):
        for i, (msg, sender) in enumerate(ev.mailbox):
            found = _match(ev, act.message, msg, scope, frame, ctx, act.test, act.sender,
                           sender)
            if found is not None:
                del ev.mailbox[i]
                frame[:] = found
                return frame
        raise _error("would-block", "receive: no matching message is waiting, and an agent "
                     "here cannot suspend an action sequence until one comes")
    if isinstance(act, A.Try):
        marks = (len(out.messages), len(out.remember), len(out.forget), len(out.tasks),
                 len(out.output), dict(out.globals), dict(globals_))
        try:
            do([act.action], scope, frame, ctx, out, globals_, depth + 1)
            return frame
        except (TaskError, EvalError) as err:
            exc = getattr(err, "exception", None)
            if exc is None:
                exc = Struct("action_failure", (err.message,))
            del out.messages[marks[0]:], out.remember[marks[1]:], out.forget[marks[2]:]
            del out.tasks[marks[3]:], out.output[marks[4]:]
            out.globals.clear()
            out.globals.update(marks[5])
            globals_.clear()
            globals_.update(marks[6])
            for h in act.handlers:
                found = _match(ev, h.cond, exc, scope, frame, ctx, h.test)  # type: ignore[arg-type]
                if found is not None:
                    do(h.actions, scope, found, ctx, out, globals_, depth + 1)
                    return frame
            raise
    if isinstance(act, A.Repeat):
        for _ in range(MAX_REPEAT):
            do([act.action], scope, list(frame), ctx, out, globals_, depth + 1)
            if act.until is not None and _first(ev, act.until, scope, frame, ctx) is not None:
                return frame
        raise _error("repeat-limit", f"`repeat` ran {MAX_REPEAT} times in one round without "
                     "its `until` condition holding")
    if isinstance(act, A.Apply):
        db = ev.program.db
        tmpl = db.term(act, scope)
        ev._call_action(resolve(_build(tmpl, frame, ctx)), ctx, out, globals_, depth)
        return frame
    if isinstance(act, A.Str):
        raise _error("eval-error", f"the string {term_text(act.value)} is not an action")
    raise _error("eval-error", f"`{type(act).__name__}` is not an action")


def _build(tmpl: Any, frame: list[Any], ctx: Context) -> Term:
    from teleor.logic.compile import build
    return build(tmpl, frame, ctx)


def _case(ev: "Evaluator", act: A.Case, scope: Scope, frame: list[Any], ctx: Context,
          out: "Round", globals_: dict[str, int | float], depth: int) -> list[Any]:
    do = ev._do_actions
    if act.kind == "receive":
        for i, (msg, sender) in enumerate(ev.mailbox):
            for alt in act.alts:
                found = _match(ev, alt.cond, msg, scope, frame, ctx,  # type: ignore[arg-type]
                               alt.test, alt.sender, sender)
                if found is not None:
                    del ev.mailbox[i]
                    do(alt.actions, scope, found, ctx, out, globals_, depth + 1)
                    return frame
    else:
        for alt in act.alts:
            found = _first(ev, alt.cond, scope, frame, ctx)  # type: ignore[arg-type]
            if found is not None:
                do(alt.actions, scope, found, ctx, out, globals_, depth + 1)
                return frame
    if act.timeout is not None:
        # nothing can change within a round: the timeout is reached now
        do(act.timeout_actions, scope, frame, ctx, out, globals_, depth + 1)
        return frame
    if act.kind == "case":
        raise _error("action-failure", "`case`: no alternative's condition holds",
                     Struct("action_failure", ("no case alternative holds",)))
    what = "no matching message is waiting" if act.kind == "receive" else \
        "no alternative's condition holds"
    raise _error("would-block", f"`{act.kind}`: {what}, and there is no `timeout`; an agent "
                 "here cannot suspend an action sequence")


# ---------------------------------------------------------------- built-in actions
def _text_arg(items: Term) -> str:
    return Q.layout_text(items, None)


def _fresh_task_name(root: Term, ctx: Context, out: "Round") -> Term:
    base = term_text(deref(root))
    taken = {term_text(r[0]) for r in getattr(ctx.facts.get(("task", 2)), "rows", ())}
    taken |= {term_text(n) for kind, _, n in out.tasks if n is not None}
    i = 1
    while f"{base}{i}" in taken:
        i += 1
    return Atom(f"{base}{i}")


def builtin_action(ev: "Evaluator", name: str, args: tuple[Term, ...], ctx: Context,
                   out: "Round") -> bool:
    """Run a built-in action of the 1.0 listing; False if ``name/arity`` is not one."""
    key = (name, len(args))
    fn = BUILTIN_ACTIONS.get(key)
    if fn is None:
        return False
    fn(ev, args, ctx, out)
    return True


def _write(ev: "Evaluator", args: tuple[Term, ...], ctx: Context, out: "Round") -> None:
    stream = term_text(deref(args[1])) if len(args) > 1 else "stdout"
    if stream not in ("stdout", "stderr"):
        raise _error("eval-error", f"write_list: stream `{stream}` is not open here "
                     "(only stdout and stderr)")
    out.output.append(_text_arg(args[0]))


def _put_line(ev: "Evaluator", args: tuple[Term, ...], ctx: Context, out: "Round") -> None:
    line = deref(args[0])
    if type(line) is not str:
        raise _error("eval-error", f"put_line needs a string, not `{term_text(line)}`")
    out.output.append(str(line) + "\n")


def _forget_remember(ev: "Evaluator", args: tuple[Term, ...], ctx: Context,
                     out: "Round") -> None:
    for which, t in (("forget", args[0]), ("remember", args[1])):
        items = list_items(t)
        if items is None:
            raise _error("eval-error", f"forget_remember needs lists of facts, not "
                         f"`{term_text(t)}`")
        (out.forget if which == "forget" else out.remember).extend(items)


def _kill_agent(ev: "Evaluator", args: tuple[Term, ...], ctx: Context, out: "Round") -> None:
    out.tasks.append(("kill_agent", None, None))


def _raise(ev: "Evaluator", args: tuple[Term, ...], ctx: Context, out: "Round") -> None:
    exc = resolve(args[0])
    raise _error("exception", f"exception raised: {term_text(exc)}", exc)


def _random_seed(ev: "Evaluator", args: tuple[Term, ...], ctx: Context, out: "Round") -> None:
    seed = deref(args[0])
    if type(seed) is Var:
        value = random.randrange(1 << 30)
        unify(seed, value, ctx.trail)
        random.seed(value)
    else:
        random.seed(term_text(seed))


def _noop(ev: "Evaluator", args: tuple[Term, ...], ctx: Context, out: "Round") -> None:
    return None


def _unsupported(reason: str) -> Callable[["Evaluator", tuple[Term, ...], Context, "Round"],
                                          None]:
    def fail(ev: "Evaluator", args: tuple[Term, ...], ctx: Context, out: "Round") -> None:
        raise _error("unsupported", reason)
    return fail


BUILTIN_ACTIONS: dict[tuple[str, int], Callable[["Evaluator", tuple[Term, ...], Context,
                                                 "Round"], None]] = {
    ("write_list", 1): _write,
    ("write_list", 2): _write,
    ("log_list", 1): _write,
    ("put_line", 1): _put_line,
    ("put_line", 2): _put_line,
    ("forget_remember", 2): _forget_remember,
    ("kill_agent", 0): _kill_agent,
    ("exit", 0): _kill_agent,
    ("raise", 1): _raise,
    ("random_seed", 1): _random_seed,
    ("flush_output", 0): _noop,
    ("flush_output", 1): _noop,
    ("thread_sleep", 1): _unsupported("thread_sleep would block the agent's evaluation loop; "
                                      "use a rule's min_time or a timed sequence instead"),
    ("remember_for", 2): _unsupported("remember_for (a belief that expires) is not provided; "
                                      "remember the fact with a time and forget it in a rule"),
    ("fork", 2): _unsupported("fork: threads are not provided; start a task instead"),
    ("fork", 3): _unsupported("fork: threads are not provided; start a task instead"),
    ("fork_light", 2): _unsupported("fork_light: threads are not provided; start a task"),
    ("get_line", 1): _unsupported("get_line would block the agent's evaluation loop"),
    ("get_line", 2): _unsupported("get_line would block the agent's evaluation loop"),
    ("close", 1): _unsupported("streams other than stdout/stderr are not provided"),
    ("start_agent", 2): _unsupported("start_agent: an agent here cannot start another "
                                     "agent process; start it with `teleor agent`"),
}


def start_task_name(args: tuple[Term, ...], ctx: Context, out: "Round") -> Term | None:
    """``start_task(Call, Name[, Root])``: the task's name -- Name if given, else a fresh
    ``Root1``, ``Root2``, ... (Root defaults to ``task``), bound to Name so that the actions
    after it can use it."""
    name = deref(args[1])
    if type(name) is not Var:
        return name
    fresh = _fresh_task_name(args[2] if len(args) > 2 else Atom("task"), ctx, out)
    unify(name, fresh, ctx.trail)
    return fresh

