"""`make check`: model-check the arbiter spec, show the checks can fail, run the proofs.

Runs, and prints one line per row as it finishes:
  * every model (MCTaskArbiter*.cfg but the reachability one): must pass; every ASSUME of
    the spec is checked on it too (tla-checker ignores ASSUME, so this script turns each
    into an invariant of the model: a false assumption is the row's verdict);
  * each invariant of MCTaskArbiterReachability.cfg on its own: must be VIOLATED (the model
    reaches a running task, contention, a queue jump, a re-entry and a task that stops:
    it is not vacuous);
  * every mutant in spec/mutants (EXPECTED lists them): must violate its property, checked
    alone on the mutant's model (so that the verdict names it whichever checker runs);
  * every script in proofs/: must succeed (its own docstring says what it proves);
  * with --full (`make check-full`), the slow models of spec/full/ too (must pass), and
    proofs/graph_agreement.py (must succeed; on each mutant of SLOW_PROOFS, must fail).
Each model, reachability and mutant row runs under every checker found: TLC (the
reference) and tla-checker.  When both ran, their verdicts must agree, and so must their
state counts on a row that passes (a violation stops each checker at a point of its own
search, so counts of violated rows are not compared).  Exit status 0 only if every row got
what it expected and the checkers agree; otherwise the checker's output for each
unexpected row (with its counterexample) is printed.

TLC: java with TLA2TOOLS_JAR, or ../shared/tools/tla2tools.jar, or tools/tla2tools.jar (which
`make tlc` fetches).  tla-checker: `tla` in .tools/bin (`make setup`) or on PATH.  Every
.tla file is also parsed with `tlatools parse` when that is installed.
"""

from __future__ import annotations

import argparse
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
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SPEC_DIR = ROOT / "spec"
TOOLS = ROOT / ".tools" / "bin"
MAX_STATES = "20000000"
TIMEOUT = 1800
# proofs too slow for make check's 3 minutes (run with --full), each with the mutants of
# its relation that must make it fail
SLOW_PROOFS = {"graph_agreement": ["acquire_without_free_check", "keep_resources_after_leaving"]}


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


@dataclass
class Row:
    name: str
    spec_text: str
    cfg_text: str
    expected: str
    outcomes: dict[str, Outcome] = field(default_factory=dict)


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


