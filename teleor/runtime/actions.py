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
from teleor.logic import meta
from teleor.logic import qulog as Q
from teleor.logic.builtins import EvalError
from teleor.logic.compile import Context, Scope, args_matcher, build
from teleor.logic.terms import (Atom, Struct, Term, Var, deref, is_ground, list_items,
                                make_list, resolve, term_text, undo, unify)
from teleor.model.registry import UNSUPPORTED_ACTIONS
from teleor.runtime.answers import first_answer
from teleor.runtime import streams
from teleor.runtime.sequences import EPS, Block, Seq, updated

if TYPE_CHECKING:
    from teleor.runtime.evaluator import Evaluator, Round, TaskError

STDIN = Atom("stdin")
STDOUT = Atom("stdout")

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
        fields = ("messages", "remember", "forget", "tasks", "output", "expiring")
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
        # each round starts from the bindings before the loop; the round after which the
        # condition holds leaves its bindings, and the condition's, to the actions after
        # the loop (1.0's `repeat, A, C`)
        n = 0
        while True:
            waited = False
            work = list(frame)
            body = do_actions(ev, [act.action], scope, work, ctx, out, globals_,
                              depth + 1)
            while True:
                try:
                    blk = next(body)
                except StopIteration:
                    break
                waited = True
                yield blk
            n = 0 if waited else n + 1   # MAX_REPEAT counts iterations with no wait
            if act.until is not None:
                found = _first(ev, act.until, scope, work, ctx)
                if found is not None:
                    frame[:] = found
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


def _stream_error(err: "streams.StreamError") -> "TaskError":
    return _error(err.code, err.message, err.exception)


def _emit(stream: Term, text: str, call: str, out: "Round") -> None:
    """Write ``text`` to ``stream``: the round's output for stdout and stderr, else the
    file stream's file."""
    std = streams.standard(stream)
    if std in ("stdout", "stderr"):
        out.output.append(text)
        return
    if std == "stdin":
        raise _error("eval-error", f"{call}: stdin is not open for writing",
                     Struct("stream_not_writeable", (call,)))
    try:
        streams.write(stream, text, call)
    except streams.StreamError as err:
        raise _stream_error(err) from None


def _write(ev: "Evaluator", args: tuple[Term, ...], ctx: Context, out: "Round") -> None:
    stream = args[1] if len(args) > 1 else STDOUT
    _emit(stream, _text_arg(args[0]), term_text(Struct("write_list", (resolve(args[0]),
                                                                      stream))), out)


def _write_op_term(ev: "Evaluator", args: tuple[Term, ...], ctx: Context,
                   out: "Round") -> None:
    """``write_op_term(T, Stream)``: T written as a term (operators as operators)."""
    stream = args[1] if len(args) > 1 else STDOUT
    _emit(stream, term_text(resolve(args[0])), "write_op_term", out)


def _put_line(ev: "Evaluator", args: tuple[Term, ...], ctx: Context, out: "Round") -> None:
    line = deref(args[0])
    if type(line) is not str:
        raise _error("eval-error", f"put_line needs a string, not `{term_text(line)}`")
    _emit(args[1] if len(args) > 1 else STDOUT, str(line) + "\n", "put_line", out)


def _open(ev: "Evaluator", args: tuple[Term, ...], ctx: Context, out: "Round") -> None:
    call = term_text(Struct("open", tuple(resolve(a) for a in args)))
    try:
        stream = streams.open_stream(args[0], args[1], call)
    except streams.StreamError as err:
        raise _stream_error(err) from None
    if not unify(args[2], stream, ctx.trail):
        raise _error("action-failure", f"{call}: the stream is {term_text(stream)}",
                     Struct("action_failure", (call,)))


def _close(ev: "Evaluator", args: tuple[Term, ...], ctx: Context, out: "Round") -> None:
    try:
        streams.close_stream(args[0], f"close({term_text(resolve(args[0]))})")
    except streams.StreamError as err:
        raise _stream_error(err) from None


def _flush(ev: "Evaluator", args: tuple[Term, ...], ctx: Context, out: "Round") -> None:
    if args:
        try:
            streams.flush(args[0], f"flush_output({term_text(resolve(args[0]))})")
        except streams.StreamError as err:
            raise _stream_error(err) from None


