"""The comparison: two logs in run1's shape, read step by step into what both can observe.

Per step and task: the robot actions the task wants after the step (TeleoR 1.0 sends the
whole list; a task that has never sent one, or is gone, wants none); the rule choice of
each call on its stack after the step (``call - N``, and ``wait_choice(C)`` when it waits
at its atomic call C), tracked from the call stacks each system logs when a stack changes;
the new firings the step logged (``fired``/``refired`` lines, in order); the messages sent
to the robot (as a multiset); the percepts and ``dyn`` beliefs (when 1.0 listed them in
that step: it lists them when an evaluation begins after the BeliefStore changed, and not
while a timer is pending); whether a task found no rule to fire, and whether the agent
ended.  Every term is printed one way (:mod:`tests.differential.terms`).

:func:`first_difference` gives the first step at which the two disagree, with what
differs; :func:`side_by_side` prints both at that step.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Any, Iterable

from teleor.logic.terms import list_items
from tests.differential import terms

Record = dict[str, Any]

_LINE = re.compile(r"^(?P<call>.*?)\s*-\s*(?P<rule>\d+)\s+(?P<how>fired|refired|continued)$")
_TASK = re.compile(r"^[a-z][A-Za-z0-9_]*$")
_NO_RULE = re.compile(r"No matching rule for (?P<call>.*) - task (?P<task>\S+) terminated\.")


@dataclass
class Obs:
    """What one system shows after one step."""
    step: int
    percepts: str
    current: dict[str, tuple[str, ...]] = field(default_factory=dict)
    stack: dict[str, tuple[str, ...]] = field(default_factory=dict)
    news: dict[str, tuple[str, ...]] = field(default_factory=dict)
    how: dict[str, tuple[str, ...]] = field(default_factory=dict)   # last report's lines
    messages: tuple[str, ...] = ()
    beliefs: tuple[str, ...] | None = None
    belief_updates: tuple[tuple[str, ...], ...] = ()   # each update's (teleor's log)
    no_rule: dict[str, str] = field(default_factory=dict)   # task -> call with no rule
    dead: bool = False        # 1.0's agent was killed before this step
    warning: str | None = None
    killed: tuple[str, ...] = ()   # tasks a rule killed in this step (teleor's log says)
    outlived: bool = False    # a min_time firing outlived its time (teleor's log says)
    timer: bool = False       # a round of the step asked for a timer (teleor's log says)
    finished: bool = False    # 1.0 sent `finish`: its agent was killed in this step
    stdout: tuple[str, ...] = ()   # what 1.0's interpreter printed in the step
    reports: int = 0          # call stacks logged in the step
    sent: int = 0             # actions messages in the step (1.0's log says)


def stack_line(line: str) -> tuple[str, int | None, str] | None:
    """A call-stack line as (call, rule, fired|refired|continued|wait), or None (the
    ``****`` marker and lines the harness does not compare)."""
    line = line.strip()
    if not line or line.startswith("*"):
        return None
    m = _LINE.match(line)
    if m:
        return terms.canon(m.group("call")), int(m.group("rule")), m.group("how")
    if line.startswith("wait_choice(") and line.endswith(")"):
        return terms.canon(line[len("wait_choice("):-1]), None, "wait"
    return None


def _zero(fact: str) -> str:
    """A zero-arity belief is ``p()`` on both sides (Qu-Prolog lists ``p('$none_')``)."""
    return fact + "()" if re.fullmatch(r"[a-z][A-Za-z0-9_]*", fact) else fact


def _beliefs(text: str | None) -> tuple[str, ...] | None:
    if text is None:
        return None
    text = text.replace("('$none_')", "()")
    try:
        items = list_items(terms.read(text))
    except terms.TermSyntaxError:
        items = None
    if items is None:
        return ("".join(text.split()),)
    return tuple(sorted(_zero(terms.show(f)) for f in items))


def observe(records: Iterable[Record]) -> list[Obs]:
    """The observations of a log (run1's records, or teleor's in the same shape)."""
    out: list[Obs] = []
    current: dict[str, tuple[str, ...]] = {}
    stack: dict[str, tuple[str, ...]] = {}
    dead = False
    for rec in records:
        ob = Obs(int(rec["step"]), str(rec.get("percepts", "")), dead=dead,
                 warning=rec.get("warning"), killed=tuple(rec.get("killed", ())),
                 outlived=bool(rec.get("min_time_outlived")), timer=bool(rec.get("timer")),
                 sent=len(rec.get("sent", [])))
        if "current" in rec:
            for task, acts in rec["current"].items():
                if _TASK.match(task):
                    current[task] = tuple(terms.canon(a) for a in acts)
        news: dict[str, list[list[str]]] = {}
        for report in rec.get("call_stacks", []):
            task = report["task"]
            if not _TASK.match(task):
                continue   # 1.0's kill_task logs the killed task under an unbound name
            lines = [x for x in (stack_line(s) for s in report["stack"]) if x is not None]
            stack[task] = tuple(_choice(x) for x in lines)
            ob.how[task] = tuple(_choice(x) + ("" if x[2] == "wait" else " " + x[2])
                                 for x in lines)
            news.setdefault(task, []).append(
                [f"{d}: {_choice(x)} {x[2]}" for d, x in enumerate(lines)
                 if x[2] in ("fired", "refired", "wait")])
        ob.news = {t: _news(v) for t, v in news.items()}
        ob.reports = sum(len(v) for v in news.values())
        ob.current = dict(current)
        ob.stack = dict(stack)
        ob.messages = tuple(sorted(terms.canon(m) for m in rec.get("messages", [])
                                   if m != "finish"))
        ob.beliefs = _beliefs(rec.get("beliefs"))
        ob.belief_updates = tuple(b for b in (_beliefs(x) for x in rec.get("belief_updates", []))
                                  if b is not None)
        ob.stdout = tuple(rec.get("stdout", []))
        for text in rec.get("stdout", []):
            m = _NO_RULE.search(text)
            if m:
                ob.no_rule[m.group("task")] = terms.canon(m.group("call"))
        for text in rec.get("errors", []):
            task, _, why = text.partition(": ")
            if "[no-fireable-rule]" in why:
                m2 = re.search(r"`(.*)`", why)
                ob.no_rule[task] = terms.canon(m2.group(1)) if m2 else "?"
        ob.finished = "finish" in rec.get("messages", [])
        if ob.finished or ob.no_rule:
            dead = True
        out.append(ob)
    return out


def _news(reports: list[list[str]]) -> tuple[str, ...]:
    """A task's new firings in a step, report by report; a wait that a later report of
    the same step ends is left out (1.0 logs a task that leaves its atomic call and is let
    in again in the same update as waiting in between; teleor's round is the outcome)."""
    out: list[str] = []
    for i, lines in enumerate(reports):
        last = i == len(reports) - 1
        out += [x for x in lines if last or not x.endswith(" wait")]
    return tuple(out)


def _choice(x: tuple[str, int | None, str]) -> str:
    return f"wait_choice({x[0]})" if x[2] == "wait" else f"{x[0]} - {x[1]}"


@dataclass
class Diff:
    """The first step at which the two logs differ, and what differs there."""
    step: int
    fields: list[str]
    oracle: Obs
    ours: Obs

    def summary(self) -> str:
        return f"step {self.step} ({self.oracle.percepts}): {', '.join(self.fields)}"


def _acts(ob: Obs, task: str) -> tuple[str, ...]:
    return ob.current.get(task, ())


def differing(o: Obs, t: Obs) -> list[str]:
    """The fields in which two observations of the same step differ."""
    out: list[str] = []
    tasks = sorted(set(o.current) | set(t.current) | set(o.stack) | set(t.stack))
    for task in tasks:
        if _acts(o, task) != _acts(t, task):
            out.append(f"actions of {task}")
    for task in tasks:
        if o.stack.get(task, ()) != t.stack.get(task, ()):
            out.append(f"stack of {task}")
        elif o.news.get(task, ()) != t.news.get(task, ()):
            out.append(f"firings of {task}")
    if o.messages != t.messages:
        out.append("messages")
    if o.beliefs is not None and o.beliefs != t.beliefs and not (
            t.timer and o.beliefs in t.belief_updates):
        # (1.0 lists its beliefs when an evaluation begins, and not while a timer is
        # pending: with a timer its last listing may be of an earlier update of the step)
        out.append("beliefs")
    if o.no_rule != t.no_rule:
        out.append("no rule")
    if o.finished != t.finished:
        out.append("agent ended")
    return out


def first_difference(oracle: list[Record], ours: list[Record]) -> Diff | None:
    """The first step where the logs differ (None: they agree at every step)."""
    oo, tt = observe(oracle), observe(ours)
    for o, t in zip(oo, tt):
        if o.dead:
            break        # 1.0's agent was killed: nothing after it is comparable
        if o.warning and "timeout" in o.warning:
            return Diff(o.step, ["1.0's step ended on run1's hard timeout"], o, t)
        fields = differing(o, t)
        if fields:
            return Diff(o.step, fields, o, t)
    if len(oo) != len(tt) and not (oo and oo[-1].dead):
        n = min(len(oo), len(tt))
        o = oo[n] if n < len(oo) else Obs(n, "(missing)")
        t = tt[n] if n < len(tt) else Obs(n, "(missing)")
        return Diff(n, ["number of steps"], o, t)
    return None


def show_obs(ob: Obs) -> list[str]:
    lines = [f"  step {ob.step}  {ob.percepts}"]
    for task in sorted(set(ob.current) | set(ob.stack)):
        lines.append(f"    {task}: actions [{', '.join(ob.current.get(task, ()))}]")
        if task in ob.how:
            lines.append(f"      logged: {' > '.join(ob.how[task])}")
        lines.append(f"      stack: {' > '.join(ob.stack.get(task, ())) or '-'}")
        news = ob.news.get(task, ())
        if news:
            more = f"; ... ({len(news) - 12} more)" if len(news) > 12 else ""
            lines.append(f"      new: {'; '.join(news[:12])}{more}")
    if ob.messages:
        lines.append(f"    messages: {', '.join(ob.messages)}")
    lines.append(f"    beliefs: {'(not listed)' if ob.beliefs is None else ', '.join(ob.beliefs)}")
    for task, call in ob.no_rule.items():
        lines.append(f"    {task}: no rule fires for {call}")
    if ob.warning:
        lines.append(f"    warning: {ob.warning}")
    return lines


def side_by_side(diff: Diff) -> str:
    """Both systems at the first differing step, for a failure message."""
    return "\n".join([f"first difference at {diff.summary()}", "TeleoR 1.0:",
                      *show_obs(diff.oracle), "teleor:", *show_obs(diff.ours)])
