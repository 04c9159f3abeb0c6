"""`make check`: model-check the arbiter spec, show the checks can fail, run the proofs.

Runs, and prints one line per row as it finishes:
  * every model (MCTaskArbiter*.cfg but the reachability one): must pass; every ASSUME of
    the spec is checked on it too (TLC checks ASSUME itself; tla-checker ignores ASSUME, so
    for it this script checks each as an invariant of the model's initial states, in a
    run of its own before the model's: a false assumption is the row's verdict);
  * each invariant of MCTaskArbiterReachability.cfg on its own: must be VIOLATED (the model
    reaches a running task, contention, a queue jump, a re-entry and a task that stops:
    it is not vacuous);
  * every mutant in spec/mutants (EXPECTED lists them): must violate its property, checked
    alone on the mutant's model (so that the verdict names it whichever checker runs);
  * every script in proofs/: must succeed (its own docstring says what it proves); for
    proofs/graph_agreement.py, a row for the Z3 relation (must agree with the model
    checker's graph) and one for each mutant of the relation it tells apart (must not);
  * with --full (`make check-full`), the slow models of spec/full/ too (must pass).
Each model, reachability and mutant row runs under every checker found: TLC (the
reference) and tla-checker.  When both ran, their verdicts must agree, and so must their
state counts on a row that passes (a violation stops each checker at a point of its own
search, so counts of violated rows are not compared).  Exit status 0 only if every row got
what it expected and the checkers agree; otherwise the checker's output for each
unexpected row (with its counterexample) is printed.

The runs go to --jobs worker threads (default: one per core), the longest first (EXPECTED_SECONDS),
so that the longest run (tla-checker on MCTaskArbiter4) starts at once and the
others fill the other core.

TLC: java with TLA2TOOLS_JAR, or ../shared/tools/tla2tools.jar, or tools/tla2tools.jar (which
`make tlc` fetches).  tla-checker: `tla` in .tools/bin (`make setup`) or on PATH.  Every
.tla file is also parsed with `tlatools parse` when that is installed.
"""

from __future__ import annotations

import argparse
import functools
import os
import re
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SPEC_DIR = ROOT / "spec"
TOOLS = ROOT / ".tools" / "bin"
MAX_STATES = "20000000"
TIMEOUT = 1800
# the seconds a run takes here (2 cores, nothing else running), roughly: only the order in
# which the runs start depends on it (the longest first); a run not named takes 3 s
EXPECTED_SECONDS = {
    ("MCTaskArbiter4", "tla-checker"): 105, ("MCTaskArbiter3", "tla-checker"): 20,
    ("MCTaskArbiterOverlap", "tla-checker"): 18, ("MCTaskArbiterPaper", "tla-checker"): 12,
    ("mutant first_waiter_only (MCTaskArbiter4)", "tla-checker"): 20,
    ("mutant no_earlier_waiter (MCTaskArbiter3Live)", "tla-checker"): 25,
    ("mutant no_earlier_waiter (MCTaskArbiter3Live)", "TLC"): 18,
    ("mutant idle_entry_ignores_waiters (MCTaskArbiter3Live)", "tla-checker"): 18,
    ("mutant idle_entry_ignores_waiters (MCTaskArbiter3Live)", "TLC"): 15,
    ("MCTaskArbiter4", "TLC"): 14, ("MCTaskArbiter3Live", "tla-checker"): 7,
    ("proof arbiter_induction", "z3"): 35, ("proof graph_agreement", "z3"): 10,
    ("MCTaskArbiter4LiveChanges", "TLC"): 480, ("MCTaskArbiter4LiveChanges", "tla-checker"): 480,
}
# the proof scripts that print a row per relation they check (the real one and its
# mutants): the script's flag for it, and the pattern of each row's line
MULTI_ROW_PROOFS = {
    "graph_agreement": ("--mutants", re.compile(
        r"^graph agreement(?: \(mutant (\w+)\))?: checked (\d+) edges.*: (AGREES|DISAGREES)",
        re.M)),
}


@dataclass
class Checker:
    name: str
    argv: list[str]


