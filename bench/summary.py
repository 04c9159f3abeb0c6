"""`make bench`: run every benchmark in bench/, show its output, then one summary table of
the targets each states (a line of its output that says `target ... met` / `NOT met`)."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent


def main() -> int:
    rows: list[tuple[str, str, str]] = []
    status = 0
    for script in sorted(HERE.glob("*.py")):
        if script.name == "summary.py":
            continue
        print(f"== {script.relative_to(HERE.parent)}", flush=True)
        proc = subprocess.run([sys.executable, str(script)], capture_output=True, text=True)
        sys.stdout.write(proc.stdout)
        if proc.returncode != 0:
            sys.stdout.write(proc.stderr)
            rows.append((script.stem, "(the script failed)", "FAILED"))
            status = 1
            continue
        for line in proc.stdout.splitlines():
            m = re.search(r"target (.*?): (met|NOT met)", line)
            if m:
                rows.append((script.stem, m.group(1).strip(), m.group(2)))
    print("\nbenchmark   target                                            result")
    for name, target, result in rows:
        print(f"{name:<11} {target[:49]:<49} {result}")
    return status


if __name__ == "__main__":
    sys.exit(main())
