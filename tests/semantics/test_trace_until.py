"""``teleor trace --until T`` runs the timers after the script's last line in a multi-task
run as in a single-task one (it was ignored when the program had task_atomic procedures)."""

from __future__ import annotations

from pathlib import Path

import pytest

from teleor.cli import main

PROGRAM = """\
arm ::= arm1
resource arm
percept clean: (arm)
durative wipe: (arm), polish: (arm)
task_start ta: (arm)
ta(A) {
  true ~> sweep(A)
}
task_atomic sweep
sweep: (arm)
sweep(A) {
  clean(A) ~> ()
  true ~> wipe(A) for 1; polish(A) for 1
}
"""


def test_trace_until_runs_timers_in_a_multi_task_run(tmp_path: Path,
                                                       capsys: pytest.CaptureFixture[str]) -> None:
    prog = tmp_path / "sweep.tr"
    prog.write_text(PROGRAM)
    script = tmp_path / "s.jsonl"
    script.write_text('{"t": 0.0, "percepts": []}\n')
    code = main(["trace", str(prog), "--task", "a=ta(arm1)", "--percepts", str(script),
                 "--until", "2.5"])
    out = capsys.readouterr().out
    assert code == 0
    rounds = [" ".join(x.split()) for x in out.splitlines() if " a: " in x]
    assert rounds == [
        "0.00s a: ta(arm1)#1 > sweep(arm1)#2 start(wipe(arm1))",
        "1.00s a: ta(arm1)#1 > sweep(arm1)#2 stop(wipe(arm1)) start(polish(arm1))",
        "2.00s a: ta(arm1)#1 > sweep(arm1)#2 stop(polish(arm1)) start(wipe(arm1))",
    ], out