@dataclass
class Outcome:
    result: str          # "pass", "violated: NAME", "deadlock", "error"
    states: str
    seconds: float
    output: str
    cpu: float = 0.0     # CPU seconds


@dataclass
class Row:
    name: str
    spec_text: str
    cfg_text: str
    expected: str
    outcomes: dict[str, Outcome] = field(default_factory=dict)
    mc_text: str | None = None      # the MC module (default: spec/'s)
    assume: bool = False            # check the spec's ASSUMEs on the row's model too


def find_jar() -> str | None:
    for cand in (os.environ.get("TLA2TOOLS_JAR") or "",
                 str(ROOT.parent / "shared" / "tools" / "tla2tools.jar"),
                 str(ROOT / "tools" / "tla2tools.jar")):
        if cand and Path(cand).is_file():
            return cand
    return None


def find_checkers() -> list[Checker]:
    """TLC first (the reference), then tla-checker; those present."""
    out = []
    jar = find_jar()
    if jar and shutil.which("java"):
        out.append(Checker("TLC", ["java", "-XX:+UseParallelGC", "-XX:TieredStopAtLevel=1",
                                   "-cp", jar, "tlc2.TLC"]))
    tla = TOOLS / "tla"
    found = str(tla) if tla.exists() else shutil.which("tla")
    if found:
        out.append(Checker("tla-checker", [found]))
    return out


def find_checker() -> Checker | None:
    found = find_checkers()
    return found[0] if found else None


def find_tlatools() -> str | None:
    t = TOOLS / "tlatools"
    if t.exists():
        return str(t)
    return shutil.which("tlatools")


# ---------------------------------------------------------------- ASSUME
def assumptions(spec_text: str) -> list[str]:
    """The expression of every ASSUME of the module (an ASSUME runs on to the next line
    that does not start with white space)."""
    out = []
    lines = spec_text.split("\n")
    i = 0
    while i < len(lines):
        m = re.match(r"ASSUME\s+(.*)$", lines[i])
        if m:
            body = [m.group(1)]
            i += 1
            while i < len(lines) and lines[i][:1] in (" ", "\t") and lines[i].strip():
                body.append(lines[i])
                i += 1
            out.append(re.sub(r"\\\*.*", "", "\n".join(body)).strip())
            continue
        i += 1
    return out


def assumption_model(mc_text: str, cfg_text: str, spec_text: str) -> tuple[str, str] | None:
    """The model that checks each ASSUME of the spec on the constants of a model's config:
    each ASSUME an invariant CheckAssumeK (a constant: true in every state iff true),
    checked on the initial states only (the next-state action stutters); None if the spec
    has no ASSUME."""
    exprs = assumptions(spec_text)
    if not exprs:
        return None
    defs = "".join(f"CheckAssume{k} ==\n    {e}\n" for k, e in enumerate(exprs, 1))
    defs += "AssumeNext == UNCHANGED vars\n"
    end = mc_text.rindex("====")
    end = mc_text.rindex("\n", 0, end) + 1
    mc = mc_text[:end] + defs + mc_text[end:]
    kept = [ln for ln in cfg_text.split("\n")
            if not ln.startswith(("SPECIFICATION", "INIT", "NEXT", "INVARIANT", "PROPERTY"))]
    names = " ".join(f"CheckAssume{k}" for k in range(1, len(exprs) + 1))
    cfg = "\n".join(kept).rstrip("\n") + f"\nINIT Init\nNEXT AssumeNext\nINVARIANT {names}\n"
    return mc, cfg


def run_model(checker: Checker, spec_text: str, cfg_text: str,
              mc_text: str | None = None) -> Outcome:
    """A model row: the model checked, and every ASSUME of the spec on its constants.
    TLC checks ASSUME itself (and stops: "Assumption ... is false"); for tla-checker,
    which ignores ASSUME, the assumptions are checked first, in a run of their own
    (assumption_model): its verdict if one is false, else the model's."""
    mc = mc_text if mc_text is not None else (SPEC_DIR / "MCTaskArbiter.tla").read_text()
    pre = None if checker.name == "TLC" else assumption_model(mc, cfg_text, spec_text)
    if pre is not None:
        first = run_checker(checker, spec_text, pre[1], pre[0])
        if first.result != "pass":
            return first
    o = run_checker(checker, spec_text, cfg_text, mc)
    if pre is not None:
        o.seconds += first.seconds
        o.cpu += first.cpu
    return o


