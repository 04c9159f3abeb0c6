"""The harness's commands (``python -m tests.differential COMMAND``)."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from tests.differential import compare, oracle, ours
from tests.differential.case import Case, load
from tests.differential.script import read_args


def _case(path: str, args_line: str | None, script: str | None) -> Case:
    p = Path(path)
    if p.is_dir():
        return load(p)
    assert script is not None and args_line is not None, "give SCRIPT and --args"
    return Case(p.stem, p.read_text(), Path(script).read_text(), read_args(args_line))


def cmd_run(a: argparse.Namespace) -> int:
    case = _case(a.case, a.args, a.script)
    if a.live or case.oracle is None:
        o = oracle.run(case.program, case.script, case.args)
        if o.refused:
            print("TeleoR 1.0 refuses:\n" + o.refused)
            return 2
        orecs = o.records
    else:
        orecs = oracle.parse_log(case.oracle).records
    emulate = ours.Emulate(**{k: True for k in (a.emulate.split(",") if a.emulate else [])})
    t = ours.run(case.program, case.steps, case.args, emulate=emulate)
    if t.refused:
        print("teleor refuses: " + t.refused)
        return 2
    if a.show:
        for ob in compare.observe(orecs):
            print("\n".join(["1.0", *compare.show_obs(ob)]))
        for ob in compare.observe(t.records):
            print("\n".join(["teleor", *compare.show_obs(ob)]))
    d = compare.first_difference(orecs, t.records)
    if d is None:
        print(f"{case.name}: agree ({len(orecs)} steps)")
        return 0
    if a.emulate:
        print(compare.side_by_side(d))
        return 1
    from tests.differential import harness
    v = harness.explain(case.program, case.steps, case.args, orecs)
    print(f"{case.name}: {v.text()}")
    if v.diff is not None and v.ok:
        print(compare.side_by_side(v.diff))
    return 0 if v.ok else 1


def cmd_record(a: argparse.Namespace) -> int:
    """Run TeleoR 1.0 on each case folder and store its log (oracle.jsonl)."""
    status = 0
    for folder in a.cases:
        case = load(Path(folder))
        o = oracle.run(case.program, case.script, case.args)
        if o.refused:
            print(f"{folder}: TeleoR 1.0 refuses:\n{o.refused}")
            status = 2
            continue
        (Path(folder) / "oracle.jsonl").write_text(o.jsonl())
        print(f"{folder}: recorded {len(o.records)} steps ({o.seconds:.1f} s)")
    return status


def cmd_gen(a: argparse.Namespace) -> int:
    from concurrent.futures import ThreadPoolExecutor

    from tests.differential import harness
    lo, _, hi = a.seeds.partition(":")
    seeds = list(range(int(lo), int(hi))) if hi else [int(lo)]
    if a.show:
        for s in seeds:
            p = harness.prepare(s)
            g = p.generated
            print(f"# seed {s} attempt {p.attempt} {sorted(g.features)}\n{g.program}\n"
                  f"# script ({g.args.line()})\n{g.script}")
        return 0
    t0 = time.monotonic()
    outs = []
    with ThreadPoolExecutor(a.workers) as pool:
        for out in pool.map(harness.check_generated, seeds):
            outs.append(out)
            v = out.verdict
            line = f"seed {out.prepared.seed}: {v.kind} {' '.join(v.names())} ({out.seconds:.1f} s)"
            print(line, flush=True)
            if not v.ok:
                if a.save:
                    where = harness.save_failure(out, Path(a.save))
                    print(f"  saved {where}")
                if a.verbose:
                    print(v.text())
    print(harness.dump(outs))
    print(f"{len(outs)} cases in {time.monotonic() - t0:.0f} s")
    return 0 if all(o.verdict.ok for o in outs) else 1


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m tests.differential")
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run", help="compare a case (folder, or PROGRAM SCRIPT --args ...)")
    r.add_argument("case")
    r.add_argument("script", nargs="?")
    r.add_argument("--args")
    r.add_argument("--live", action="store_true", help="rerun TeleoR 1.0")
    r.add_argument("--show", action="store_true", help="print every step of both")
    r.add_argument("--emulate", help="1.0's ways the harness does around teleor, e.g. "
                   "percept_order,task_requests_at_once")
    r.set_defaults(func=cmd_run)
    rec = sub.add_parser("record", help="run TeleoR 1.0 on case folders, store oracle.jsonl")
    rec.add_argument("cases", nargs="+")
    rec.set_defaults(func=cmd_record)
    g = sub.add_parser("gen", help="generate cases, run them on both, explain")
    g.add_argument("--seeds", default="0:20", help="LO:HI (or one seed)")
    g.add_argument("--workers", type=int, default=2)
    g.add_argument("--save", help="folder for failing cases")
    g.add_argument("--show", action="store_true", help="print the cases, run nothing")
    g.add_argument("-v", "--verbose", action="store_true")
    g.set_defaults(func=cmd_gen)
    a = ap.parse_args(argv)
    return int(a.func(a))


if __name__ == "__main__":
    sys.exit(main())
