"""One differential check: teleor's log against TeleoR 1.0's, the differences explained.

:func:`explain` compares the two logs step by step (:mod:`tests.differential.compare`); at
the first difference it asks the list of known differences (:mod:`tests.differential.known`)
whether it is one of them -- first by emulating 1.0's way of doing something around teleor
and comparing again (the comparison then goes on, so that a later difference is found
too), then by the classifiers, which end the comparison at that step.  A difference no
entry explains is *unexplained*: a failure.

:func:`prepare` turns a generated seed into a case teleor's log is sure of: a candidate
whose teleor log changes when the steps take other lengths of time (so 1.0's wall-clock
jitter could decide it), in which a ``min_time`` firing outlives its time (1.0 then wakes
its evaluator without pause and no step ends), or whose belief updates trigger each other
without end (1.0 then evaluates for ever; teleor stops after 20 rounds at one instant), is
replaced by the next candidate of the same seed.  :func:`check_generated` runs one
prepared case on both systems.
"""

from __future__ import annotations

import itertools
import json
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Iterator

from teleor.runtime.evaluator import Program
from tests.differential import compare, gen, known, oracle, ours
from tests.differential.case import Case
from tests.differential.script import CaseArgs, Step, read_script

ATTEMPTS = 40


@dataclass
class Verdict:
    """How a case came out.  ``kind``: ``agree`` (no difference at all), ``known`` (only
    listed differences: ``listed``), ``unexplained`` (``diff`` is the first difference no
    entry explains), ``oracle-refuses`` (1.0 does not consult the program: for a generated
    case, a bug of the generator), ``teleor-refuses`` (teleor cannot load a program 1.0
    runs), ``not-comparable`` (1.0's run broke down: a step hit run1's hard timeout)."""
    kind: str
    listed: list[tuple[str, int]] = field(default_factory=list)
    diff: compare.Diff | None = None
    detail: str = ""
    steps: int = 0

    @property
    def ok(self) -> bool:
        return self.kind in ("agree", "known")

    def names(self) -> list[str]:
        return [n for n, _ in self.listed]

    def text(self) -> str:
        if self.kind == "agree":
            return f"agree ({self.steps} steps)"
        shown = ", ".join(f"{n} at step {s}" for n, s in self.listed)
        if self.kind == "known":
            return f"listed differences only: {shown}"
        head = f"{self.kind}" + (f" (after {shown})" if shown else "")
        if self.diff is not None:
            return head + "\n" + compare.side_by_side(self.diff)
        return head + (": " + self.detail if self.detail else "")


def explain(program_text: str, steps: list[Step], args: CaseArgs,
            oracle_records: list[dict[str, object]]) -> Verdict:
    """Compare teleor's run of the case with 1.0's log and account for every difference."""
    loaded = ours.load(program_text)
    if isinstance(loaded, str):
        return Verdict("teleor-refuses", detail=loaded)
    program = loaded
    emulate = ours.PLAIN
    listed: list[tuple[str, int]] = []
    run = ours.run(program_text, steps, args, program=program)
    if run.refused:
        return Verdict("teleor-refuses", detail=run.refused)
    while True:
        d = compare.first_difference(oracle_records, run.records)
        if d is None:
            return Verdict("known" if listed else "agree", listed, steps=len(steps))
        if d.oracle.warning and "timeout" in d.oracle.warning:
            # (a min_time firing that outlived its time: 1.0 loops; prepare() avoids it)
            return Verdict("not-comparable", listed, d,
                           f"1.0's step {d.step} ended on run1's hard timeout")
        # the fewest emulations (none first) under which the step agrees, or under which
        # what still differs there is one a classifier recognises
        found: tuple[tuple[known.Known, ...], ours.Emulate, ours.TeleorRun,
                     tuple[str, compare.Diff] | None] | None = None
        variants: list[tuple[tuple[known.Known, ...], ours.Emulate, ours.TeleorRun]] = []
        diffs: list[compare.Diff | None] = []
        for combo, e2, r2 in _variants(program_text, steps, args, program, emulate, run):
            variants.append((combo, e2, r2))      # (run one at a time: most stop early)
            d2 = compare.first_difference(oracle_records, r2.records)
            diffs.append(d2)
            if d2 is None or d2.step > d.step:      # emulations that settle it
                found = (combo, e2, r2, None)
                break
        for (combo, e2, r2), d2 in zip(variants, diffs):   # else what classifiers say
            if found is not None:
                break
            if d2 is None or d2.step != d.step:
                continue
            ctx = known.Context(program, compare.observe(oracle_records),
                                compare.observe(r2.records), d2)
            name = next((k.name for k in known.ALL
                         if k.recognise is not None and k.recognise(ctx)), None)
            if name is not None:
                found = (combo, e2, r2, (name, d2))
        if found is None:
            return Verdict("unexplained", listed, d, steps=len(steps))
        combo, emulate, run, recognised = found
        listed += [(k.name, d.step) for k in combo]
        if recognised is not None:
            listed.append((recognised[0], d.step))
            return Verdict("known", listed, recognised[1], steps=len(steps))


def _variants(program_text: str, steps: list[Step], args: CaseArgs, program: Program,
              emulate: ours.Emulate, run: ours.TeleorRun
              ) -> Iterator[tuple[tuple[known.Known, ...], ours.Emulate, ours.TeleorRun]]:
    """The run as it is, then with each set of emulations not yet on, fewest first."""
    yield (), emulate, run
    off = [k for k in known.ALL if k.emulate is not None and not getattr(emulate, k.emulate)]
    for n in range(1, len(off) + 1):
        for combo in itertools.combinations(off, n):
            e2 = replace(emulate, **{k.emulate: True for k in combo if k.emulate})
            yield combo, e2, ours.run(program_text, steps, args, program=program, emulate=e2)