# ---------------------------------------------------------------- running a checker
def run_checker(checker: Checker, spec_text: str, cfg_text: str,
                mc_text: str | None = None) -> Outcome:
    mc = mc_text if mc_text is not None else (SPEC_DIR / "MCTaskArbiter.tla").read_text()
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        (d / "TaskArbiter.tla").write_text(spec_text)
        (d / "MCTaskArbiter.tla").write_text(mc)
        (d / "MC.cfg").write_text(cfg_text)
        if checker.name == "TLC":
            # TLC writes its standard modules (Naturals.tla, TLC.tla, ...) into
            # java.io.tmpdir when it starts: each run gets its own, so that two runs
            # starting together never read each other's half-written files
            argv = (checker.argv[:1] + [f"-Djava.io.tmpdir={d}"] + checker.argv[1:]
                    + ["-config", "MC.cfg", "-workers", "1", "-cleanup",
                       "-metadir", str(d / "states"), "MCTaskArbiter"])
        else:
            argv = checker.argv + ["MCTaskArbiter.tla", "--config", "MC.cfg",
                                   "--max-states", MAX_STATES, "--max-depth", "10000"]
        r = run_timed(argv, d)
    return Outcome(classify(checker, r.out, r.code, cfg_text, spec_text),
                   count_states(r.out), r.seconds, r.out, r.cpu)


@dataclass
class Run:
    out: str         # stdout and stderr
    code: int
    seconds: float   # wall time
    cpu: float       # user + system CPU seconds of the process and its children


def run_timed(argv: list[str], cwd: Path | None = None) -> Run:
    """Run a command to its end (killed after TIMEOUT s) and measure its wall and CPU time
    (the CPU time does not grow when other work shares the cores, the wall time does)."""
    t0 = time.perf_counter()
    with subprocess.Popen(argv, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                          text=True) as proc:
        timed_out = threading.Event()

        def kill() -> None:
            timed_out.set()
            proc.kill()
        timer = threading.Timer(TIMEOUT, kill)
        timer.daemon = True
        timer.start()
        assert proc.stdout is not None
        out = proc.stdout.read()
        _, status, usage = os.wait4(proc.pid, 0)      # reaps it, with its resource usage
        timer.cancel()
        proc.returncode = code = os.waitstatus_to_exitcode(status)
    if timed_out.is_set():
        out, code = f"timed out after {TIMEOUT} s\n{out}", -1
    return Run(out, code, time.perf_counter() - t0, usage.ru_utime + usage.ru_stime)


def temporal_properties(cfg_text: str, spec_text: str) -> list[str]:
    """The config's PROPERTY names that are not action properties ([][A]_v)."""
    names: list[str] = []
    for m in re.finditer(r"^PROPERTY (.+)$", cfg_text, re.M):
        names += m.group(1).split()
    out = []
    for n in names:
        d = re.search(rf"^{n} ==\s*(\S\S\S)", spec_text, re.M)
        if d is None or not d.group(1).startswith("[]["):
            out.append(n)
    return out


def classify(checker: Checker, out: str, code: int, cfg_text: str = "",
             spec_text: str = "") -> str:
    if re.search(r"Assumption line \d+.* is false", out):
        return "violated: ASSUME"
    patterns = [
        r"Invariant \d+ \((\w+)\) violated", r"Invariant (\w+) is violated",
        r"The invariant of (\w+) is equal to FALSE",
        r"Action property (\w+) is violated", r"[Pp]roperty violated: (\w+)",
        r"[Pp]roperty (\w+) (?:is )?violated",
    ]
    for pat in patterns:
        m = re.search(pat, out)
        if m:
            name = m.group(1)
            return "violated: ASSUME" if name.startswith("CheckAssume") else f"violated: {name}"
    if re.search(r"Temporal properties were violated", out):
        # TLC does not name the temporal property: it is the one the config checks
        temporal = temporal_properties(cfg_text, spec_text)
        return f"violated: {temporal[0]}" if len(temporal) == 1 else "violated: temporal"
    if re.search(r"[Dd]eadlock", out) and code != 0:
        return "deadlock"
    if code == 0 and ("No errors found" in out or "No error has been found" in out):
        return "pass"
    return "error"


