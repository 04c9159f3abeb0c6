"""teleor check on the two-arm tower program, with the Z3 guard analysis on.

Wall time of the whole check (parse, names, types, modes, resources, unused definitions
and the Z3 analysis of every procedure, assuming the world constraints of
examples/towers_two_arm.constraints), median of 5 runs in this process, and the same
with --no-z3 for comparison.  Target (issue: teleor check): under 5 s with Z3 on.
"""

from __future__ import annotations

import statistics
import time
from pathlib import Path

from teleor.check import check_program
from teleor.lang.parser import parse_file

PATH = Path(__file__).resolve().parent.parent / "examples" / "towers_two_arm.tr"


def once(z3: bool) -> tuple[float, int]:
    t0 = time.perf_counter()
    result = parse_file(str(PATH))
    checked = check_program(result.program, str(PATH), z3=z3)
    queries = checked.guards.queries if checked.guards is not None else 0
    assert checked.world is not None, "the example's world constraints were not found"
    return time.perf_counter() - t0, queries


def main() -> None:
    with_z3 = [once(True) for _ in range(5)]
    without = [once(False)[0] for _ in range(5)]
    med = statistics.median(t for t, _ in with_z3)
    print(f"teleor check examples/towers_two_arm.tr: {med:.2f} s with Z3 "
          f"({with_z3[0][1]} queries), {statistics.median(without) * 1000:.0f} ms without "
          f"(median of 5)")
    print(f"target check with Z3 < 5 s: {'met' if med < 5 else 'NOT met'}")


if __name__ == "__main__":
    main()
