"""TeleoR 1.0, the oracle: where it is built, and one run of a program and script on it.

The oracle is built by ``make oracle`` (``build.sh`` from the TeleoR 1.0 tools folder into
``.tools/teleor1``) and run with the tools' ``run1.sh``.  Where they are looked for:

* the install: ``$TELEOR1_HOME``, else ``.tools/teleor1`` in the repository;
* the tools folder (``build.sh``, ``run1.sh``, ``run1.py``): ``$TELEOR1_TOOLS``, else
  ``../shared/tools/teleor1`` beside the repository (or beside the main checkout a worktree
  belongs to), else ``/work/shared/tools/teleor1``.

A test helper only: nothing in ``teleor/`` imports it.
"""

from __future__ import annotations

import json
import os
import subprocess
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

from tests.differential.script import CaseArgs

ROOT = Path(__file__).resolve().parents[2]
QUIET = 0.05
"""run1's ``--quiet``: the silence (seconds) that ends a step.  Every stored log and every
generated run uses it."""


def _candidates_tools() -> list[Path]:
    out = []
    env = os.environ.get("TELEOR1_TOOLS")
    if env:
        out.append(Path(env))
    out.append(ROOT.parent / "shared" / "tools" / "teleor1")
    out.append(ROOT.parent.parent / "shared" / "tools" / "teleor1")
    out.append(Path("/work/shared/tools/teleor1"))
    return out


def tools_dir() -> Path | None:
    """The TeleoR 1.0 tools folder (build.sh, run1.sh), or None."""
    for c in _candidates_tools():
        if (c / "run1.sh").is_file() and (c / "build.sh").is_file():
            return c
    return None


def home() -> Path:
    """Where the oracle is (or would be) installed."""
    env = os.environ.get("TELEOR1_HOME")
    return Path(env) if env else ROOT / ".tools" / "teleor1"


def available() -> bool:
    """Is the oracle built, and are its tools there?"""
    h = home()
    return (tools_dir() is not None and (h / "qp" / "bin" / "qem").is_file()
            and (h / "qulog" / "bin" / "teleor.qx").is_file())


def missing() -> str:
    """What to do to get the oracle (for tests/needs.py)."""
    if tools_dir() is None:
        return ("the TeleoR 1.0 tools folder (build.sh, run1.sh): set TELEOR1_TOOLS, or put "
                "it at ../shared/tools/teleor1")
    return f"TeleoR 1.0 built at {home()}: run `make oracle`"


@dataclass
class OracleRun:
    """One run on TeleoR 1.0: its per-step records (run1's JSON lines, without the end
    record), or, when the program does not consult or the start command fails (run1 exits
    2), ``refused`` with 1.0's message."""
    records: list[dict[str, object]] = field(default_factory=list)
    refused: str | None = None
    stderr: str = ""
    seconds: float = 0.0
    raw: str = ""                  # run1's output as it printed it

    def jsonl(self) -> str:
        return self.raw or "".join(json.dumps(r) + "\n" for r in self.records)


class OracleError(RuntimeError):
    pass


def run(program: str, script: str, args: CaseArgs, quiet: float = QUIET,
        timeout: float = 300.0, name: str = "program") -> OracleRun:
    """Run ``program`` (TeleoR 1.0 text) on ``script`` (run1's format) on the oracle."""
    for attempt in range(RETRIES + 1):
        try:
            return _run(program, script, args, quiet, timeout, name)
        except _Infrastructure as err:
            if attempt == RETRIES:
                raise OracleError(f"run1 failed {RETRIES + 1} times: {err}") from None
            time.sleep(1 + attempt)
    raise AssertionError("unreachable")


RETRIES = 2
"""run1 runs that fail for want of machine (Pedro or the interpreter did not start in
time on a loaded machine) are tried again this many times."""

_REFUSALS = ("consult failed", "start command failed")


class _Infrastructure(Exception):
    pass


def _run(program: str, script: str, args: CaseArgs, quiet: float, timeout: float,
         name: str) -> OracleRun:
    tools = tools_dir()
    if tools is None or not available():
        raise OracleError(missing())
    env = dict(os.environ, TELEOR1_HOME=str(home()))
    with tempfile.TemporaryDirectory(prefix="teleor-diff-") as tmp:
        prog = Path(tmp) / f"{name}.qlg"
        prog.write_text(program)
        scr = Path(tmp) / "script.txt"
        scr.write_text(script)
        cmd = ["sh", str(tools / "run1.sh"), str(prog), str(scr), *args.words(),
               "--quiet", str(quiet)]
        try:
            proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout,
                                  env=env, cwd=tmp)
        except subprocess.TimeoutExpired as err:
            raise OracleError(f"run1 took more than {timeout} s") from err
    if proc.returncode == 2:
        why = proc.stderr.strip() or proc.stdout.strip()
        if not any(r in why for r in _REFUSALS):
            raise _Infrastructure(why[-500:])
        return OracleRun(refused=why, stderr=proc.stderr)
    if proc.returncode != 0:
        raise OracleError(f"run1 exited {proc.returncode}: {proc.stderr.strip()[-2000:]}")
    return parse_log(proc.stdout, proc.stderr)


def parse_log(text: str, stderr: str = "") -> OracleRun:
    """run1's JSON lines (a stored ``oracle.jsonl`` or a run's output)."""
    out = OracleRun(stderr=stderr, raw=text)
    for line in text.splitlines():
        if not line.strip():
            continue
        rec = json.loads(line)
        if rec.get("end"):
            out.seconds = float(rec.get("total_secs", 0.0))
            continue
        out.records.append(rec)
    return out
