"""The QuLog action language: action sequences, their blocking actions, the built-ins.

An action sequence (an action rule's body, a rule's ``++`` part, a directive, a message
handler) is run by :func:`do_actions`, a *generator*: it runs the actions in order and
yields a :class:`~teleor.runtime.sequences.Block` whenever an action has to wait --
``wait(C)`` whose condition does not hold, ``receive`` / ``Msg from Addr`` with no
matching message, ``wait_case`` with no alternative holding, ``thread_sleep(T)``.  The
agent's :class:`~teleor.runtime.sequences.ActionThreads` keeps a sequence that yielded and
resumes it in later rounds, where the waiting action tests again (docs/semantics.md,
section 12); where nothing can resume it (:func:`teleor.runtime.sequences.complete`), a wait
is a ``would-block`` error and a ``timeout`` is reached at once.

A sequence runs against the beliefs of the round it runs in, with its own belief updates
applied as it makes them (:func:`teleor.runtime.sequences.updated`); its updates, messages
and task requests are collected in its round (:class:`~teleor.runtime.evaluator.Round`) and
take effect after that round, as ``++`` actions do.  ``receive`` takes messages from the
agent's mailbox (``ev.threads.mailbox``: the messages no ``handle_message`` rule accepted).

The built-in actions of the TeleoR 1.0 listing run here are in :data:`BUILTIN_ACTIONS`.
"""

from __future__ import annotations

import random
from typing import TYPE_CHECKING, Any, Callable, Sequence

from teleor.lang import ast as A
from teleor.logic import qulog as Q
from teleor.logic.builtins import EvalError
from teleor.logic.compile import Context, Scope, args_matcher, build
from teleor.logic.terms import (Atom, Struct, Term, Var, deref, is_ground, list_items, resolve,
                                term_text, undo, unify)
from teleor.runtime.answers import first_answer
from teleor.runtime.sequences import EPS, Block, Seq, updated

if TYPE_CHECKING:
    from teleor.runtime.evaluator import Evaluator, Round, TaskError

MAX_REPEAT = 10_000
"""``repeat`` loops at most this many times in a row without waiting (then a
``repeat-limit`` error); an iteration that waits starts the count again."""

QULOG_NODES = (A.Block, A.Case, A.WaitCond, A.Try, A.Repeat, A.AtomicAction, A.QueryAct,
               A.ReceiveOne, A.Apply, A.Str)


def _error(code: str, message: str, exception: Term | None = None) -> "TaskError":
    from teleor.runtime.evaluator import TaskError
    err = TaskError(code, message)
    err.exception = exception  # type: ignore[attr-defined]
    return err


def _first(ev: "Evaluator", cond: A.Cond, scope: Scope, frame: list[Any],
           ctx: Context) -> list[Any] | None:
    """The frame extended by the first answer of ``cond``, or None (through the runtime's
    one access to the engine: the trail and depth are left as they were)."""
    goal = ev.program.goal(cond, scope)       # (compiling it may give the scope new slots)
    work = list(frame) + [None] * max(0, scope.size - len(frame))
    return first_answer(ctx, work, goal)


def _match(ev: "Evaluator", pattern: A.Expr, value: Term, scope: Scope, frame: list[Any],
           ctx: Context, test: A.Cond | None = None, sender: A.Expr | None = None,
           from_: Term | None = None) -> list[Any] | None:
    """The frame extended by matching ``pattern`` (and ``sender``) against a message, then
    the first answer of ``test``; or None."""
    program = ev.program
    tmpl = program.template(pattern, scope)
    stmpl = program.template(sender, scope) if sender is not None else None

    def head(_: tuple[Term, ...], work: list[Any], trail: list[Var], c: Context) -> bool:
        if not unify(build(tmpl, work, c), value, trail):
            return False
        return stmpl is None or from_ is None or unify(build(stmpl, work, c), from_, trail)

    goal = program.goal(test, scope) if test is not None else None
    work = list(frame) + [None] * max(0, scope.size - len(frame))
    return first_answer(ctx, work, goal, head)


