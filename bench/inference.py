"""Inference speed: the tower program's guards and naive reverse, ours against SWI-Prolog.

(a) the guards `tower`, `sub_tower`, `clear` as makeTower asks them (arguments bound by the
    task call) on a world of N blocks stacked on table1, N = 10, 100, 1000;
(b) naive reverse of a 30-element list (496 logical inferences a call): LIPS.

Each figure is the median over repeated batches.  SWI-Prolog (`swipl`, Debian's
swi-prolog-nox) runs the same program; the bench installs it with apt-get if it is missing
and the machine allows, and otherwise prints our figures alone.
Targets (issue 21, ratios measured in this one run): the tower guard within 5x of
SWI-Prolog over 10 and over 100 blocks; linear: its ratio at 1000 blocks at most 1.5x its
ratio at 10; naive reverse within 50x of SWI.  Each is printed as `target ...: met` or
`NOT met` (bench/summary.py collects them), with the medians it compares.
"""

from __future__ import annotations

import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.setrecursionlimit(100_000)

from teleor.lang.parser import parse  # noqa: E402
from teleor.logic.compile import FactTable  # noqa: E402
from teleor.logic.solve import Engine  # noqa: E402
from teleor.logic.terms import Atom  # noqa: E402

OURS = (Path(__file__).with_name("tower.qlg")).read_text()
"""The program (bench/tower.qlg; tests/logic/test_det.py reads it too)."""

SWI = r"""
:- set_prolog_flag(stack_limit, 2_000_000_000).
:- dynamic on/2.
tab(table1). tab(table2). tab(shared).
sub_tower([B], T) :- on(B, T), tab(T).
sub_tower([B, Below|Bs], T) :- on(B, Below), sub_tower([Below|Bs], T).
clear(B) :- \+ on(_, B).
tower([B|Bs], T) :- clear(B), sub_tower([B|Bs], T).
app([], L, L).
app([H|T], L, [H|R]) :- app(T, L, R).
nrev([], []).
nrev([H|T], R) :- nrev(T, RT), app(RT, [H], R).
world(N) :- retractall(on(_, _)), assertz(on(1, table1)),
    forall(between(2, N, I), (J is I - 1, assertz(on(I, J)))).
down(N, L) :- numlist(1, N, Up), reverse(Up, L).
time_goal(Name, N, G, Reps) :-
    findall(T, (between(1, 7, _), get_time(T0),
                forall(between(1, Reps, _), once(G)), get_time(T1), T is (T1 - T0) / Reps), Ts),
    msort(Ts, S), nth0(3, S, Med), format("~w ~w ~15f~n", [Name, N, Med]).
bench(N, Reps) :- world(N), down(N, L),
    time_goal(tower, N, tower(L, table1), Reps),
    time_goal(sub_tower, N, sub_tower(L, table1), Reps),
    time_goal(clear, N, clear(N), Reps).
main :- bench(10, 20000), bench(100, 2000), bench(1000, 200),
    numlist(1, 30, L30), time_goal(nrev, 30, nrev(L30, _), 5000), halt.
:- initialization(main).
"""

SIZES = (10, 100, 1000)


def median_per_call(fn: object, reps: int) -> float:
    times = []
    for _ in range(7):
        t0 = time.perf_counter()
        for _ in range(reps):
            fn()  # type: ignore[operator]
        times.append((time.perf_counter() - t0) / reps)
    return statistics.median(times)


