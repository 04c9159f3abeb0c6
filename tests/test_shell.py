"""teleor shell: answers one at a time, actions applied to the beliefs, tasks started,
stepped and killed, and the 1.0 commands that are not supported said to be so."""

from __future__ import annotations

import io
import subprocess
import sys
from pathlib import Path

from teleor.shell import Shell

CORPUS = Path(__file__).resolve().parent / "corpus"


def session(lines: list[str], program: str, facts: str | None = None) -> list[str]:
    out = io.StringIO()
    sh = Shell(out)
    assert sh.load(str(CORPUS / program))
    if facts:
        sh.load_facts(str(CORPUS / facts))
    sh.run(iter(lines))
    return out.getvalue().splitlines()[2 if facts else 1:]


def test_answers_come_one_at_a_time() -> None:
    got = session(["tower(T)", ";", "", "clear(B)", "x"], "tower_patterns.qlg",
                  "tower_patterns.facts")
    # two answers of tower/1, then stop; one of clear/1, then `x` is read as a new query
    assert got[:3] == ["T = [3]", "T = [5]", "B = 1"]
    assert got[3:] == ["no"]


def test_n_of_vars_gives_the_first_n_answers_showing_only_those_vars() -> None:
    got = session(["2 of A :: over_in([1, 2, 3], A, B)"], "tower_patterns.qlg")
    assert got == ["A = 1", "A = 2"]


def test_do_runs_actions_and_applies_their_belief_updates() -> None:
    got = session(['do write_list(["n=", 3, nl_]) ; remember([on(4, table)])',
                   "clear(4)", "no_such_relation_here(1)"],
                  "tower_patterns.qlg")
    assert got[0] == "n=3"
    assert got[1] == "yes"


def test_tasks_start_step_and_are_killed() -> None:
    got = session(["start b = build(left, [1, 2, 3], t1)", "step", "tasks", "kill b",
                   "tasks"], "stacking.qlg", "stacking.facts")
    assert got[0] == "started b: build(left, [1, 2, 3], t1)"
    assert got[1] == "b: pick(left, 1)"
    assert got[2].startswith("b: build(left, [1, 2, 3], t1)  (status: ")
    assert got[3].startswith("killed b")
    assert got[4] == "no tasks"


def test_unsupported_1_0_commands_say_why() -> None:
    got = session(["prolog", "watch on", "help"], "tower_patterns.qlg")
    assert got[0].startswith("`prolog` is not supported here")
    assert got[1].startswith("`watch` is not supported here")
    assert any("not supported here: prolog" in line for line in got)


def test_the_cli_shell_reads_commands_from_a_pipe() -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "teleor", "shell", str(CORPUS / "qulog_values.qlg"),
         "--facts", str(CORPUS / "qulog_values.facts")],
        input="painted_set(S)\nquit\n", capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "S = {a, b, c}" in proc.stdout.splitlines()