def _until(out: "Round", what: str, test: Callable[[], Any],
           timeout: float | None = None, sleep: bool = False) -> Seq:
    """Wait until ``test()`` gives something (its value is the result) or, with a timeout
    of T seconds, until T seconds have passed since the wait began (the result is None).
    In a sequence that may suspend, waiting is yielding a Block (the agent resumes the
    sequence in later rounds); elsewhere a ``timeout`` is reached at once (nothing can
    change within the round), and any other wait (a ``thread_sleep``: ``sleep``) is a
    ``would-block`` error."""
    now = getattr(out, "now", 0.0)
    deadline = None if timeout is None else now + timeout
    while True:
        found = test()
        if found is not None:
            return found
        now = getattr(out, "now", 0.0)
        if deadline is not None and (now + EPS >= deadline or (
                not sleep and not getattr(out, "suspendable", False))):
            return None
        if not getattr(out, "suspendable", False):
            raise _error("would-block", f"{what}: it would have to wait, and no agent runs "
                         "this action sequence between rounds")
        yield Block(what, deadline)


def _seconds(ev: "Evaluator", expr: Any, scope: Scope, frame: list[Any], ctx: Context,
             what: str) -> float:
    v = deref(_build(ev.program.db.term(expr, scope), frame, ctx)) \
        if not isinstance(expr, (int, float)) else expr
    if type(v) not in (int, float):
        raise _error("eval-error", f"{what} must be a number of seconds, not `{term_text(v)}`")
    return max(0.0, float(v))  # type: ignore[arg-type]


def run(ev: "Evaluator", act: Any, scope: Scope, frame: list[Any], ctx: Context,
        out: "Round", globals_: dict[str, int | float], depth: int) -> Seq:
    """Run one QuLog action; return the frame as the action leaves it (``?(C)``,
    ``wait(C)`` and received messages bind variables for the actions after them)."""
    from teleor.runtime.evaluator import TaskError
    if isinstance(act, A.Block):
        yield from do_actions(ev, act.actions, scope, frame, ctx, out, globals_, depth + 1)
        return frame
    if isinstance(act, A.AtomicAction):
        # a round is atomic already, and a sequence sees its own updates at once: no
        # other task's updates come in between (a wait inside it still suspends it)
        yield from do_actions(ev, [act.action], scope, frame, ctx, out, globals_, depth + 1)
        return frame
    if isinstance(act, A.QueryAct):
        found = _first(ev, act.cond, scope, frame, ctx)
        if found is None:
            raise _error("action-failure", "`?(...)`: the condition does not hold",
                         Struct("action_failure", ("?(...) failed",)))
        frame[:] = found
        return frame
    if isinstance(act, A.WaitCond):
        found = yield from _until(out, "wait(...)",
                                  lambda: _first(ev, act.cond, scope, frame, ctx))
        frame[:] = found
        return frame
    if isinstance(act, A.Case):
        return (yield from _case(ev, act, scope, frame, ctx, out, globals_, depth))
    if isinstance(act, A.ReceiveOne):
        def take() -> list[Any] | None:
            box = ev.threads.mailbox
            for i, (msg, sender) in enumerate(box):
                found = _match(ev, act.message, msg, scope, frame, ctx, act.test,
                               act.sender, sender)
                if found is not None:
                    del box[i]
                    return found
            return None
        kw = "from_thread" if act.thread else "from"
        got = yield from _until(out, f"`Msg {kw} Addr` (no matching message)", take)
        frame[:] = got
        return frame
    if isinstance(act, A.Try):
        taken: dict[str, int] = getattr(out, "taken", {})

        def mark(name: str) -> int:
            return taken.get(name, 0) + len(getattr(out, name))

        def cut(name: str, at: int) -> None:
            del getattr(out, name)[max(0, at - taken.get(name, 0)):]
        fields = ("messages", "remember", "forget", "tasks", "output")
        marks = {f: mark(f) for f in fields}
        saved = (dict(out.globals), dict(globals_), ctx.facts, getattr(out, "slices", 0))
        try:
            yield from do_actions(ev, [act.action], scope, frame, ctx, out, globals_, depth + 1)
            return frame
        except (TaskError, EvalError) as err:
            exc = getattr(err, "exception", None)
            if exc is None:
                exc = Struct("action_failure", (err.message,))
            for f in fields:
                cut(f, marks[f])
            if getattr(out, "slices", 0) == saved[3]:
                # (after a wait, what took effect in an earlier round stays)
                out.globals.clear()
                out.globals.update(saved[0])
                globals_.clear()
                globals_.update(saved[1])
                ctx.facts = saved[2]
            for h in act.handlers:
                found = _match(ev, h.cond, exc, scope, frame, ctx, h.test)  # type: ignore[arg-type]
                if found is not None:
                    yield from do_actions(ev, h.actions, scope, found, ctx, out, globals_,
                                          depth + 1)
                    return frame
            raise
    if isinstance(act, A.Repeat):
        n = 0
        while True:
            waited = False
            body = do_actions(ev, [act.action], scope, list(frame), ctx, out, globals_,
                              depth + 1)
            while True:
                try:
                    blk = next(body)
                except StopIteration:
                    break
                waited = True
                yield blk
            n = 0 if waited else n + 1   # MAX_REPEAT counts iterations with no wait
            if act.until is not None and _first(ev, act.until, scope, frame, ctx) is not None:
                return frame
            if n >= MAX_REPEAT:
                raise _error("repeat-limit", f"`repeat` ran {MAX_REPEAT} times without "
                             "waiting and without its `until` condition holding")
    if isinstance(act, A.Apply):
        db = ev.program.db
        tmpl = db.term(act, scope)
        yield from call_action(ev, resolve(_build(tmpl, frame, ctx)), ctx, out, globals_, depth)
        return frame
    if isinstance(act, A.Str):
        raise _error("eval-error", f"the string {term_text(act.value)} is not an action")
    raise _error("eval-error", f"`{type(act).__name__}` is not an action")


