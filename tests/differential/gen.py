"""The generator of differential cases: small TeleoR 1.0 programs and run1 scripts.

``generate(seed)`` gives one case, the same for the same seed on every machine (one
:class:`random.Random` per case, seeded with the case's seed; nothing else is random).
Two families:

* **one task** (``top()``, with up to three nested procedures): guard order; durative
  actions whose arguments come from percepts and change (``move(N)``, ``move(N + 1)``);
  the rule forms ``or_while W``, ``or_while W min_time T``, ``or_while min_time T``,
  ``commit_while C`` (with and without ``min_time``), the paper's ``until U`` spelled as 1.0
  spells it, ``commit_while (G & not U)``; timed sequences (cycling, and with an untimed
  last element); ``++``/``~+>`` with ``remember``/``forget`` of ``dyn`` beliefs and
  messages to the robot; goal rules ``G ~> ()``; and, now and then, a procedure with no
  catch-all rule;
* **several tasks** (a root ``main()`` that starts two or three tasks with
  ``start_named_task``, on percepts or at once, and kills them with ``kill_task``): each
  task runs ``job(N, R...)``, which enters ``task_atomic`` procedures over one or two
  resources; sometimes a user ``overlapping_resources``; messages.

Scripts use the ``all`` convention or (one in four) ``updates`` with ``r_``/``f_``/
``u_``/``fa_``; each step changes the percepts a little (a fact added or dropped, a
number changed), so that firings continue, refire and change.  Timings are coarse:
``min_time`` and timed-sequence durations are 1.5 s or more, and a program with timers
gets one ``@sleep 2`` step.

Names are chosen so that they are nobody's built-in in Qu-Prolog (``see/1`` is its file
input, for instance: a percept called ``see`` does not consult).
"""

from __future__ import annotations

import random
import re
from dataclasses import dataclass, field

from tests.differential.script import CaseArgs

THINGS = ("a", "b", "c")
TIMES = (1.5, 2.5, 3)


@dataclass
class Generated:
    seed: int
    program: str
    script: str
    args: CaseArgs
    features: set[str] = field(default_factory=set)


# ---------------------------------------------------------------- one task
_PERCEPTS = {
    "spot": ("thing",), "dist": ("thing", "int"), "flag": (), "alarm": (),
    "busy": ("thing",), "level": ("int",),
}
_ACTIONS = {
    "goto": ("thing",), "move": ("int",), "turn": ("thing", "int"), "rest": (),
    "beep": ("thing",), "wave": (),
}


@dataclass
class _Proc:
    name: str
    params: list[tuple[str, str]]      # (variable, type)
    calls: list["_Proc"] = field(default_factory=list)

    @property
    def head(self) -> str:
        return f"{self.name}({', '.join(v for v, _ in self.params)})"

    @property
    def decl(self) -> str:
        return f"{self.name}({', '.join(t for _, t in self.params)})"


