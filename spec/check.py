"""`make check`: model-check the arbiter spec, show the checks can fail, run the proofs.

Runs, and prints one table row each:
  * every model (MCTaskArbiter*.cfg but the reachability one): must pass;
  * each invariant of MCTaskArbiterReachability.cfg on its own: must be VIOLATED (the model
    reaches a running task, contention and a queue jump: it is not vacuous);
  * every mutant in spec/mutants (EXPECTED lists them): must violate its property;
  * every Z3 proof in proofs/: must succeed (its own script says what it proves).
Exit status 0 only if every row got what it expected; otherwise the checker's output for
each unexpected row (with its counterexample) is printed.

The checker is TLC when a tla2tools.jar is given (TLA2TOOLS_JAR, or tools/tla2tools.jar,
which `make tlc` fetches and verifies) and java is present; otherwise `tla` from the
tla-checker crate (installed by `make setup` into .tools/).  Every .tla file is also parsed
with `tlatools parse` when that is installed.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SPEC_DIR = ROOT / "spec"
TOOLS = ROOT / ".tools" / "bin"
MAX_STATES = "20000000"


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


def find_checker() -> Checker | None:
    jar = os.environ.get("TLA2TOOLS_JAR") or (str(ROOT / "tools" / "tla2tools.jar")
                                              if (ROOT / "tools" / "tla2tools.jar").exists() else "")
    if jar and shutil.which("java"):
        return Checker("TLC", ["java", "-XX:+UseParallelGC", "-cp", jar, "tlc2.TLC"])
    tla = TOOLS / "tla"
    if tla.exists():
        return Checker("tla-checker", [str(tla)])
    found = shutil.which("tla")
    if found:
        return Checker("tla-checker", [found])
    return None


def find_tlatools() -> str | None:
    t = TOOLS / "tlatools"
    if t.exists():
        return str(t)
    return shutil.which("tlatools")


def run_checker(checker: Checker, spec_text: str, cfg_text: str,
                mc_text: str | None = None) -> Outcome:
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        (d / "TaskArbiter.tla").write_text(spec_text)
        (d / "MCTaskArbiter.tla").write_text(mc_text if mc_text is not None else
                                             (SPEC_DIR / "MCTaskArbiter.tla").read_text())
        (d / "MC.cfg").write_text(cfg_text)
        if checker.name == "TLC":
            argv = checker.argv + ["-config", "MC.cfg", "-workers", "auto", "-cleanup",
                                   "-metadir", str(d / "states"), "MCTaskArbiter"]
        else:
            argv = checker.argv + ["MCTaskArbiter.tla", "--config", "MC.cfg",
                                   "--max-states", MAX_STATES, "--max-depth", "10000"]
        t0 = time.perf_counter()
        proc = subprocess.run(argv, cwd=d, capture_output=True, text=True, timeout=1800)
        seconds = time.perf_counter() - t0
    out = proc.stdout + proc.stderr
    return Outcome(classify(checker, out, proc.returncode), count_states(out), seconds, out)


def classify(checker: Checker, out: str, code: int) -> str:
    patterns = [
        r"Invariant \d+ \((\w+)\) violated", r"Invariant (\w+) is violated",
        r"Action property (\w+) is violated", r"[Pp]roperty violated: (\w+)",
        r"[Pp]roperty (\w+) (?:is )?violated",
    ]
    for pat in patterns:
        m = re.search(pat, out)
        if m:
            return f"violated: {m.group(1)}"
    if re.search(r"Temporal properties were violated", out):
        return "violated: temporal"
    if re.search(r"[Dd]eadlock", out) and code != 0:
        return "deadlock"
    if code == 0 and ("No errors found" in out or "No error has been found" in out):
        return "pass"
    return "error"


def count_states(out: str) -> str:
    for pat in (r"Reachable states: (\d+)", r"States explored: (\d+)",
                r"(\d+) distinct states found"):
        m = re.search(pat, out)
        if m:
            return m.group(1)
    return "-"


def reach_configs(text: str) -> list[tuple[str, str]]:
    """One config per invariant of the reachability config."""
    m = re.search(r"^INVARIANT (.+)$", text, re.M)
    assert m, "MCTaskArbiterReachability.cfg has no INVARIANT line"
    out = []
    for inv in m.group(1).split():
        out.append((inv, text[:m.start()] + f"INVARIANT {inv}" + text[m.end():]))
    return out


def main(argv: list[str] | None = None) -> int:
    global SPEC_DIR
    ap = argparse.ArgumentParser(description="model-check spec/, run mutants and proofs")
    ap.add_argument("--spec-dir", type=Path, default=SPEC_DIR,
                    help="check the spec in this directory instead (default: spec/)")
    ap.add_argument("--only", action="append", default=[], metavar="TEXT",
                    help="run only the rows whose name contains TEXT (repeatable)")
    args = ap.parse_args(argv)
    SPEC_DIR = args.spec_dir.resolve()

    def wanted(row: str) -> bool:
        return not args.only or any(o in row for o in args.only)

    checker = find_checker()
    if checker is None:
        print("check: no model checker: run `make setup` (installs tla-checker into .tools) "
              "or set TLA2TOOLS_JAR to a tla2tools.jar", file=sys.stderr)
        return 2
    print(f"check: model checker: {checker.name} ({' '.join(checker.argv[:1])})")
    rows: list[tuple[str, str, str, float, str, str]] = []
    failures: list[tuple[str, str]] = []

    tlatools = find_tlatools()
    files = [SPEC_DIR / "TaskArbiter.tla", SPEC_DIR / "MCTaskArbiter.tla",
             *sorted((SPEC_DIR / "mutants").glob("*.tla"))]
    if tlatools and wanted("parse all .tla"):
        proc = subprocess.run([tlatools, "parse", *map(str, files)], capture_output=True,
                              text=True)
        ok = proc.returncode == 0
        rows.append(("parse all .tla", "tlatools", str(len(files)), 0.0, "ok",
                     "ok" if ok else "error"))
        if not ok:
            failures.append(("tlatools parse", proc.stdout + proc.stderr))
    elif not tlatools:
        print("check: tlatools not installed; skipping the second parse check")

    spec = (SPEC_DIR / "TaskArbiter.tla").read_text()
    for cfg in sorted(SPEC_DIR.glob("MCTaskArbiter*.cfg")):
        if cfg.stem.endswith("Reachability") or not wanted(cfg.stem):
            continue
        o = run_checker(checker, spec, cfg.read_text())
        rows.append((cfg.stem, checker.name, o.states, o.seconds, "pass", o.result))
        if o.result != "pass":
            failures.append((cfg.stem, o.output))

    reach = SPEC_DIR / "MCTaskArbiterReachability.cfg"
    for inv, text in reach_configs(reach.read_text()):
        if not wanted(f"reach {inv}"):
            continue
        o = run_checker(checker, spec, text)
        want = f"violated: {inv}"
        rows.append((f"reach {inv}", checker.name, o.states, o.seconds, want, o.result))
        if o.result != want:
            failures.append((f"reachability {inv}", o.output))

    for line in (SPEC_DIR / "mutants" / "EXPECTED").read_text().split("\n"):
        if not line.strip():
            continue
        name, model, prop = line.split()
        row = f"mutant {name}" + ("" if model == "MCTaskArbiter3" else f" ({model})")
        if not wanted(row):
            continue
        text = (SPEC_DIR / "mutants" / f"{name}.tla").read_text()
        o = run_checker(checker, text, (SPEC_DIR / f"{model}.cfg").read_text())
        want = f"violated: {prop}"
        rows.append((row, checker.name, o.states, o.seconds, want, o.result))
        if o.result != want:
            failures.append((row, o.output))

    for proof in sorted((ROOT / "proofs").glob("*.py")):
        if not wanted(f"proof {proof.stem}"):
            continue
        t0 = time.perf_counter()
        proc = subprocess.run([sys.executable, str(proof)], capture_output=True, text=True,
                              timeout=1800)
        seconds = time.perf_counter() - t0
        got = "proved" if proc.returncode == 0 else "FAILED"
        m = re.search(r"checked (\d+) obligations", proc.stdout)
        rows.append((f"proof {proof.stem}", "z3", m.group(1) if m else "-", seconds, "proved",
                     got))
        if proc.returncode != 0:
            failures.append((f"proof {proof.stem}", proc.stdout + proc.stderr))

    head = ("model", "checker", "states", "seconds", "expected", "got")
    w = [max([len(head[i])] + [len(r[i]) if isinstance(r[i], str) else 8 for r in rows])
         for i in range(6)]
    print("  ".join(h.ljust(w[i]) for i, h in enumerate(head)))
    for r in rows:
        cells = [r[0], r[1], r[2], f"{r[3]:.1f}", r[4], r[5]]
        mark = "" if r[4] == r[5] else "   <-- UNEXPECTED"
        print("  ".join(c.ljust(w[i]) for i, c in enumerate(cells)) + mark)
    for what, output in failures:
        print(f"\n===== {what}: the checker said:\n{output.strip()}")
    print(f"\ncheck: {len(rows) - len(failures)} of {len(rows)} as expected"
          + ("" if not failures else f"; {len(failures)} NOT"))
    return 0 if not failures else 1


if __name__ == "__main__":
    sys.exit(main())