def _build(tmpl: Any, frame: list[Any], ctx: Context) -> Term:
    from teleor.logic.compile import build
    return build(tmpl, frame, ctx)


def _case(ev: "Evaluator", act: A.Case, scope: Scope, frame: list[Any], ctx: Context,
          out: "Round", globals_: dict[str, int | float], depth: int) -> Seq:
    if act.kind == "receive":
        def pick() -> tuple[A.CaseAlt, list[Any]] | None:
            box = ev.threads.mailbox
            for i, (msg, sender) in enumerate(box):   # oldest message first
                for alt in act.alts:                  # then the alternatives in order
                    found = _match(ev, alt.cond, msg, scope, frame, ctx,  # type: ignore[arg-type]
                                   alt.test, alt.sender, sender)
                    if found is not None:
                        del box[i]
                        return alt, found
            return None
    else:
        def pick() -> tuple[A.CaseAlt, list[Any]] | None:
            for alt in act.alts:
                found = _first(ev, alt.cond, scope, frame, ctx)  # type: ignore[arg-type]
                if found is not None:
                    return alt, found
            return None
    if act.kind == "case":
        chosen = pick()
        if chosen is None:
            raise _error("action-failure", "`case`: no alternative's condition holds",
                         Struct("action_failure", ("no case alternative holds",)))
    else:
        timeout = None if act.timeout is None else _seconds(
            ev, act.timeout, scope, frame, ctx, f"a `{act.kind}` timeout")
        what = ("`receive` (no matching message)" if act.kind == "receive"
                else "`wait_case` (no alternative's condition holds)")
        chosen = yield from _until(out, what, pick, timeout)
        if chosen is None:     # the timeout: its actions
            yield from do_actions(ev, act.timeout_actions, scope, frame, ctx, out, globals_,
                                  depth + 1)
            return frame
    alt, found = chosen
    yield from do_actions(ev, alt.actions, scope, found, ctx, out, globals_, depth + 1)
    return frame