def count_states(out: str) -> str:
    """The distinct states the checker found (the last figure it printed: TLC prints
    progress lines first, with thousands separators)."""
    for pat in (r"Reachable states: ([\d,]+)", r"States explored: ([\d,]+)",
                r"([\d,]+) distinct states found"):
        found = re.findall(pat, out)
        if found:
            return found[-1].replace(",", "")
    return "-"


def reach_configs(text: str) -> list[tuple[str, str]]:
    """One config per invariant of the reachability config."""
    m = re.search(r"^INVARIANT (.+)$", text, re.M)
    assert m, "MCTaskArbiterReachability.cfg has no INVARIANT line"
    out = []
    for inv in m.group(1).split():
        out.append((inv, text[:m.start()] + f"INVARIANT {inv}" + text[m.end():]))
    return out


def only_property(cfg_text: str, prop: str) -> str:
    """The config checking ``prop`` alone (an invariant or a property of it): a mutant row
    asks whether that property catches the mutant, whatever else might."""
    invs = re.search(r"^INVARIANT (.+)$", cfg_text, re.M)
    kind = "INVARIANT" if invs and prop in invs.group(1).split() else "PROPERTY"
    kept = [ln for ln in cfg_text.split("\n") if not ln.startswith(("INVARIANT", "PROPERTY"))]
    return "\n".join(kept).rstrip("\n") + f"\n{kind} {prop}\n"


def agreement(row: Row) -> str | None:
    """Why the checkers disagree on the row, or None."""
    if len(row.outcomes) < 2:
        return None
    got = {n: o.result for n, o in row.outcomes.items()}
    if len(set(got.values())) > 1:
        return "verdicts differ: " + ", ".join(f"{n} {r}" for n, r in got.items())
    if all(o.result == "pass" for o in row.outcomes.values()):
        states = {n: o.states for n, o in row.outcomes.items()}
        if len(set(states.values())) > 1:
            return "state counts differ: " + ", ".join(f"{n} {s}" for n, s in states.items())
    return None


def run_proof(argv: list[str]) -> Run:
    return run_timed([sys.executable, *argv])


@functools.cache
def multi_row_names(stem: str) -> list[str]:
    """The mutants a multi-row proof checks (its `--list-mutants`)."""
    proc = subprocess.run([sys.executable, str(ROOT / "proofs" / f"{stem}.py"),
                           "--list-mutants"], capture_output=True, text=True, timeout=120)
    return proc.stdout.split()


def proof_results(name: str, proc: Run) -> list[tuple[str, str, str, str]]:
    """The rows of a proof's run: (row, expected, got, count).  A proof script proves
    (exit 0) or fails (exit 1; any other status: undecided).  A multi-row proof prints a
    line per relation it checks: the real one must agree, each mutant must not."""
    stem = name.split()[1]
    multi = MULTI_ROW_PROOFS.get(stem)
    if multi is None:
        got = {0: "proved", 1: "FAILED"}.get(proc.code, "undecided")
        m = re.search(r"checked (\d+) (?:obligations|edges)", proc.out)
        return [(name, "proved", got, m.group(1) if m else "-")]
    out = []
    undecided = proc.code not in (0, 1)
    found = {m.group(1): m for m in multi[1].finditer(proc.out)}
    for mutant in [None, *multi_row_names(stem)]:
        m = found.get(mutant)
        row = name if mutant is None else f"{name} --mutant {mutant}"
        expected = "proved" if mutant is None else "FAILED"
        got = ("undecided" if undecided or m is None else
               "proved" if m.group(3) == "AGREES" else "FAILED")
        out.append((row, expected, got, m.group(2) if m else "-"))
    return out