class _Single:
    def __init__(self, rng: random.Random) -> None:
        self.r = rng
        self.features: set[str] = set()
        self.timers = False
        self.nvar = 0
        names = list(_PERCEPTS)
        rng.shuffle(names)
        self.percepts = sorted(names[:rng.randint(3, 5)])
        if "spot" not in self.percepts and "dist" not in self.percepts:
            self.percepts[0] = "spot"
            self.percepts.sort()
        self.dyn = rng.random() < 0.5
        self.msgs = rng.random() < 0.4
        # timers cost 1.0's wall clock (a sleep step each): in about half the programs
        self.allow_timers = rng.random() < 0.4
        # relations defined by rules over the percepts, read in guards
        self.rels = "dist" in self.percepts and rng.random() < 0.4
        # facts of the dyn relation in the program text (initial beliefs), and a counter
        self.initial = [f"seen({t})" for t in THINGS if self.dyn and rng.random() < 0.2]
        self.counter = self.dyn and rng.random() < 0.3

    def var(self, base: str) -> str:
        self.nvar += 1
        return f"{base}{self.nvar}"

    # -- guards
    def literal(self, bound: dict[str, str]) -> tuple[str, dict[str, str]]:
        """One positive literal, and the variables it binds."""
        r = self.r
        p = r.choice(self.percepts + (["seen"] if self.dyn else [])
                     + (["nearby", "far"] if self.rels else []))
        types = _PERCEPTS.get(p, ("thing",))
        args: list[str] = []
        new: dict[str, str] = {}
        for t in types:
            same = [v for v, vt in bound.items() if vt == t]
            x = r.random()
            if p == "far":       # rel far(!thing): its argument is given
                self.features.add("defined-relation")
                args.append(r.choice(same) if same and x < 0.6 else r.choice(THINGS))
                continue
            if p == "nearby":
                self.features.add("defined-relation")
            if same and x < 0.3:
                args.append(r.choice(same))
            elif x < 0.55:
                args.append(r.choice(THINGS) if t == "thing" else str(r.randint(0, 6)))
            else:
                v = self.var("T" if t == "thing" else "N")
                new[v] = t
                args.append(v)
        text = f"{p}({', '.join(args)})"
        for v, t in new.items():
            if t == "int" and r.random() < 0.4:
                text += f" & {v} {r.choice(['>', '<', '>=', '=<'])} {r.randint(1, 5)}"
        return text, new

    def negative(self, bound: dict[str, str]) -> str:
        r = self.r
        p = r.choice(self.percepts + (["seen"] if self.dyn else [])
                     + (["nearby", "far"] if self.rels else []))
        types = _PERCEPTS.get(p, ("thing",))
        args = []
        for t in types:
            same = [v for v, vt in bound.items() if vt == t]
            x = r.random()
            if p == "far":
                args.append(r.choice(same) if same and x < 0.6 else r.choice(THINGS))
                continue
            if same and x < 0.4:
                args.append(r.choice(same))
            elif x < 0.7:
                args.append("_")
            else:
                args.append(r.choice(THINGS) if t == "thing" else str(r.randint(0, 6)))
        return f"not {p}({', '.join(args)})"

    def closed(self, bound: dict[str, str]) -> str:
        """A condition with no variable of its own (1.0 requires the variables of an
        ``or_while``/``commit_while`` condition to be bound by the guard): literals over
        bound variables, constants and ``_``, comparisons of bound numbers."""
        r = self.r
        parts: list[str] = []
        for i in range(r.choice([1, 1, 2])):
            if r.random() < 0.25:
                parts.append(self.negative(bound))
                continue
            ints = [v for v, t in bound.items() if t == "int"]
            if ints and r.random() < 0.25:
                parts.append(f"{r.choice(ints)} {r.choice(['>', '<', '>=', '=<'])} "
                             f"{r.randint(1, 5)}")
                continue
            parts.append(self.negative(bound).removeprefix("not "))
        return " & ".join(parts)

    def guard(self, bound: dict[str, str]) -> tuple[str, dict[str, str]]:
        parts: list[str] = []
        b = dict(bound)
        for i in range(self.r.choice([1, 1, 1, 2, 2, 3])):
            if i and self.r.random() < 0.3:
                parts.append(self.negative(b))
            else:
                lit, new = self.literal(b)
                parts.append(lit)
                b.update(new)
        return " & ".join(parts), b

    # -- actions
    def arg(self, t: str, bound: dict[str, str]) -> str:
        same = [v for v, vt in bound.items() if vt == t]
        r = self.r
        if same and r.random() < 0.75:
            v = r.choice(same)
            if t == "int" and r.random() < 0.3:
                self.features.add("function-in-action")
                return f"{v} {r.choice(['+', '*'])} {r.randint(1, 3)}"
            return v
        return r.choice(THINGS) if t == "thing" else str(r.randint(0, 5))

    def action(self, bound: dict[str, str]) -> str:
        name = self.r.choice(list(_ACTIONS))
        return f"{name}({', '.join(self.arg(t, bound) for t in _ACTIONS[name])})"

    def actions(self, bound: dict[str, str]) -> str:
        n = self.r.choice([1, 1, 1, 2])
        acts: list[str] = []
        while len(acts) < n:
            a = self.action(bound)
            if a.split("(")[0] not in [x.split("(")[0] for x in acts]:
                acts.append(a)
        if n == 2:
            self.features.add("parallel-actions")
        return ", ".join(acts)

    def timed(self, bound: dict[str, str], proc: _Proc) -> str:
        self.timers = True
        self.features.add("timed-sequence")
        n = self.r.randint(2, 3)
        els = []
        for i in range(n):
            act = self.action(bound)
            if proc.calls and self.r.random() < 0.25:
                # an element may be a procedure call (refman 6.4): evaluated like a call
                act = self.call(self.r.choice(proc.calls), bound)
                self.features.add("timed-sequence-of-calls")
            if i == n - 1 and self.r.random() < 0.4:
                self.features.add("timed-sequence-untimed-last")
                els.append(act)
            else:
                els.append(f"{act} : {self.r.choice(TIMES)}")
        return "[" + ", ".join(els) + "]"

    def call(self, sub: _Proc, bound: dict[str, str]) -> str:
        self.features.add("nested")
        return f"{sub.name}({', '.join(self.arg(t, bound) for _, t in sub.params)})"

    def aux(self, bound: dict[str, str]) -> str:
        r = self.r
        acts: list[str] = []
        things = [v for v, t in bound.items() if t == "thing"] + list(THINGS)
        for _ in range(r.choice([1, 1, 2])):
            x = r.random()
            if self.dyn and x < 0.4:
                acts.append(f"remember([seen({r.choice(things)})])")
                self.features.add("remember")
            elif self.dyn and x < 0.65:
                acts.append(f"forget([seen({r.choice(things + ['_'])})])")
                self.features.add("forget")
            elif self.msgs:
                ints = [v for v, t in bound.items() if t == "int"] + ["1", "2"]
                acts.append(r.choice([f"note({r.choice(things)}) to robo",
                                      f"tick({r.choice(ints)}) to robo"]))
                self.features.add("message")
        return " ; ".join(acts)

    # -- rules
    def rhs(self, proc: _Proc, bound: dict[str, str], goal: bool) -> str:
        if goal:
            return "()"
        r = self.r
        x = r.random()
        if proc.calls and x < 0.3:
            return self.call(r.choice(proc.calls), bound)
        if self.allow_timers and 0.3 <= x < 0.45:
            return self.timed(bound, proc)
        if 0.45 <= x < 0.5:
            return "()"
        return self.actions(bound)

    def form(self, guard: str, bound: dict[str, str], before: dict[str, str]) -> str:
        r = self.r
        x = r.random()
        if x < 0.55:
            return guard
        if not self.allow_timers and (0.68 <= x < 0.78 or x >= 0.92):
            x = r.choice([0.6, 0.8, 0.9])     # the same forms without min_time
        t = r.choice(TIMES)
        if x < 0.68:
            cond = self.closed(bound)
            self.features.add("or_while")
            return f"{guard} or_while {cond}"
        if x < 0.74:
            cond = self.closed(bound)
            self.features.update({"or_while", "min_time"})
            self.timers = True
            return f"{guard} or_while {cond} min_time {t}"
        if x < 0.78:
            self.features.update({"or_while", "min_time"})
            self.timers = True
            return f"{guard} or_while min_time {t}"
        if x < 0.86:
            cond = self.closed(bound)
            self.features.add("commit_while")
            return f"{guard} commit_while {cond}"
        if x < 0.92:
            # the paper's `G until U` is 1.0's `G commit_while G & not U` (the guard's
            # own variables are bound there: its copy binds nothing new)
            u = self.negative(bound).removeprefix("not ")
            self.features.add("until")
            return f"{guard} commit_while {guard} & not {u}"
        self.timers = True
        self.features.update({"commit_while", "min_time"})
        if x < 0.96:
            cond = self.closed(bound)
            return f"{guard} commit_while {cond} min_time {t}"
        return f"{guard} commit_while min_time {t}"

    def rule(self, text: str, params: dict[str, str]) -> str:
        """A rule with each variable that occurs once written ``_`` (1.0 warns of
        singletons, and a warning fails run1's consult)."""
        counts: dict[str, int] = {}
        for v in _VARS.findall(text):
            counts[v] = counts.get(v, 0) + 1
        return _VARS.sub(lambda m: "_" if counts[m.group()] == 1 and m.group() not in params
                         else m.group(), text)

    def procedure(self, proc: _Proc) -> list[str]:
        r = self.r
        params = dict(proc.params)
        n = r.randint(2, 5)
        lines = [f"{proc.head} {{"]
        catch_all = r.random() > 0.04
        if not catch_all:
            self.features.add("no-catch-all")
        for i in range(n):
            last = i == n - 1
            if last and catch_all:
                guard, bound = "true", dict(params)
            else:
                guard, bound = self.guard(params)
            goal = i == 0 and r.random() < 0.3
            head = guard if goal or guard == "true" else self.form(guard, bound, params)
            if r.random() < 0.12 and not goal and (self.dyn or self.msgs):
                aux = self.aux(bound)
                if aux:
                    self.features.add("~+>")
                    lines.append(self.rule(f"  {head} ~+> {aux}", params))
                    continue
            body = self.rhs(proc, bound, goal)
            if r.random() < 0.25 and (self.dyn or self.msgs):
                aux = self.aux(bound)
                if aux:
                    self.features.add("++")
                    body += f" ++ {aux}"
            lines.append(self.rule(f"  {head} ~> {body}", params))
        if proc.name == "top" and self.counter and len(lines) > 2:
            self.features.add("counter")
            lit, _ = self.literal(params)
            at = r.randint(1, len(lines) - 1)
            lines.insert(at, self.rule(f"  count(C) & C < 2 & {lit} ~+> forget([count(C)]) ; "
                                       f"remember([count(C + 1)])", params))
        lines.append("}")
        return lines

    def program(self) -> str:
        r = self.r
        top = _Proc("top", [])
        subs: list[_Proc] = []
        for i in range(r.choice([0, 1, 1, 2, 3])):
            kind = r.choice([[("X", "thing")], [("M", "int")], [], [("X", "thing"), ("M", "int")]])
            subs.append(_Proc(f"sub{i + 1}", kind))
        top.calls = subs[:2] if subs else []
        for i, s in enumerate(subs):
            s.calls = subs[i + 1:]
        body: list[str] = []
        for p in [top, *subs]:
            body += self.procedure(p)
        head = ["def thing ::= a | b | c"]
        if self.msgs:
            head.append("def message ::= note(thing) | tick(int)")
        head.append("tel_percept " + ", ".join(
            f"{p}({', '.join(_PERCEPTS[p])})" for p in self.percepts))
        head.append("tel_action " + ", ".join(f"{a}({', '.join(t)})"
                                              for a, t in _ACTIONS.items()))
        if self.dyn:
            head.append("dyn seen(thing)" + (", count(int)" if self.counter else ""))
            head += self.initial + (["count(0)"] if self.counter else [])
            if self.initial:
                self.features.add("initial-beliefs")
        if self.rels:
            head += ["rel nearby(?thing)", "nearby(T) <= dist(T, N) & N < 3",
                     "rel far(!thing)", "far(T) <= dist(T, N) & N >= 3"]
        head.append("tel_start top()")
        if subs:
            head.append("tel " + ", ".join(s.decl for s in subs))
        return "\n".join(head + body) + "\n"

    # -- percepts
    def fact(self) -> str:
        r = self.r
        p = r.choice(self.percepts)
        args = [r.choice(THINGS) if t == "thing" else str(r.randint(0, 6))
                for t in _PERCEPTS[p]]
        return f"{p}({', '.join(args)})"

    def next_set(self, cur: list[str]) -> list[str]:
        r = self.r
        out = list(cur)
        for _ in range(r.choice([1, 1, 1, 2])):
            x = r.random()
            if out and x < 0.3:
                out.remove(r.choice(out))
            elif out and x < 0.55:
                i = r.randrange(len(out))
                name = out[i].split("(")[0]
                if _PERCEPTS[name]:
                    out[i] = self._vary(out[i])
            else:
                f = self.fact()
                if f not in out and len(out) < 5:
                    out.insert(r.randrange(len(out) + 1), f)
        if r.random() < 0.1:
            r.shuffle(out)
        return out

    def _vary(self, fact: str) -> str:
        name, _, rest = fact.partition("(")
        args = [a.strip() for a in rest.rstrip(")").split(",")]
        i = self.r.randrange(len(args))
        t = _PERCEPTS[name][i]
        args[i] = self.r.choice(THINGS) if t == "thing" else str(self.r.randint(0, 6))
        return f"{name}({', '.join(args)})"