def sleep(secs_term: Term, term: Term, out: "Round") -> Seq:
    """``thread_sleep(T)``: wait T seconds (a ``would-block`` error where nothing can
    resume the sequence)."""
    from teleor.runtime.evaluator import TaskError
    secs = deref(secs_term)
    if type(secs) not in (int, float):
        raise TaskError("eval-error", f"thread_sleep needs a number of seconds, not "
                        f"`{term_text(secs)}`", term)
    yield from _until(out, f"thread_sleep({term_text(secs)})", lambda: None,
                      max(0.0, float(secs)), sleep=True)  # type: ignore[arg-type]


def do_actions(ev: "Evaluator", acts: Sequence[A.Action], scope: Scope, frame: list[Any],
               ctx: Context, out: "Round", globals_: dict[str, int | float],
               depth: int) -> Seq:
    """Run an action sequence (:func:`teleor.runtime.action_runner.do_actions`)."""
    from teleor.runtime import action_runner
    return (yield from action_runner.do_actions(ev, acts, scope, frame, ctx, out, globals_,
                                                depth))


def call_action(ev: "Evaluator", term: Term, ctx: Context, out: "Round",
                globals_: dict[str, int | float], depth: int) -> Seq:
    """Do one action (:func:`teleor.runtime.action_runner.call_action`)."""
    from teleor.runtime import action_runner
    return (yield from action_runner.call_action(ev, term, ctx, out, globals_, depth))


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
        items = [resolve(f) for f in items]
        (out.forget if which == "forget" else out.remember).extend(items)
        updated(ctx, out, items if which == "remember" else [],
                items if which == "forget" else [])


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


def _subscribe(ev: "Evaluator", args: tuple[Term, ...], ctx: Context, out: "Round") -> None:
    """``subscribe(S, ID)``: S is a Pedro subscription, ``Pattern`` or ``Pattern ::
    Condition`` (teleor.runtime.subscriptions); ID its number, or 0 when Pedro would not
    take it (as in TeleoR 1.0; a note says why)."""
    text = deref(args[0])
    if type(text) is not str:
        raise _error("eval-error", f"subscribe needs a string, not `{term_text(text)}`")
    subs = ev.threads.subscriptions
    sid = subs.add(text)
    if sid == 0 and subs.refused:
        ev.threads.notes.append(f"{subs.refused[-1]}; its number is 0")
    if not unify(args[1], sid, ctx.trail):
        raise _error("action-failure", f"subscribe(\"{text}\", {term_text(deref(args[1]))}): "
                     f"the subscription's number is {sid}",
                     Struct("action_failure", ("subscribe",)))


def _unsubscribe(ev: "Evaluator", args: tuple[Term, ...], ctx: Context, out: "Round") -> None:
    """``unsubscribe(ID)``: remove this agent's subscription ID (nothing if it has none of
    that number, as in TeleoR 1.0)."""
    sid = deref(args[0])
    if type(sid) is not int:
        raise _error("eval-error", f"unsubscribe needs a subscription's number, not "
                     f"`{term_text(sid)}`")
    ev.threads.subscriptions.remove(sid)


def _error_raise(code: str, message: str) -> None:
    raise _error(code, message)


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
    ("subscribe", 2): _subscribe,
    ("unsubscribe", 1): _unsubscribe,
    ("flush_output", 0): _noop,
    # (call_action runs thread_sleep itself, as a wait: see sleep(); this entry is reached
    # only by a caller that cannot wait)
    ("thread_sleep", 1): lambda ev, args, ctx, out: _error_raise(
        "would-block", f"thread_sleep({term_text(deref(args[0]))}): it would have to wait"),
    ("flush_output", 1): _noop,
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

