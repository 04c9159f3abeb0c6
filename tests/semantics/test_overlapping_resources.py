"""A program's ``overlapping_resources(L1, L2)`` is the arbiter's Overlap (docs/semantics.md
section 8): a task waits for a resource that overlaps one another task holds, asked of the
current beliefs, either way round; without the relation only equal resources clash."""

from __future__ import annotations

from pathlib import Path

import pytest

from teleor.cli import main

PROGRAM = """\
def arm ::= arm1 | arm2
def resource == arm
percept done(arm), near(arm, arm)
durative move(arm)
{hook}
tel_start go(arm)
go(A) {{
  done(A) ~> ()
  true ~> work(A)
}}

tel_atomic work(arm)
work(A) {{
  done(A) ~> ()
  true ~> move(A)
}}
"""

HOOK = """
rel overlapping_resources(!list(resource), !list(resource))
overlapping_resources([A], [B]) <= near(A, B)
"""


def rounds(tmp_path: Path, capsys: pytest.CaptureFixture[str], hook: str,
           script: str) -> list[str]:
    prog = tmp_path / "arms.qlg"
    prog.write_text(PROGRAM.format(hook=hook))
    percepts = tmp_path / "s.jsonl"
    percepts.write_text(script)
    code = main(["trace", str(prog), "--task", "t1=go(arm1)", "--task", "t2=go(arm2)",
                 "--percepts", str(percepts), "--debug"])
    out = capsys.readouterr().out
    assert code == 0, out
    return [" ".join(x.split()[1:]) for x in out.splitlines() if "arbiter:" in x]


NEAR = ('{"t": 0.0, "percepts": ["near(arm1, arm2)"]}\n'
        '{"t": 1.0, "percepts": ["near(arm1, arm2)", "done(arm1)"]}\n')


def test_an_overlapping_resource_waits_until_the_holder_lets_go(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert rounds(tmp_path, capsys, HOOK, NEAR) == [
        "arbiter: t1 running holding arm1; t2 waiting #1 for arm2",
        "arbiter: t1 idle; t2 running holding arm2",
    ]


def test_the_relation_is_asked_either_way_round_of_the_current_beliefs(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # near(arm2, arm1) only: [arm2] overlaps [arm1], so [arm1] overlaps [arm2] as well
    flipped = NEAR.replace("near(arm1, arm2)", "near(arm2, arm1)")
    assert rounds(tmp_path, capsys, HOOK, flipped)[0] == (
        "arbiter: t1 running holding arm1; t2 waiting #1 for arm2")
    # the arms are not near: they do not overlap, and both run at once
    apart = NEAR.replace('"near(arm1, arm2)", ', "").replace('"near(arm1, arm2)"', "")
    assert rounds(tmp_path, capsys, HOOK, apart)[0] == (
        "arbiter: t1 running holding arm1; t2 running holding arm2")


def test_without_the_relation_only_the_same_resource_clashes(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert rounds(tmp_path, capsys, "", NEAR)[0] == (
        "arbiter: t1 running holding arm1; t2 running holding arm2")