def with_assumptions(mc_text: str, cfg_text: str, spec_text: str) -> tuple[str, str]:
    """The model with each ASSUME as an invariant CheckAssumeK (true in every state iff
    true)."""
    exprs = assumptions(spec_text)
    if not exprs:
        return mc_text, cfg_text
    defs = "".join(f"CheckAssume{k} ==\n    {e}\n" for k, e in enumerate(exprs, 1))
    end = mc_text.rindex("====")
    end = mc_text.rindex("\n", 0, end) + 1
    mc = mc_text[:end] + defs + mc_text[end:]
    names = " ".join(f"CheckAssume{k}" for k in range(1, len(exprs) + 1))
    if re.search(r"^INVARIANT", cfg_text, re.M):
        cfg = re.sub(r"^INVARIANT(.*)$", lambda m: f"INVARIANT{m.group(1)} {names}", cfg_text,
                     count=1, flags=re.M)
    else:
        cfg = cfg_text + f"\nINVARIANT {names}\n"
    return mc, cfg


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
            argv = checker.argv + ["-config", "MC.cfg", "-workers", "1", "-cleanup",
                                   "-metadir", str(d / "states"), "MCTaskArbiter"]
        else:
            argv = checker.argv + ["MCTaskArbiter.tla", "--config", "MC.cfg",
                                   "--max-states", MAX_STATES, "--max-depth", "10000"]
        t0 = time.perf_counter()
        try:
            proc = subprocess.run(argv, cwd=d, capture_output=True, text=True, timeout=TIMEOUT)
            out, code = proc.stdout + proc.stderr, proc.returncode
        except subprocess.TimeoutExpired as err:
            out, code = f"timed out after {TIMEOUT} s\n{err.stdout or ''}", -1
        seconds = time.perf_counter() - t0
    return Outcome(classify(checker, out, code, cfg_text, spec_text), count_states(out),
                   seconds, out)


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
    ap.add_argument("--jobs", type=int, default=2, help="checker runs at once (default 2)")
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
    n_rows = 0
    lock = threading.Lock()

    def line(*cells: str) -> None:
        widths = (46, 12, 9, 8, 28)
        text = "  ".join(c.ljust(w) for c, w in zip(cells, widths)) + "  " + cells[-1] \
            if len(cells) > len(widths) else "  ".join(cells)
        print(text.rstrip(), flush=True)

    tlatools = find_tlatools()
    files = [SPEC_DIR / "TaskArbiter.tla", SPEC_DIR / "MCTaskArbiter.tla",
             *sorted((SPEC_DIR / "mutants").glob("*.tla"))]
    line("row", "checker", "states", "seconds", "expected", "got")
    if tlatools and wanted("parse all .tla"):
        proc = subprocess.run([tlatools, "parse", *map(str, files)], capture_output=True,
                              text=True)
        ok = proc.returncode == 0
        n_rows += 1
        line("parse all .tla", "tlatools", str(len(files)), "0.0", "ok",
             "ok" if ok else "error   <-- UNEXPECTED")
        if not ok:
            failures.append(("tlatools parse", proc.stdout + proc.stderr))
    elif not tlatools:
        print("check: tlatools not installed; skipping the second parse check", flush=True)

    spec = (SPEC_DIR / "TaskArbiter.tla").read_text()
    mc = (SPEC_DIR / "MCTaskArbiter.tla").read_text()
    rows: list[tuple[Row, str]] = []     # (row, MC module text)
    slow = sorted((SPEC_DIR / "full").glob("MCTaskArbiter*.cfg")) if args.full else []
    for cfg in sorted(SPEC_DIR.glob("MCTaskArbiter*.cfg")) + slow:
        if cfg.stem.endswith("Reachability") or not wanted(cfg.stem):
            continue
        m2, c2 = with_assumptions(mc, cfg.read_text(), spec)
        rows.append((Row(cfg.stem, spec, c2, "pass"), m2))
    reach = SPEC_DIR / "MCTaskArbiterReachability.cfg"
    for inv, text in reach_configs(reach.read_text()):
        if wanted(f"reach {inv}"):
            rows.append((Row(f"reach {inv}", spec, text, f"violated: {inv}"), mc))
    for entry in (SPEC_DIR / "mutants" / "EXPECTED").read_text().split("\n"):
        if not entry.strip():
            continue
        name, model, prop = entry.split()
        label = f"mutant {name}" + ("" if model == "MCTaskArbiter3" else f" ({model})")
        if wanted(label):
            text = (SPEC_DIR / "mutants" / f"{name}.tla").read_text()
            cfg_text = only_property((SPEC_DIR / f"{model}.cfg").read_text(), prop)
            rows.append((Row(label, text, cfg_text, f"violated: {prop}"), mc))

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
            line(row.name, checker.name, o.states, f"{o.seconds:.1f}", row.expected,
                 o.result + mark)

    with ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        for row, mc_text in rows:
            n_rows += 1
            for c in checkers:
                fut = pool.submit(run_checker, c, row.spec_text, row.cfg_text, mc_text)
                fut.add_done_callback(lambda f, r=row, c=c: done(r, c, f))

    proof_rows: list[tuple[str, list[str], str]] = []     # (row, argv, expected)
    for proof in sorted((ROOT / "proofs").glob("*.py")):
        if proof.stem in SLOW_PROOFS and not args.full:
            continue
        proof_rows.append((f"proof {proof.stem}", [str(proof)], "proved"))
        for mutant in SLOW_PROOFS.get(proof.stem, []):
            proof_rows.append((f"proof {proof.stem} --mutant {mutant}",
                               [str(proof), "--mutant", mutant], "FAILED"))
    for name, proof_argv, expected in proof_rows:
        if not wanted(name):
            continue
        n_rows += 1
        t0 = time.perf_counter()
        proc = subprocess.run([sys.executable, *proof_argv], capture_output=True, text=True,
                              timeout=TIMEOUT)
        seconds = time.perf_counter() - t0
        got = {0: "proved", 1: "FAILED"}.get(proc.returncode, "undecided")
        m = re.search(r"checked (\d+) (?:obligations|edges)", proc.stdout)
        line(name, "z3", m.group(1) if m else "-", f"{seconds:.1f}",
             expected, got + ("" if got == expected else "   <-- UNEXPECTED"))
        if got != expected:
            failures.append((name, proc.stdout + proc.stderr))

    for what, output in failures:
        print(f"\n===== {what}: the checker said:\n{output.strip()[-6000:]}")
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"\ncheck: {n_rows} rows, {len(failures)} unexpected; "
          f"{time.perf_counter() - started:.0f} s wall time on {os.cpu_count()} cores "
          f"(load average {load:.1f})")
    return 0 if not failures else 1


if __name__ == "__main__":
    sys.exit(main())
