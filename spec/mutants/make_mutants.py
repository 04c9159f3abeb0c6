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
        "    /\\ ~Clash(S, InUse)\n    /\\ \\A e \\in EarlierWaiters(t) : ~Clash(need[e], S)\n",
        "    /\\ ~Clash(S, InUse)\n",
        "MCTaskArbiter3", "FairEntry"),
    # a waiter is checked only against the first waiter, not every longer waiter: only
    # a model with four tasks (three waiters ahead of a fourth) shows it
    "first_waiter_only": (
        "    /\\ \\A e \\in EarlierWaiters(t) : ~Clash(need[e], S)\n",
        "    /\\ \\A e \\in EarlierWaiters(t) : order[e] = 1 => ~Clash(need[e], S)\n",
        "MCTaskArbiter4", "FairEntry"),
    # waiters defer to every other waiter, not only to longer ones: two waiters that
    # want the same resource block each other for ever
    "waiters_block_each_other": (
        "    /\\ \\A e \\in EarlierWaiters(t) : ~Clash(need[e], S)\n",
        "    /\\ \\A e \\in Waiting \\ {t} : ~Clash(need[e], S)\n",
        "MCTaskArbiter3", "DeadlockFree"),
    "waiters_before_running": (
        "\"waiting\" =>\n           /\\ \\A r \\in Tasks : status[r] \\in {\"running\", \"idle\"} => Responded(r)\n"
        "           /\\ \\A e \\in EarlierWaiters(t) : Responded(e)\n    /\\ status[t] = \"left\"",
        "\"waiting\" =>\n           /\\ \\A e \\in EarlierWaiters(t) : Responded(e)\n    /\\ status[t] = \"left\"",
        "MCTaskArbiter3", "ResponseOrder"),
    # a task that left its call responds again before the waiters
    "left_before_waiters": (
        "    /\\ status[t] = \"left\" => \\A w \\in Waiting : Responded(w)\n\nRespond(t)",
        "\nRespond(t)",
        "MCTaskArbiter3", "ResponseOrder"),
    "acquire_without_free_check": (
        "CanAcquire(t, S) ==\n    /\\ ~Clash(S, InUse)\n",
        "CanAcquire(t, S) ==\n",
        "MCTaskArbiter3", "MutualExclusion"),
    # resources are compared by identity: overlapping_resources is ignored
    "ignore_overlap": (
        "Clash(A, B) == \\E a \\in A : \\E b \\in B : <<a, b>> \\in Overlap\n",
        "Clash(A, B) == A \\cap B # {}\n",
        "MCTaskArbiterOverlap", "MutualExclusion"),
    "keep_resources_after_leaving": (
        "    /\\ status' = [status EXCEPT ![t] = \"left\"]\n"
        "    /\\ need' = [need EXCEPT ![t] = {}]\n"
        "    /\\ holds' = [holds EXCEPT ![t] = {}]\n",
        "    /\\ status' = [status EXCEPT ![t] = \"left\"]\n"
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
        "    /\\ ~Clash(S, InUse)\n    /\\ \\A w \\in Waiting : ~Clash(need[w], S)\n",
        "    /\\ ~Clash(S, InUse)\n",
        "MCTaskArbiter3", "FairEntry"),
    # a waiter whose needs are free and unclaimed keeps waiting
    "free_waiter_keeps_waiting": (
        "    /\\ MayRespond(t)\n    /\\ ~CanAcquire(t, need[t])\n",
        "    /\\ MayRespond(t)\n",
        "MCTaskArbiter3", "NoNeedlessWait"),
    # round 1: a task that left its call starts waiting without being retried (it may
    # wait for resources that are free)
    "left_task_waits_unretried": (
        "    /\\ ~CanEnter(t, S)\n",
        "    /\\ status[t] = \"idle\" => ~CanEnter(t, S)\n",
        "MCTaskArbiter3", "NoNeedlessWait"),
    # a task that stops keeps its resources
    "kill_keeps_resources": (
        "    /\\ status' = [status EXCEPT ![t] = \"absent\"]\n    /\\ need' = [need EXCEPT ![t] = {}]\n"
        "    /\\ holds' = [holds EXCEPT ![t] = {}]\n",
        "    /\\ status' = [status EXCEPT ![t] = \"absent\"]\n    /\\ need' = [need EXCEPT ![t] = {}]\n"
        "    /\\ holds' = holds\n",
        "MCTaskArbiter3", "NoHoldAndWait"),
    # a waiting task that stops leaves a gap in the wait order
    "remove_leaves_gap": (
        "    /\\ IF status[t] = \"waiting\" THEN Leave(t) ELSE UNCHANGED order\n",
        "    /\\ order' = [order EXCEPT ![t] = 0]\n",
        "MCTaskArbiter3", "WaitOrderOK"),
}


# Further models on which a mutant must fail: the liveness models show that breaking the
# longer-waiter rules lets a task starve.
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
