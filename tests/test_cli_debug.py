"""`--debug` asserts the arbiter's invariants after every round; a violation is exit 3
with a message, not a traceback (checked by breaking the arbiter on purpose)."""

from __future__ import annotations

import pytest

from teleor.cli import main
from teleor.runtime.arbiter import Arbiter
from tests.conftest import ROOT

ARGS = ["trace", str(ROOT / "examples" / "towers_two_arm.tr"),
        "--task", "t1=makeTower(arm1, [3, 1], table1)",
        "--task", "t2=makeTower(arm2, [5, 2], table2)",
        "--percepts", str(ROOT / "examples" / "towers_percepts.jsonl")]


def test_debug_runs_check_the_invariants_and_report_a_violation(
        monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.delenv("TELEOR_MONITOR")    # the tests' always-on monitor: off for this one
    assert main(ARGS + ["--debug"]) == 0
    capsys.readouterr()
    monkeypatch.setattr(Arbiter, "check_invariants",
                        lambda self: ["MutualExclusion: arm1 held by t1 and t2"])
    assert main(ARGS) == 0                  # without --debug the monitor is off
    capsys.readouterr()
    assert main(ARGS + ["--debug"]) == 3
    err = capsys.readouterr().err
    assert "the runtime monitor found a violation: MutualExclusion: arm1 held by t1 and t2" in err
    assert "Traceback" not in err
