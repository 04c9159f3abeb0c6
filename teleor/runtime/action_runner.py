"""Running QuLog actions inside a round: sends, global updates, task requests, belief
updates, ``forall``, calls of action rules (and the QuLog control actions of
:mod:`teleor.runtime.actions`).

Action rules are compiled once by the :class:`~teleor.runtime.program.Program`; an action
whose rules all fail to match raises :class:`~teleor.runtime.rounds.NoRuleApplies` where
that is found.  :func:`run_action` runs a hook (``handle_message(M, F)``, ...) outside any
task's round.

:func:`do_actions` and :func:`call_action` are generators: they yield a
:class:`~teleor.runtime.sequences.Block` whenever an action has to wait (``wait``,
``receive``, ``thread_sleep``, ...), and the agent's
:class:`~teleor.runtime.sequences.ActionThreads` resumes them in later rounds; where nothing
can, :func:`teleor.runtime.sequences.complete` makes a wait a ``would-block`` error.

"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Callable, Mapping, Never, Sequence

from teleor.lang import ast as A
from teleor.logic.compile import Context, Scope, build
from teleor.logic.terms import Atom, Struct, Term, Var, deref, is_ground, list_items, resolve, \
    term_text
from teleor.model.registry import EVALUATOR_ACTIONS
from teleor.runtime import actions as qulog_actions
from teleor.runtime.answers import all_answers, first_answer
from teleor.runtime.rounds import NoRuleApplies, Round, TaskError
from teleor.runtime.sequences import ActionThreads, Seq, complete, updated

if TYPE_CHECKING:
    from teleor.runtime.evaluator import Evaluator
    from teleor.runtime.program import Program

MAX_ACTION_DEPTH = 50
"""Action rules calling each other (or nested action blocks) deeper than this is an error."""

# the task requests among the actions the evaluator does itself (the registry's list)
_TASK_ACTIONS = frozenset(k for k in EVALUATOR_ACTIONS if k[0] in ("start_task", "start_named_task"))


def do_actions(ev: "Evaluator", acts: Sequence[A.Action], scope: Scope, frame: list[Any],
               ctx: Context, out: Round, globals_: dict[str, int | float], depth: int) -> Seq:
    """Run the actions ``acts`` of a rule (scope ``scope``) in order, with ``frame`` its
    bindings; what they produce goes into ``out``."""
    program = ev.program
    if depth > MAX_ACTION_DEPTH:
        raise TaskError("eval-error", "action rules call each other too deeply")

    def value_of(e: A.Expr) -> Term:
        tmpl = program.template(e, scope)
        if len(frame) < scope.size:  # `_` in an action gets a slot of its own
            frame.extend([None] * (scope.size - len(frame)))
        return resolve(build(tmpl, frame, ctx))

    for act in acts:
        match act:
            case A.Send():
                out.messages.append((value_of(act.message), value_of(act.to)))
            case A.GlobalUpdate():
                value = deref(value_of(act.value))
                if type(value) not in (int, float):
                    raise TaskError("eval-error", f"global `{act.name}` needs a number, not "
                                    f"`{term_text(value)}`")
                old = globals_.get(act.name, 0)
                new = value if act.op == ":=" else (old + value if act.op == "+:="  # type: ignore[operator]
                                                    else old - value)  # type: ignore[operator]
                globals_[act.name] = new  # type: ignore[assignment]
                out.globals[act.name] = new  # type: ignore[assignment]
            case A.ForallAct():
                goal = program.goal(act.cond, scope)
                work = list(frame) + [None] * max(0, scope.size - len(frame))
                for ans in all_answers(ctx, work, goal):
                    yield from do_actions(ev, act.actions, scope, ans, ctx, out, globals_,
                                          depth + 1)
            case (A.Block() | A.Case() | A.WaitCond() | A.Try() | A.Repeat() | A.AtomicAction()
                  | A.QueryAct() | A.ReceiveOne() | A.Apply()):
                frame = yield from qulog_actions.run(ev, act, scope, frame, ctx, out,
                                                     globals_, depth)
            case A.Call() if act.name == "start_task" and len(act.args) >= 2 \
                    and isinstance(act.args[1], A.Var) and act.args[1].name != "_":
                yield from call_action(ev, value_of(act), ctx, out, globals_, depth)
                frame[scope.slot(act.args[1].name).i] = out.tasks[-1][2]  # the name: an output
            case A.Call() | A.Atom() | A.Var():
                outs = yield from call_action(ev, value_of(act), ctx, out, globals_, depth)
                if outs is not None and isinstance(act, A.Call):
                    # `?` arguments an action rule bound: the caller's variables get them
                    for a, v in zip(act.args, outs):
                        if isinstance(a, A.Var) and a.name != "_" and is_ground(v):
                            i = scope.slot(a.name).i
                            if len(frame) <= i:
                                frame.extend([None] * (i + 1 - len(frame)))
                            if frame[i] is None or type(deref(frame[i])) is Var:
                                frame[i] = v
            case _:
                frame = yield from _not_an_action(ev, act, value_of, scope, frame, ctx, out,
                                                  globals_, depth)


def _not_an_action(ev: "Evaluator", act: Never, value_of: Callable[[A.Expr], Term],
                   scope: Scope, frame: list[Any], ctx: Context, out: Round,
                   globals_: dict[str, int | float], depth: int) -> Seq:
    """A node outside the Action union where an action goes (a string, a number, a list):
    typed ``Never``, so mypy names :func:`do_actions`' match when an action form is added
    and not handled there.  At run time it is a fault the user can read."""
    node: Any = act
    if isinstance(node, qulog_actions.QULOG_NODES):   # a string: "is not an action"
        return (yield from qulog_actions.run(ev, node, scope, frame, ctx, out, globals_, depth))
    yield from call_action(ev, value_of(node), ctx, out, globals_, depth)   # "not an action ... can do"
    return frame


def call_action(ev: "Evaluator", term: Term, ctx: Context, out: Round,
                globals_: dict[str, int | float], depth: int) -> Seq:
    """Do the action ``term``; for an action rule, its head's arguments as the rule
    left them (the values of its `?` arguments), else None."""
    t = deref(term)
    name, args = ((t.name, t.args) if type(t) is Struct else
                  (t.name, ()) if type(t) is Atom else (None, ()))
    if name is not None and (name, len(args)) in _TASK_ACTIONS:
        call, task_name = args[0], (args[1] if name == "start_named_task" else None)
        if name == "start_task":
            task_name = qulog_actions.start_task_name(args, ctx, out)
        if not is_ground(call):
            raise TaskError("eval-error", f"{name} needs a ground call, not "
                            f"`{term_text(call)}`", term)
        out.tasks.append(("start", call, task_name))
        return None
    if name == "kill_task" and len(args) == 1:
        out.tasks.append(("kill", None, args[0]))
        return None
    if name in ("remember", "forget") and len(args) == 1:
        items = list_items(args[0])
        if items is None:
            raise TaskError("eval-error", f"{name} needs a list of facts, not "
                            f"`{term_text(args[0])}`")
        items = [resolve(f) for f in items]
        (out.remember if name == "remember" else out.forget).extend(items)
        # the rest of the sequence sees the update at once (sequences.updated)
        updated(ctx, out, items if name == "remember" else [],
                items if name == "forget" else [])
        return None
    if name == "remember_for" and len(args) == 2:
        # remember now; the driver forgets them after Secs seconds (its timers)
        items = list_items(args[0])
        secs = deref(args[1])
        if items is None or not isinstance(secs, (int, float)):
            raise TaskError("eval-error", f"remember_for needs a list of facts and a number "
                            f"of seconds, not `{term_text(resolve(term))}`", term)
        items = [resolve(f) for f in items]
        out.remember.extend(items)
        out.expiring.extend((f, max(0.0, float(secs))) for f in items)
        updated(ctx, out, items, [])
        return None
    if name == "do" and len(args) == 1:
        # do(A): the action term A (checked as an act_term)
        return (yield from call_action(ev, args[0], ctx, out, globals_, depth + 1))
    if name == "start_embedded_agent" and len(args) == 1:
        secs = deref(args[0])
        if not isinstance(secs, (int, float)) or secs <= 0:
            raise TaskError("eval-error", f"start_embedded_agent needs the seconds between "
                            f"percept collections, not `{term_text(secs)}`", term)
        out.tasks.append(("embedded_agent", None, secs))
        return None
    if name == "thread_sleep" and len(args) == 1:
        yield from qulog_actions.sleep(args[0], term, out)
        return None
    rules = ev.program.action_rules((name, len(args))) if name is not None else None
    if not rules and name is not None and qulog_actions.builtin_action(ev, name, args,
                                                                        ctx, out):
        return None
    if not rules and name is not None and ev.program.db.foreign((name, len(args)), "act"):
        raise TaskError("eval-error", ev.program.db.foreign_message((name, len(args))), term)
    if not rules:
        raise TaskError("eval-error", f"`{term_text(term)}` is not an action this agent "
                        "can do", term)
    targs = tuple(args)
    for r in rules:
        scope = r.scope
        frame = first_answer(ctx, [None] * scope.size, r.guard, r.match, targs)
        if frame is None:
            continue
        yield from do_actions(ev, r.actions, scope, frame, ctx, out, globals_, depth + 1)
        if len(frame) < scope.size:
            frame.extend([None] * (scope.size - len(frame)))
        return tuple(resolve(build(o, frame, ctx)) for o in r.outputs)
    raise NoRuleApplies("eval-error", f"no rule of action {name}/{len(args)} applies to "
                        f"`{term_text(term)}`", term)


def run_action(program: "Program", term: Term, facts: Mapping[Any, Any],
               globals_: Mapping[str, int | float],
               mailbox: list[tuple[Term, Term]] | None = None,
               threads: ActionThreads | None = None, now: float = 0.0) -> Round:
    """Run the action rule call ``term`` (a hook: ``handle_message(M, F)``,
    ``resources_hook()``, ...) against the beliefs ``facts``; the belief updates, messages
    and task requests it makes are in the returned round.  Raises :class:`NoRuleApplies`
    when no rule of the action matches, TaskError or EvalError on a fault.

    With ``threads`` (the agent's), an action that has to wait suspends: the agent keeps
    it and resumes it in later rounds (its ``receive`` reads that mailbox); without, it is
    a ``would-block`` error, and ``receive`` reads ``mailbox``."""
    return run_action_values(program, term, facts, globals_, mailbox, threads, now)[0]


def run_action_values(program: "Program", term: Term, facts: Mapping[Any, Any],
                      globals_: Mapping[str, int | float],
                      mailbox: list[tuple[Term, Term]] | None = None,
                      threads: ActionThreads | None = None, now: float = 0.0
                      ) -> tuple[Round, tuple[Term, ...] | None]:
    """:func:`run_action`, and the values the action rule gave its `?` arguments (None
    for a built-in action, or one that suspended)."""
    from teleor.runtime.evaluator import Evaluator
    ev = Evaluator(program, term)
    if threads is not None:
        ev.threads = threads
    elif mailbox is not None:
        ev.threads.mailbox = mailbox    # messages a `receive` in the action may take
    out = Round([], [], [])
    g = dict(globals_)
    ctx = ev._ctx(facts, g)
    values: tuple[Term, ...] | None = None
    if threads is None:
        got = complete(call_action(ev, term, ctx, out, g, 0))
        values = got if isinstance(got, tuple) else None
    else:
        threads.run(lambda c, o: call_action(ev, term, c, o, g, 0), ctx, g, now, out,
                    term_text(term), None)
    return out, values