def _reading(name: str, read: Callable[[Term, str], Term]
             ) -> Callable[["Evaluator", tuple[Term, ...], Context, "Round"], None]:
    """A reading action ``name(X, Stream)``: X is matched with what ``read`` gives."""
    def act(ev: "Evaluator", args: tuple[Term, ...], ctx: Context, out: "Round") -> None:
        stream = args[1] if len(args) > 1 else STDIN
        call = f"{name}({term_text(resolve(args[0]))}, {term_text(resolve(stream))})"
        try:
            if streams.standard(stream) == "stdin":
                raise streams.stdin_unsupported(call)
            value = read(stream, call)
        except streams.StreamError as err:
            raise _stream_error(err) from None
        if not unify(args[0], value, ctx.trail):
            raise _error("action-failure", f"{call}: read `{term_text(value)}`",
                         Struct("action_failure", (call,)))
    return act


def _read_line(stream: Term, call: str) -> Term:
    line = streams.read_line(stream, call)
    if line is None:
        raise streams.StreamError("action-failure", f"{call}: the end of the file",
                                  Struct("action_failure", (call,)))
    return line


def _read_term(stream: Term, call: str) -> Term:
    text = streams.read_term_text(stream, call)
    if text is None:
        return Atom("end_of_file")
    try:
        return Q.parse_term(text)
    except EvalError:
        what = "read_op_term_syntax_error" if call.startswith("read_op") else \
            "read_term_syntax_error"
        raise streams.StreamError("exception", f"{call}: `{text}` is not a term",
                                  Struct(what, (text + ".",) if what.startswith("read_op")
                                         else ())) from None


def _peek(stream: Term, call: str) -> Term:
    return Atom(streams.peek_char(stream, call))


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


def _set_default_message_thread(ev: "Evaluator", args: tuple[Term, ...], ctx: Context,
                                out: "Round") -> None:
    """``set_default_message_thread(Name)``: messages sent to this agent without a thread
    name go to thread Name.  An agent here has one inbox, which every message reaches
    whatever its thread name; the name is kept (``ActionThreads.default_thread``)."""
    name = deref(args[0])
    if type(name) is not Atom:
        raise _error("eval-error", f"set_default_message_thread needs a thread name (an "
                     f"atom), not `{term_text(name)}`")
    ev.threads.default_thread = name.name


def _respond_remote_query(ev: "Evaluator", args: tuple[Term, ...], ctx: Context,
                          out: "Round") -> None:
    """``respond_remote_query(QueryString, Client)``: answer another agent's remote query
    (its ``remote_query(QueryString)`` message) against this agent's beliefs, as 1.0
    does: each answer as ``ans(String)`` (the query's variables' values, a list written
    as a term), at most N of them for ``N of ...`` (else 20), then
    ``ans(no_more_solutions)``; a query that does not read or check is answered
    ``ans(remote_query_ontology_mismatch(Why))``, one that fails with an exception
    ``ans(remote_query_exception(E))``.  The answers are sent to Client (``to_thread``)."""
    text, client = deref(args[0]), resolve(args[1])
    if type(text) is not str:
        raise _error("eval-error", f"respond_remote_query needs the query as a string, not "
                     f"`{term_text(text)}`")
    for answer in remote_answers(ev, text, ctx):
        out.messages.append((Struct("ans", (answer,)), client))


def remote_answers(ev: "Evaluator", text: str, ctx: Context) -> list[Term]:
    """The ``ans(...)`` arguments answering the remote query ``text``."""
    from teleor.diagnostics import DiagnosticError
    from teleor.lang.parser import parse_query
    from teleor.logic.solve import Query
    limit, names, body = _query_parts(text)
    try:
        cond = parse_query(body)
        query = Query(ev.program.db, cond)
    except (DiagnosticError, EvalError) as err:
        why = "; ".join(d.message for d in err.diagnostics) if isinstance(
            err, DiagnosticError) else err.message
        return [Struct("remote_query_ontology_mismatch", (f"`{body}`: {why}",))]
    if names is None:
        names = query.names
    missing = [n for n in names if n not in query.names]
    if missing:
        return [Struct("remote_query_ontology_mismatch",
                       (f"`{body}` has no variable {missing[0]}",))]
    out: list[Term] = []
    try:
        for a in query.answers(ctx.facts, ctx.globals, limit=limit if names else 1):
            values = make_list(a.bindings.get(n, Var()) for n in names)
            out.append(term_text(values))
    except EvalError as err:
        return out + [Struct("remote_query_exception",
                             (Struct("action_failure", (err.message,)),))]
    return out + [Atom("no_more_solutions")]