_VARS = re.compile(r"\b[A-Z][A-Za-z0-9_]*\b")


def _script(g: "_Single | _Multi", updates: bool, timers: bool) -> str:
    """4 to 7 percept steps (6 with several tasks), each changing the percepts (a step that
    changes nothing costs run1 a quiet period and shows nothing), and, with timers, one
    ``@sleep 2`` step (the slow suite's time is mostly 1.0's wall clock)."""
    r = g.r
    steps = r.randint(4, 7 if isinstance(g, _Single) else 6)
    cur: list[str] = []
    lines: list[str] = []
    for i in range(steps):
        nxt = [g.fact() for _ in range(r.randint(0, 2))] if not i else cur
        for _ in range(6):
            if not i or nxt != cur:
                break
            nxt = g.next_set(cur)
        nxt = list(dict.fromkeys(nxt))
        if updates:
            lines.append(_as_updates(r, cur, nxt) if i or nxt else "@raw []")
        else:
            lines.append(", ".join(nxt) if nxt else "@raw []")
        cur = nxt
    if timers:
        lines.insert(r.randint(1, len(lines)), "@sleep 2")
    return "\n".join(lines) + "\n"


def _as_updates(r: random.Random, cur: list[str], nxt: list[str]) -> str:
    """The step from ``cur`` to ``nxt`` as 1.0's update terms."""
    gone = [f for f in cur if f not in nxt]
    new = [f for f in nxt if f not in cur]
    terms: list[str] = []
    for f in new:
        name = f.split("(")[0]
        # one fact of this relation replaced by another: u_, or u_ with a `!` key
        olds = [g for g in gone if g.split("(")[0] == name]
        if olds and r.random() < 0.5:
            old = olds[0]
            gone.remove(old)
            same_rel = [g for g in cur if g.split("(")[0] == name]
            oargs = old.partition("(")[2].rstrip(")").split(", ")
            nargs = f.partition("(")[2].rstrip(")").split(", ")
            if len(same_rel) == 1:
                terms.append(f"u_({f})")
                continue
            if len(nargs) == 2 and oargs[0] == nargs[0] and \
                    sum(1 for g in cur if g.startswith(f"{name}({oargs[0]},")) == 1:
                terms.append(f"u_({name}(!({nargs[0]}), {nargs[1]}))")
                continue
            gone.append(old)
        terms.append(f"r_({f})")
    for f in gone:
        name, _, rest = f.partition("(")
        same_rel = [g for g in cur if g.split("(")[0] == name]
        x = r.random()
        if len(same_rel) == 1 and rest != ")" and x < 0.4:
            pattern = ", ".join("_" for _ in rest.rstrip(")").split(","))
            terms.append(r.choice([f"f_({name}({pattern}))", f"fa_({name}({pattern}))"]))
        else:
            terms.append(f"f_({f})")
    r.shuffle(terms)
    return ", ".join(terms) if terms else "@raw []"