def main(argv: list[str] | None = None) -> int:
    global SPEC_DIR
    ap = argparse.ArgumentParser(description="model-check spec/, run mutants and proofs")
    ap.add_argument("--spec-dir", type=Path, default=SPEC_DIR,
                    help="check the spec in this directory instead (default: spec/)")
    ap.add_argument("--only", action="append", default=[], metavar="TEXT",
                    help="run only the rows whose name contains TEXT (repeatable)")
    ap.add_argument("--checker", choices=["TLC", "tla-checker"], action="append",
                    help="use only this checker (repeatable; default: every one found)")
    ap.add_argument("--full", action="store_true",
                    help="also check the slow models of spec/full/ (`make check-full`)")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 2,
                    help="checker runs at once (default: one per core)")
    args = ap.parse_args(argv)
    SPEC_DIR = args.spec_dir.resolve()
    started = time.perf_counter()

    def wanted(row: str) -> bool:
        return not args.only or any(o in row for o in args.only)

    checkers = [c for c in find_checkers() if not args.checker or c.name in args.checker]
    if not checkers:
        print("check: no model checker: set TLA2TOOLS_JAR to a tla2tools.jar (with java), "
              "or run `make setup` (installs tla-checker into .tools)", file=sys.stderr)
        return 2
    print("check: model checkers: " + ", ".join(c.name for c in checkers)
          + ("" if len(checkers) > 1 else " (only one: no cross-check)"), flush=True)
    failures: list[tuple[str, str]] = []
    cpu: list[tuple[float, str]] = []       # (CPU seconds, run) of every run
    n_rows = 0
    lock = threading.Lock()

    def line(*cells: str) -> None:
        widths = (60, 12, 9, 8, 6, 28)
        text = "  ".join(c.ljust(w) for c, w in zip(cells, widths)) + "  " + cells[-1] \
            if len(cells) > len(widths) else "  ".join(cells)
        print(text.rstrip(), flush=True)

    tlatools = find_tlatools()
    files = [SPEC_DIR / "TaskArbiter.tla", SPEC_DIR / "MCTaskArbiter.tla",
             *sorted((SPEC_DIR / "mutants").glob("*.tla"))]
    line("row", "checker", "states", "seconds", "cpu", "expected", "got")
    if tlatools and wanted("parse all .tla"):
        proc = subprocess.run([tlatools, "parse", *map(str, files)], capture_output=True,
                              text=True)
        ok = proc.returncode == 0
        n_rows += 1
        line("parse all .tla", "tlatools", str(len(files)), "0.0", "-", "ok",
             "ok" if ok else "error   <-- UNEXPECTED")
        if not ok:
            failures.append(("tlatools parse", proc.stdout + proc.stderr))
    elif not tlatools:
        print("check: tlatools not installed; skipping the second parse check", flush=True)

    spec = (SPEC_DIR / "TaskArbiter.tla").read_text()
    mc = (SPEC_DIR / "MCTaskArbiter.tla").read_text()
    rows: list[Row] = []
    slow = sorted((SPEC_DIR / "full").glob("MCTaskArbiter*.cfg")) if args.full else []
    for cfg in sorted(SPEC_DIR.glob("MCTaskArbiter*.cfg")) + slow:
        if cfg.stem.endswith("Reachability") or not wanted(cfg.stem):
            continue
        rows.append(Row(cfg.stem, spec, cfg.read_text(), "pass", mc_text=mc, assume=True))
    reach = SPEC_DIR / "MCTaskArbiterReachability.cfg"
    for inv, text in reach_configs(reach.read_text()):
        if wanted(f"reach {inv}"):
            rows.append(Row(f"reach {inv}", spec, text, f"violated: {inv}", mc_text=mc))
    for entry in (SPEC_DIR / "mutants" / "EXPECTED").read_text().split("\n"):
        if not entry.strip():
            continue
        name, model, prop = entry.split()
        label = f"mutant {name}" + ("" if model == "MCTaskArbiter3" else f" ({model})")
        if wanted(label):
            text = (SPEC_DIR / "mutants" / f"{name}.tla").read_text()
            cfg_text = only_property((SPEC_DIR / f"{model}.cfg").read_text(), prop)
            rows.append(Row(label, text, cfg_text, f"violated: {prop}", mc_text=mc))

    def done(row: Row, checker: Checker, fut: Future[Outcome]) -> None:
        o = fut.result()
        with lock:
            row.outcomes[checker.name] = o
            mark = "" if o.result == row.expected else "   <-- UNEXPECTED"
            if o.result != row.expected:
                failures.append((f"{row.name} ({checker.name})", o.output))
            if len(row.outcomes) == len(checkers):
                why = agreement(row)
                if why:
                    mark += f"   <-- CHECKERS DISAGREE: {why}"
                    failures.append((f"{row.name}: the checkers disagree", why))
                elif len(checkers) > 1:
                    mark += "   (checkers agree)"
            cpu.append((o.cpu, f"{row.name} ({checker.name})"))
            line(row.name, checker.name, o.states, f"{o.seconds:.1f}", f"{o.cpu:.1f}",
                 row.expected, o.result + mark)

    def proof_done(name: str, fut: Future[Run]) -> None:
        proc = fut.result()
        results = proof_results(name, proc)
        with lock:
            cpu.append((proc.cpu, name))
            for row_name, expected, got, count in results:
                line(row_name, "z3", count, f"{proc.seconds:.1f}", f"{proc.cpu:.1f}",
                     expected, got + ("" if got == expected else "   <-- UNEXPECTED"))
                if got != expected:
                    failures.append((row_name, proc.out))

    jobs: list[tuple[float, int, Callable[[], None]]] = []     # (seconds, rank, submit)
    with ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        def model_job(row: Row, c: Checker) -> Callable[[], None]:
            def submit() -> None:
                run = run_model if row.assume else run_checker
                fut = pool.submit(run, c, row.spec_text, row.cfg_text, row.mc_text)
                fut.add_done_callback(lambda f: done(row, c, f))
            return submit

        def proof_job(name: str, argv: list[str]) -> Callable[[], None]:
            def submit() -> None:
                fut = pool.submit(run_proof, argv)
                fut.add_done_callback(lambda f: proof_done(name, f))
            return submit

        for row in rows:
            n_rows += 1
            for c in checkers:
                jobs.append((EXPECTED_SECONDS.get((row.name, c.name), 3.0), len(jobs),
                             model_job(row, c)))
        for proof in sorted((ROOT / "proofs").glob("*.py")):
            name = f"proof {proof.stem}"
            multi = MULTI_ROW_PROOFS.get(proof.stem)
            if not (wanted(name) or (multi and any(name in o for o in args.only))):
                continue
            argv = [str(proof), *([multi[0]] if multi else [])]
            n_rows += 1 + (len(multi_row_names(proof.stem)) if multi else 0)
            jobs.append((EXPECTED_SECONDS.get((name, "z3"), 3.0), len(jobs),
                         proof_job(name, argv)))
        # the longest first: the last to start then are short, and the cores end together
        for _, _, submit in sorted(jobs, key=lambda j: (-j[0], j[1])):
            submit()

    for what, output in failures:
        print(f"\n===== {what}: the checker said:\n{output.strip()[-6000:]}")
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"\ncheck: {n_rows} rows, {len(failures)} unexpected; "
          f"{time.perf_counter() - started:.0f} s wall time on {os.cpu_count()} cores "
          f"(load average {load:.1f})")
    if cpu:
        # what the runs would take alone: the cores shared by nothing else, the wall time
        # is at least the longest run's CPU time and the total CPU time over the cores
        total, (longest, which) = sum(c for c, _ in cpu), max(cpu)
        jobs = max(1, min(args.jobs, os.cpu_count() or 1))
        print(f"check: {total:.0f} s of CPU in {len(cpu)} runs, the longest {longest:.0f} s "
              f"({which}); alone on {jobs} cores, at least {max(longest, total / jobs):.0f} "
              f"s of wall time")
    return 0 if not failures else 1


if __name__ == "__main__":
    sys.exit(main())
