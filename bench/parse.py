"""Parse throughput: a generated 5,000-line TeleoR program, median of repeated runs.

Target (issue: front end): the whole file in under 1 s on the project's 2-core machine.
"""

from __future__ import annotations

import statistics
import time

from teleor.lang import parser

TARGET_S = 1.0


def generate(lines: int) -> str:
    """A program of about ``lines`` lines: declarations, relation rules, procedures."""
    out = ["block ::= 1..1000", "arm ::= arm1 | arm2", "table ::= table1 | table2 | shared",
           "loc ::= table | block", "percept on: (block, loc), holding: (arm, block)",
           "resource arm | table", "durative pickup: (arm, block, table)",
           "durative putdown: (arm, loc, table)"]
    i = 0
    while len(out) < lines:
        out += [
            f"% group {i}",
            f"rel reach{i}(?arm, !block, ?table)",
            f"reach{i}(Arm, Blk, Tab) <= on(Blk, Tab) & type(Tab, table) & Arm \\= arm{i % 3}",
            f"reach{i}(Arm, Blk, Tab) <= on(Blk, B) & type(B, block) & reach{i}(Arm, B, Tab)",
            f"count{i}(N) <= L = [B :: on(B, table1)] & length(L, N) & N >= {i}",
            f"move{i}: (arm, block, loc, table)",
            f"move{i}(Arm, Blk, Loc, LocTab) {{",
            "  on(Blk, Loc) ~> ()",
            f"  reach{i}(Arm, Blk, BlkTab) while holding(Arm, Blk) min 2 ~>",
            "    pickup(Arm, Blk, BlkTab)",
            "  holding(Arm, Blk) & not on(_, Loc) ~> putdown(Arm, Loc, LocTab) ++ "
            f"remember([moved({i})])",
            "  true ~> [pickup(Arm, Blk, shared):2, putdown(Arm, shared, shared)]",
            "}",
            "",
        ]
        i += 1
    return "\n".join(out) + "\n"


def main() -> None:
    text = generate(5000)
    n_lines = text.count("\n")
    parser.parse_text("p.\n")  # load the grammar (cached) outside the timing
    times = []
    for _ in range(7):
        t0 = time.perf_counter()
        result = parser.parse_text(text, "bench.tr")
        times.append(time.perf_counter() - t0)
    assert result.ok, [d.message for d in result.diagnostics[:3]]
    med = statistics.median(times)
    print(f"parse: {n_lines} lines, {len(text) / 1024:.0f} KiB, {len(result.program.items)} items")
    print(f"parse: median {med:.3f} s over {len(times)} runs "
          f"(min {min(times):.3f}, max {max(times):.3f})")
    print(f"parse: {n_lines / med:,.0f} lines/s; target < {TARGET_S:.1f} s for the file: "
          f"{'met' if med < TARGET_S else 'NOT met'} ({med / TARGET_S:.2f} of the budget)")


if __name__ == "__main__":
    main()