# ---------------------------------------------------------------- generated cases
@dataclass
class Prepared:
    seed: int
    attempt: int
    generated: gen.Generated
    rejected: dict[str, int] = field(default_factory=dict)

    def case(self) -> Case:
        g = self.generated
        return Case(f"gen-{self.seed}", g.program, g.script, g.args,
                    readme=f"Generated case, seed {self.seed} (attempt {self.attempt}); "
                           f"covers: {', '.join(sorted(g.features))}.")


def prepare(seed: int) -> Prepared:
    """The first candidate of ``seed`` whose teleor log is sure (module text)."""
    rejected: dict[str, int] = {}
    for attempt in range(ATTEMPTS):
        g = gen.generate(seed, attempt)
        steps = read_script(g.script)
        loaded = ours.load(g.program)
        if isinstance(loaded, str):      # teleor cannot load it: compare it anyway
            return Prepared(seed, attempt, g, rejected)
        base = ours.run(g.program, steps, g.args, program=loaded)
        if base.refused:
            return Prepared(seed, attempt, g, rejected)
        if "several-tasks" in g.features:
            g, base = _eventful(g, loaded, base)
            steps = read_script(g.script)
        if any(r.get("min_time_outlived") for r in base.records):
            rejected["min-time-outlived"] = rejected.get("min-time-outlived", 0) + 1
            continue
        if any(r.get("belief_loop") for r in base.records):
            rejected["belief-loop"] = rejected.get("belief-loop", 0) + 1
            continue
        if "timers" in g.features and not all(compare.first_difference(
                base.records, ours.run(g.program, steps, g.args, clock, program=loaded).records)
                is None for clock in ours.OTHER_CLOCKS):   # (no timer: no clock to hang on)
            rejected["timing-sensitive"] = rejected.get("timing-sensitive", 0) + 1
            continue
        return Prepared(seed, attempt, g, rejected)
    raise RuntimeError(f"seed {seed}: no usable candidate in {ATTEMPTS} attempts: {rejected}")


def _eventful(g: gen.Generated, program: Program, base: ours.TeleorRun
              ) -> tuple[gen.Generated, ours.TeleorRun]:
    """The script without its percept steps that change no task's stack in teleor's run
    (at least four steps are kept).  For a program with task_atomic procedures such a step
    costs run1 a second: 1.0's resources evaluator logs nothing when no stack changes, so
    run1 waits out its grace period."""
    lines = [x for x in g.script.splitlines() if x.strip()]
    while len(lines) > 4:
        quiet = next((i for i, rec in enumerate(base.records)
                      if i and not rec["call_stacks"] and not rec["percepts"].startswith("@")),
                     None)
        if quiet is None:
            break
        del lines[quiet]
        g = replace(g, script="\n".join(lines) + "\n")
        base = ours.run(g.program, read_script(g.script), g.args, program=program)
    return g, base


@dataclass
class Outcome:
    prepared: Prepared
    verdict: Verdict
    oracle_log: str = ""
    seconds: float = 0.0


def check_generated(seed: int) -> Outcome:
    """Prepare the case of ``seed``, run it on TeleoR 1.0 and explain the comparison."""
    t0 = time.monotonic()
    p = prepare(seed)
    g = p.generated
    o = oracle.run(g.program, g.script, g.args)
    if o.refused is not None:
        v = Verdict("oracle-refuses", detail=o.refused)
        return Outcome(p, v, "", time.monotonic() - t0)
    v = explain(g.program, read_script(g.script), g.args, o.records)
    return Outcome(p, v, o.jsonl(), time.monotonic() - t0)


def save_failure(out: Outcome, folder: Path) -> Path:
    """Keep a failing generated case (program, script, args, 1.0's log, the verdict) as a
    case folder, for replay (``python -m tests.differential run FOLDER``) and shrinking by
    hand."""
    case = out.prepared.case()
    case.oracle = out.oracle_log or None
    where = folder / case.name
    case.save(where)
    (where / "verdict.txt").write_text(out.verdict.text() + "\n")
    return where


def summary(outcomes: list[Outcome]) -> dict[str, object]:
    """Counts: cases run, agreeing, and differing by category (each listed difference by
    name, the rest by kind)."""
    by: dict[str, int] = {}
    for out in outcomes:
        v = out.verdict
        if v.kind == "known":
            for name in dict.fromkeys(v.names()):
                by[name] = by.get(name, 0) + 1
        elif v.kind != "agree":
            by[v.kind] = by.get(v.kind, 0) + 1
    pending: dict[str, list[int]] = {k.name: [] for k in known.PENDING}
    for out in outcomes:
        for name in dict.fromkeys(out.verdict.names()):
            if name in pending:
                pending[name].append(out.prepared.seed)
    return {"run": len(outcomes),
            "agree": sum(1 for o in outcomes if o.verdict.kind == "agree"),
            "only listed differences": sum(1 for o in outcomes if o.verdict.kind == "known"),
            "failing": sum(1 for o in outcomes if not o.verdict.ok),
            "by difference": dict(sorted(by.items())),
            "seeds showing a pending difference": {k: v for k, v in pending.items() if v}}


def dump(outcomes: list[Outcome]) -> str:
    return json.dumps(summary(outcomes), indent=1)
