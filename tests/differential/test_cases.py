"""The fixed differential cases (tests/differential/cases/NAME/): teleor's log of each,
compared with TeleoR 1.0's log stored beside it (no oracle needed: ``test_oracle.py``
reruns 1.0 in the slow suite and fails on a stale log).

Every case must agree, or differ only by listed differences (tests/differential/known.py);
a case named ``kept-NAME`` or ``pending-NAME`` must show that difference, and every listed
difference names a case that shows it.
"""

from __future__ import annotations

import re

import pytest

from tests.differential import compare, harness, known, ours
from tests.differential.case import CASES, Case, fixed_cases
from tests.differential.oracle import parse_log
from tests.differential.script import read_args

ALL = fixed_cases()


def test_there_are_a_few_dozen_cases_covering_the_constructs() -> None:
    assert len(ALL) >= 30, len(ALL)
    text = "\n".join(c.program for c in ALL)
    for construct in ("or_while", "min_time", "commit_while", "task_atomic", "tel_atomic",
                      "overlapping_resources", "kill_task", "start_named_task", "start_task(",
                      "remember(", "forget(", " to robo", "~+>", " ++ ", " : "):
        assert construct in text, construct
    assert any(c.args.convention == "updates" for c in ALL)


@pytest.mark.parametrize("case", ALL, ids=[c.name for c in ALL])
def test_case_is_well_formed(case: Case) -> None:
    folder = CASES / case.name
    assert re.fullmatch(r"[a-z0-9-]+", case.name)
    for part in ("program.qlg", "script.txt", "args", "oracle.jsonl", "README.md"):
        assert (folder / part).is_file(), part
    assert read_args((folder / "args").read_text()) == case.args
    assert case.readme.strip() and "\n\n" not in case.readme.strip(), "one paragraph"
    assert case.oracle is not None
    log = parse_log(case.oracle)
    assert len(log.records) == len(case.steps), "the stored log has a record per step"
    # a step cut short by run1's hard timeout is not a log to compare with
    assert not any("timeout" in str(r.get("warning", "")) for r in log.records)


@pytest.mark.parametrize("case", ALL, ids=[c.name for c in ALL])
def test_case_against_the_stored_log(case: Case) -> None:
    assert case.oracle is not None
    v = harness.explain(case.program, case.steps, case.args, parse_log(case.oracle).records)
    assert v.ok, f"{case.name}: {v.text()}"
    kind, _, name = case.name.partition("-")
    if kind in ("kept", "pending"):
        assert name in v.names(), f"{case.name} should show `{name}`: {v.text()}"
        assert known.by_name(name).status == kind
    for shown in v.names():   # the README names every listed difference the case shows
        assert f"`{shown}`" in case.readme, (case.name, shown)


@pytest.mark.parametrize("case", [c for c in ALL if any(s.kind == "sleep" for s in c.steps)],
                         ids=lambda c: c.name)
def test_timed_cases_do_not_hang_on_the_clock(case: Case) -> None:
    """A case with timers must give teleor the same log with steps of other lengths, so
    that TeleoR 1.0's wall-clock jitter cannot decide its comparison (or make its stored
    log stale)."""
    base = ours.run(case.program, case.steps, case.args, emulate=_all_emulations())
    for clock in ours.OTHER_CLOCKS:
        other = ours.run(case.program, case.steps, case.args, clock, emulate=_all_emulations())
        assert compare.first_difference(base.records, other.records) is None, clock
    assert not any(r.get("min_time_outlived") for r in base.records)


def _all_emulations() -> ours.Emulate:
    return ours.Emulate(**{k.emulate: True for k in known.ALL if k.emulate})


def test_every_listed_difference_has_its_case() -> None:
    names = {c.name for c in ALL}
    for k in known.ALL:
        assert k.case in names, (k.name, k.case)
        assert k.case == f"{k.status}-{k.name}", k
        assert (k.emulate is None) != (k.recognise is None), k.name
        if k.emulate is not None:
            assert hasattr(ours.Emulate(), k.emulate), k.name
    assert len({k.name for k in known.ALL}) == len(known.ALL)
