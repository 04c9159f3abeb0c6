"""Regenerate spec/mutants/*.tla from spec/TaskArbiter.tla.

Each mutant breaks exactly one rule of the arbiter by one textual change; EXPECTED says
which property of which model must then fail.  spec/check.py runs them all, and
tests/spec checks that every mutant differs from the spec in that one place.
Run: python3 spec/mutants/make_mutants.py
"""

from __future__ import annotations

from pathlib import Path

HERE = Path(__file__).resolve().parent
SPEC = HERE.parent / "TaskArbiter.tla"

# name: (text in TaskArbiter.tla, replacement, model config, property that must fail)
MUTANTS: dict[str, tuple[str, str, str, str]] = {
    "no_earlier_waiter": (
        "    /\\ S \\cap InUse = {}\n    /\\ \\A e \\in EarlierWaiters(t) : need[e] \\cap S = {}\n",
        "    /\\ S \\cap InUse = {}\n",
        "MCTaskArbiter3", "FairEntry"),
    "waiters_before_running": (
        "\"waiting\" =>\n           /\\ \\A r \\in Running : Responded(r)\n",
        "\"waiting\" =>\n",
        "MCTaskArbiter3", "ResponseOrder"),
    "acquire_without_free_check": (
        "CanAcquire(t, S) ==\n    /\\ S \\cap InUse = {}\n",
        "CanAcquire(t, S) ==\n",
        "MCTaskArbiter3", "MutualExclusion"),
    "keep_resources_after_leaving": (
        "    /\\ status' = [status EXCEPT ![t] = \"idle\"]\n"
        "    /\\ need' = [need EXCEPT ![t] = {}]\n"
        "    /\\ holds' = [holds EXCEPT ![t] = {}]\n",
        "    /\\ status' = [status EXCEPT ![t] = \"idle\"]\n"
        "    /\\ need' = [need EXCEPT ![t] = {}]\n"
        "    /\\ holds' = holds\n",
        "MCTaskArbiter3", "NoHoldAndWait"),
    "reset_wait_start_on_change": (
        "    /\\ need' = [need EXCEPT ![t] = S]\n    /\\ Respond(t)\n"
        "    /\\ UNCHANGED <<status, holds, order, time_, jumped>>\n",
        "    /\\ need' = [need EXCEPT ![t] = S]\n    /\\ Respond(t)\n"
        "    /\\ order' = [u \\in Tasks |-> IF u = t THEN Cardinality(Waiting)\n"
        "                                ELSE IF order[u] > order[t] THEN order[u] - 1\n"
        "                                ELSE order[u]]\n"
        "    /\\ UNCHANGED <<status, holds, time_, jumped>>\n",
        "MCTaskArbiter3", "WaitOrderKept"),
    "idle_entry_ignores_waiters": (
        "    /\\ S \\cap InUse = {}\n    /\\ \\A w \\in Waiting : need[w] \\cap S = {}\n",
        "    /\\ S \\cap InUse = {}\n",
        "MCTaskArbiter3", "FairEntry"),
}


# Further models on which a mutant must fail: the liveness model shows that breaking the
# earlier-waiter rules lets a task starve.
EXTRA: list[tuple[str, str, str]] = [
    ("no_earlier_waiter", "MCTaskArbiter3Live", "StarvationFreedom"),
    ("idle_entry_ignores_waiters", "MCTaskArbiter3Live", "StarvationFreedom"),
]


def main() -> None:
    spec = SPEC.read_text()
    lines = []
    for name, (old, new, model, prop) in MUTANTS.items():
        if spec.count(old) != 1:
            raise SystemExit(f"mutant {name}: its text occurs {spec.count(old)} times in the spec")
        mutant = spec.replace(old, new)
        header = (f"\\* MUTANT {name}: breaks one rule of TaskArbiter.tla on purpose; "
                  f"{model} must violate {prop}.\n")
        (HERE / f"{name}.tla").write_text(header + mutant)
        lines.append(f"{name} {model} {prop}")
    lines.extend(" ".join(x) for x in EXTRA)
    (HERE / "EXPECTED").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