def ours() -> dict[tuple[str, int], float]:
    engine = Engine(parse(OURS))
    out: dict[tuple[str, int], float] = {}
    for n in SIZES:
        rows = [(1, Atom("table1"))] + [(i, i - 1) for i in range(2, n + 1)]
        facts = {("on", 2): FactTable(rows)}
        blocks = ", ".join(str(i) for i in range(n, 0, -1))
        reps = max(20, 20000 // n)
        for name, text in (("tower", f"tower([{blocks}], table1)"),
                           ("sub_tower", f"sub_tower([{blocks}], table1)"),
                           ("clear", f"clear({n})")):
            q = engine.query(text)
            assert q.holds(facts), text
            out[(name, n)] = median_per_call(lambda q=q: q.holds(facts), reps)
    q = engine.query("nrev([" + ", ".join(map(str, range(1, 31))) + "], R)")
    assert q.holds({})
    out[("nrev", 30)] = median_per_call(lambda: q.holds({}), 300)
    return out


def swipl_path() -> str | None:
    path = shutil.which("swipl")
    if path is None and shutil.which("apt-get"):
        print("bench: installing swi-prolog-nox (Debian) for the comparison...", flush=True)
        subprocess.run(["apt-get", "install", "-y", "-qq", "swi-prolog-nox"],
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=False)
        path = shutil.which("swipl")
    return path


def swi(path: str) -> dict[tuple[str, int], float]:
    with tempfile.TemporaryDirectory() as tmp:
        script = Path(tmp) / "bench.pl"
        script.write_text(SWI)
        proc = subprocess.run([path, "-q", str(script)], capture_output=True, text=True,
                              timeout=600)
    out = {}
    for line in proc.stdout.splitlines():
        m = re.match(r"(\w+) (\d+) ([0-9.eE+-]+)$", line.strip())
        if m:
            out[(m.group(1), int(m.group(2)))] = float(m.group(3))
    return out


def main() -> None:
    mine = ours()
    path = swipl_path()
    theirs = swi(path) if path else {}
    version = ""
    if path:
        version = subprocess.run([path, "--version"], capture_output=True, text=True).stdout.strip()
    print(f"inference: ours = teleor (CPython {sys.version.split()[0]}); "
          f"SWI = {version or 'not available'}")
    print(f"{'guard':<10} {'blocks':>6} {'ours (us)':>11} {'SWI (us)':>10} {'ours/SWI':>9}")
    for (name, n), t in mine.items():
        if name == "nrev":
            continue
        s = theirs.get((name, n))
        ratio = f"{t / s:9.1f}" if s else f"{'-':>9}"
        swi_text = f"{s * 1e6:10.2f}" if s else f"{'-':>10}"
        print(f"{name:<10} {n:>6} {t * 1e6:11.2f} {swi_text} {ratio}")
    t = mine[("nrev", 30)]
    lips = 496 / t
    s = theirs.get(("nrev", 30))
    line = f"nrev30: ours {t * 1e6:.1f} us/call = {lips / 1e3:.0f}K LIPS"
    if s:
        line += f"; SWI {s * 1e6:.1f} us/call = {496 / s / 1e6:.1f}M LIPS; ours/SWI {t / s:.0f}x slower"
    print(line)
    for line in targets(mine, theirs):
        print(line)


def targets(mine: dict[tuple[str, int], float], theirs: dict[tuple[str, int], float]
            ) -> list[str]:
    """One `inference: target ...: met / NOT met (figures)` line per target of issue 21."""
    if not theirs:
        return ["inference: target tower guard within 5x of SWI-Prolog: NOT met "
                "(SWI-Prolog is not available to compare with)"]

    def verdict(ok: bool) -> str:
        return "met" if ok else "NOT met"
    out = []
    ratio = {n: mine[("tower", n)] / theirs[("tower", n)] for n in SIZES}
    for n in (10, 100):
        out.append(f"inference: target tower guard over {n} blocks within 5x of SWI: "
                   f"{verdict(ratio[n] <= 5)} (ours {mine[('tower', n)] * 1e6:.2f} us, "
                   f"SWI {theirs[('tower', n)] * 1e6:.2f} us, {ratio[n]:.1f}x)")
    growth = ratio[1000] / ratio[10]
    out.append(f"inference: target tower guard linear (ratio at 1000 <= 1.5x ratio at 10): "
               f"{verdict(growth <= 1.5)} ({ratio[1000]:.1f}x at 1000 blocks, "
               f"{ratio[10]:.1f}x at 10: {growth:.2f})")
    t, s = mine[("nrev", 30)], theirs[("nrev", 30)]
    out.append(f"inference: target naive reverse within 50x of SWI: {verdict(t / s <= 50)} "
               f"(ours {496 / t / 1e6:.2f}M LIPS, SWI {496 / s / 1e6:.1f}M LIPS, "
               f"{t / s:.0f}x)")
    return out

if __name__ == "__main__":
    main()