def _query_parts(text: str) -> tuple[int, list[str] | None, str]:
    """(answers wanted, the variables asked for or None for all, the condition) of
    ``N of X, Y :: Cond``, ``X: T, Y :: Cond`` or ``Cond``."""
    import re
    limit = 20
    body = text.strip().rstrip(".").strip()
    m = re.match(r"(\d+)\s+of\s+(.*)$", body, re.S)
    if m:
        limit, body = int(m.group(1)), m.group(2)
    var = r"[A-Z_][A-Za-z0-9_]*(?:\s*:\s*[!?]*[a-z][A-Za-z0-9_()]*)?"
    m = re.match(rf"({var}(?:\s*,\s*{var})*)\s*::(?!=)(.*)$", body, re.S)
    names = None
    if m:
        names = [v.split(":")[0].strip() for v in m.group(1).split(",")]
        body = m.group(2)
    return limit, names, body.strip()


def _hash_insert(ev: "Evaluator", args: tuple[Term, ...], ctx: Context, out: "Round") -> None:
    table = deref(args[0])
    if type(table) is not Atom:
        raise _error("eval-error", f"hash_table_insert needs a table name, not "
                     f"`{term_text(table)}`")
    value = resolve(args[2])
    if not is_ground(value):
        raise _error("eval-error", f"hash_table_insert needs a ground value, not "
                     f"`{term_text(value)}`")
    try:
        key = meta.hash_key(args[1], None)
    except EvalError as err:
        raise _error("eval-error", err.message) from None
    meta.HASH_TABLES.setdefault(table.name, {})[key] = value


def _hash_remove(ev: "Evaluator", args: tuple[Term, ...], ctx: Context, out: "Round") -> None:
    table = deref(args[0])
    if type(table) is not Atom:
        raise _error("eval-error", f"hash_table_remove needs a table name, not "
                     f"`{term_text(table)}`")
    try:
        key = meta.hash_key(args[1], None)
    except EvalError as err:
        raise _error("eval-error", err.message) from None
    meta.HASH_TABLES.get(table.name, {}).pop(key, None)


BUILTIN_ACTIONS: dict[tuple[str, int], Callable[["Evaluator", tuple[Term, ...], Context,
                                                 "Round"], None]] = {
    ("write_list", 1): _write,
    ("write_list", 2): _write,
    ("log_list", 1): _write,
    ("write_op_term", 1): _write_op_term,
    ("write_op_term", 2): _write_op_term,
    ("put_line", 1): _put_line,
    ("put_line", 2): _put_line,
    ("open", 3): _open,
    ("close", 1): _close,
    ("get_line", 2): _reading("get_line", _read_line),
    ("read_term", 2): _reading("read_term", _read_term),
    ("read_op_term", 2): _reading("read_op_term", _read_term),
    ("peek", 2): _reading("peek", _peek),
    ("forget_remember", 2): _forget_remember,
    ("kill_agent", 0): _kill_agent,
    ("exit", 0): _kill_agent,
    ("raise", 1): _raise,
    ("random_seed", 1): _random_seed,
    ("subscribe", 2): _subscribe,
    ("unsubscribe", 1): _unsubscribe,
    ("flush_output", 0): _noop,
    ("flush_output", 1): _flush,
    # (call_action runs thread_sleep itself, as a wait: see sleep(); this entry is reached
    # only by a caller that cannot wait)
    ("thread_sleep", 1): lambda ev, args, ctx, out: _error_raise(
        "would-block", f"thread_sleep({term_text(deref(args[0]))}): it would have to wait"),
    ("set_default_message_thread", 1): _set_default_message_thread,
    ("respond_remote_query", 2): _respond_remote_query,
    ("hash_table_insert", 3): _hash_insert,
    ("hash_table_remove", 2): _hash_remove,
    **{key: _unsupported(f"{key[0]}/{key[1]} is not provided by this runtime: {why}")
       for key, why in UNSUPPORTED_ACTIONS.items()},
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