# ---------------------------------------------------------------- several tasks
class _Multi:
    def __init__(self, rng: random.Random) -> None:
        self.r = rng
        self.features: set[str] = {"atomic"}
        self.ntasks = rng.choice([2, 2, 3])
        self.features.add(f"tasks{self.ntasks}")
        self.two = rng.random() < 0.35          # an atomic call over two resources
        self.overlap = rng.random() < 0.25
        self.at_once = rng.random() < 0.4       # tasks started in the first round
        self.kills = rng.random() < 0.5
        self.msgs = rng.random() < 0.3
        self.timers = False
        self.idle = rng.random() < 0.5
        if self.idle:
            # all the tasks there from the start, contending for few resources
            self.features.add("idle-tasks")
            self.at_once = True
        self.res = {n: rng.choice(["r1", "r2", "r3"] if self.ntasks == 3 else ["r1", "r2"])
                    for n in range(1, self.ntasks + 1)}
        if len(set(self.res.values())) == self.ntasks:   # make two tasks share one
            self.res[2] = self.res[1]
        if self.idle and rng.random() < 0.5:
            self.res = {n: "r1" for n in self.res}

    def program(self) -> str:
        r = self.r
        head = ["def res ::= r1 | r2 | r3", "def resource == res", "def jobn ::= 1..3"]
        if self.msgs:
            head.append("def message ::= gone(jobn) | got(jobn) | runs(atom) | waits(atom)")
            self.features.add("message")
        head.append("tel_percept done(jobn), ready(jobn), go(jobn), stop(jobn), hot(res), "
                    "want(jobn)")
        head.append("tel_action use(res, jobn), prep(res, jobn), both(res, res, jobn)")
        starts = ["main()", "job(jobn, res)"] + (["job2(jobn, res, res)"] if self.two else [])
        head.append("tel_start " + ", ".join(starts))
        head.append("tel_atomic work(res, jobn)" + (", work2(res, res, jobn)" if self.two else ""))
        body: list[str] = []
        if self.overlap:
            self.features.add("overlapping_resources")
            clauses = [
                "overlapping_resources(L1, L2) <= R in L1 & R in L2",
                "overlapping_resources(L1, L2) <= r1 in L1 & r2 in L2",
                "overlapping_resources(L1, L2) <= r3 in L1 & R in L2 & R \\= r3",
            ]
            pick = r.sample(clauses, r.randint(1, 2))
            body += pick
        body += self.main()
        body += self.job()
        if self.two:
            body += self.job2()
        body += self.work("work(R, N)", ["R"])
        if self.two:
            body += self.work("work2(R, S, N)", ["R", "S"])
        return "\n".join(head + body) + "\n"

    def start(self, n: int) -> str:
        if self.two and self.r.random() < 0.5:
            other = self.r.choice([x for x in ("r1", "r2", "r3") if x != self.res[n]])
            return f"start_named_task(job2({n}, {self.res[n]}, {other}), j{n})"
        return f"start_named_task(job({n}, {self.res[n]}), j{n})"

    def coordination(self) -> list[str]:
        """Rules of main that read who runs and who waits (messages say so)."""
        r = self.r
        if not self.msgs or r.random() < 0.5:
            return []
        self.features.add("coordination-facts")
        out = []
        n = r.randint(1, self.ntasks)
        if r.random() < 0.5:
            out.append(f"  running(j{n}) ~+> runs(j{n}) to robo")
        if r.random() < 0.5:
            m = r.randint(1, self.ntasks)
            out.append(f"  waiting(j{m}) & task(j{m}, _) ~+> waits(j{m}) to robo")
        return out

    def main(self) -> list[str]:
        r = self.r
        lines = ["main() {"]
        if self.kills and not self.at_once:
            self.features.add("kill_task")
            for n in range(1, self.ntasks + 1):
                if r.random() < 0.6:
                    msg = f" ; gone({n}) to robo" if self.msgs and r.random() < 0.5 else ""
                    lines.append(f"  stop({n}) & task(j{n}, _) ~+> kill_task(j{n}){msg}")
        if self.at_once:
            self.features.add("start-at-once")
            starts = " ; ".join(self.start(n) for n in range(1, self.ntasks + 1))
            lines += self.coordination()
            lines.append(f"  true ~+> {starts}")
        else:
            self.features.add("start-on-percept")
            for n in range(1, self.ntasks + 1):
                stop = f" & not stop({n})" if self.kills else ""
                lines.append(f"  go({n}){stop} & not task(j{n}, _) ~+> {self.start(n)}")
            lines += self.coordination()
            lines.append("  true ~> ()")
        lines.append("}")
        return lines

    def job(self) -> list[str]:
        r = self.r
        lines = ["job(N, R) {", "  done(N) ~> ()"]
        if r.random() < 0.5:
            alt = r.choice(["r1", "r2", "r3"])
            lines.append(f"  hot(R) ~> work({alt}, N)")
            self.features.add("atomic-call-changes")
        if r.random() < 0.3:
            lines.append("  ready(N) & hot(H) ~> work(H, N)")
            self.features.add("atomic-call-changes")
        if self.idle:
            # a task that is idle (in no atomic call) until it wants to work: tasks then
            # ask for resources in turn, in every order (wait order, idle after running)
            lines += ["  want(N) ~> work(R, N)", "  true ~> ()", "}"]
        else:
            lines += ["  true ~> work(R, N)", "}"]
        return lines

    def job2(self) -> list[str]:
        lines = ["job2(N, R, S) {", "  done(N) ~> ()"]
        if self.r.random() < 0.5:
            lines.append("  hot(S) ~> work(R, N)")
        lines += ["  true ~> work2(R, S, N)", "}"]
        return lines

    def work(self, head: str, res: list[str]) -> list[str]:
        r = self.r
        lines = [f"{head} {{", "  done(N) ~> ()"]
        use = f"both({res[0]}, {res[1]}, N)" if len(res) == 2 else f"use({res[0]}, N)"
        prep = f"prep({r.choice(res)}, N)"
        x = r.random()
        ready = "ready(N)"
        if x < 0.3:
            self.features.add("or_while")
            ready = f"ready(N) or_while hot({r.choice(res)})"
        elif x < 0.34:
            self.features.update({"or_while", "min_time"})
            self.timers = True
            ready = f"ready(N) or_while min_time {r.choice(TIMES)}"
        msg = f" ++ got(N) to robo" if self.msgs and r.random() < 0.5 else ""
        lines.append(f"  {ready} ~> {use}{msg}")
        if r.random() < 0.08:
            self.timers = True
            self.features.add("timed-sequence")
            lines.append(f"  hot({res[0]}) ~> [{prep} : {r.choice(TIMES)}, {use} : "
                         f"{r.choice(TIMES)}]")
        lines += [f"  true ~> {prep}", "}"]
        return lines

    # -- percepts
    def fact(self) -> str:
        r = self.r
        p = r.choice(["done", "ready", "ready", "want", "want", "want", "hot"] if self.idle
                     else ["done", "ready", "ready", "go", "go", "stop", "hot"])
        if p == "stop" and not self.kills:
            p = "ready"
        if p == "hot":
            return f"hot({r.choice(['r1', 'r2', 'r3'])})"
        return f"{p}({r.randint(1, self.ntasks)})"

    def next_set(self, cur: list[str]) -> list[str]:
        r = self.r
        out = list(cur)
        for _ in range(r.choice([1, 1, 2])):
            if out and r.random() < 0.35:
                out.remove(r.choice(out))
            else:
                f = self.fact()
                if f not in out and len(out) < 6:
                    out.insert(r.randrange(len(out) + 1), f)
        return out


def generate(seed: int, attempt: int = 0) -> Generated:
    """Candidate ``attempt`` of the case of ``seed`` (the same on every run and machine:
    a string seed is hashed the same way everywhere)."""
    rng = random.Random(f"teleor-diff/{seed}/{attempt}")
    multi = rng.random() < 0.4
    updates = rng.random() < 0.25
    g: _Single | _Multi = _Multi(rng) if multi else _Single(rng)
    program = g.program()
    script = _script(g, updates, g.timers)
    feats = set(g.features)
    feats.add("updates" if updates else "all")
    feats.add("several-tasks" if multi else "one-task")
    if g.timers:
        feats.add("timers")
    call = "main()" if multi else "top()"
    return Generated(seed, program, script,
                     CaseArgs(task=call, convention="updates" if updates else "all"), feats)
