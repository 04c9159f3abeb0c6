"""spec/: the small model passes, a mutant is caught, a proof runs, and breaking the
acquire rule of TaskArbiter.tla makes the check fail with a counterexample."""

from __future__ import annotations

import importlib.util
import shutil
import subprocess
import sys
from pathlib import Path
from types import ModuleType

import pytest

from tests.needs import needs

ROOT = Path(__file__).resolve().parents[2]
SPEC = ROOT / "spec"


def load(path: Path, name: str) -> ModuleType:
    spec = importlib.util.spec_from_file_location(name, path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


check = load(SPEC / "check.py", "spec_check")
mutants = load(SPEC / "mutants" / "make_mutants.py", "spec_mutants")


@pytest.fixture(scope="module")
def checker() -> object:
    found = check.find_checker()
    assert found is not None, "no model checker: `make setup` installs tla-checker into .tools"
    return found


def test_the_small_model_passes(checker: object) -> None:
    o = check.run_checker(checker, (SPEC / "TaskArbiter.tla").read_text(),
                          (SPEC / "MCTaskArbiter3.cfg").read_text())
    assert o.result == "pass", o.output[-2000:]
    assert int(o.states) > 1000


def test_a_mutant_is_caught_with_a_counterexample(checker: object) -> None:
    o = check.run_checker(checker, (SPEC / "mutants" / "acquire_without_free_check.tla").read_text(),
                          check.only_property((SPEC / "MCTaskArbiter3.cfg").read_text(),
                                              "MutualExclusion"))
    assert o.result == "violated: MutualExclusion"
    assert "State" in o.output and "holds" in o.output


def test_mutants_are_one_change_each_and_in_step_with_the_spec() -> None:
    spec = (SPEC / "TaskArbiter.tla").read_text()
    names = set()
    for name, (old, new, model, prop) in mutants.MUTANTS.items():
        assert spec.count(old) == 1, name
        committed = (SPEC / "mutants" / f"{name}.tla").read_text()
        assert committed.split("\n", 1)[1] == spec.replace(old, new), (
            f"{name}.tla is stale: run python3 spec/mutants/make_mutants.py")
        names.add(name)
    assert len(names) >= 5


def test_a_proof_runs() -> None:
    proc = subprocess.run([sys.executable, str(ROOT / "proofs" / "arbiter_induction.py")],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout[-3000:]
    assert "all proved" in proc.stdout
    assert "mutant acquire_without_free_check: caught" in proc.stdout


def test_breaking_the_acquire_rule_fails_the_check(tmp_path: Path, checker: object,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    broken = tmp_path / "spec"
    shutil.copytree(SPEC, broken)
    text = (broken / "TaskArbiter.tla").read_text()
    rule = "CanAcquire(t, S) ==\n    /\\ ~Clash(S, InUse)\n"
    assert rule in text
    (broken / "TaskArbiter.tla").write_text(text.replace(rule, "CanAcquire(t, S) ==\n"))
    code = check.main(["--spec-dir", str(broken), "--only", "MCTaskArbiterOverlap",
                       "--checker", checker.name])  # type: ignore[attr-defined]
    out = capsys.readouterr().out
    assert code == 1
    assert "UNEXPECTED" in out and "MutualExclusion" in out
    assert "Counterexample" in out or "State 1:" in out   # tla-checker, TLC


@pytest.mark.parametrize("which", ["TLC", "tla-checker"])
def test_a_false_assume_fails_the_model_row(which: str) -> None:
    """TLC checks ASSUME itself; tla-checker ignores ASSUME, so check.py checks each on the
    model's initial states in a run of its own: under either checker, a model whose
    constants break an ASSUME fails its row, and the model itself passes."""
    found = {c.name: c for c in check.find_checkers()}
    if which not in found:
        needs(False, f"{which} (make setup builds it)")
    cfg = (SPEC / "MCTaskArbiterOverlap.cfg").read_text()
    mc = (SPEC / "MCTaskArbiter.tla").read_text().replace(
        "OverlapOverlap == Identity(Resources3) \\cup {<<r1, r2>>, <<r2, r1>>}",
        "OverlapOverlap == Identity(Resources3) \\cup {<<r1, r2>>}")   # not symmetric
    assert "{<<r1, r2>>}" in mc
    spec = (SPEC / "TaskArbiter.tla").read_text()
    assert len(check.assumptions(spec)) >= 4
    o = check.run_model(found[which], spec, cfg, mc)
    assert o.result == "violated: ASSUME", o.output[-2000:]
    # an empty set among a task's needs breaks the first ASSUME
    mc2 = (SPEC / "MCTaskArbiter.tla").read_text().replace(
        "NeedsOverlap == [t \\in Tasks3 |-> {{r1}, {r2}, {r3}}]",
        "NeedsOverlap == [t \\in Tasks3 |-> {{r1}, {}, {r3}}]")
    assert "{{r1}, {}, {r3}}" in mc2
    assert check.run_model(found[which], spec, cfg, mc2).result == "violated: ASSUME"
    o = check.run_model(found[which], spec, cfg, (SPEC / "MCTaskArbiter.tla").read_text())
    assert o.result == "pass" and o.states == "12944", o.output[-2000:]


def test_tlcs_temporal_violation_is_named_after_the_configs_temporal_property() -> None:
    tlc = check.Checker("TLC", ["java"])
    spec = (SPEC / "TaskArbiter.tla").read_text()
    cfg = (SPEC / "MCTaskArbiter3Live.cfg").read_text()
    out = "Error: Temporal properties were violated.\nError: The following behavior ..."
    assert check.classify(tlc, out, 13, cfg, spec) == "violated: StarvationFreedom"
    assert check.classify(tlc, "Error: Action property FairEntry is violated.", 12, cfg,
                          spec) == "violated: FairEntry"
    both = cfg.replace("PROPERTY StarvationFreedom", "PROPERTY StarvationFreedom FairEntry")
    assert check.temporal_properties(both, spec) == ["StarvationFreedom"]


def test_checkers_that_disagree_fail_the_row() -> None:
    row = check.Row("m", "", "", "pass")
    row.outcomes = {"TLC": check.Outcome("pass", "100", 1.0, ""),
                    "tla-checker": check.Outcome("pass", "101", 1.0, "")}
    assert "state counts differ" in (check.agreement(row) or "")
    row.outcomes["tla-checker"] = check.Outcome("violated: FairEntry", "7", 1.0, "")
    assert "verdicts differ" in (check.agreement(row) or "")
    row.outcomes["tla-checker"] = check.Outcome("pass", "100", 1.0, "")
    assert check.agreement(row) is None


def test_the_z3_relation_agrees_with_the_graph_and_its_mutants_do_not() -> None:
    """proofs/graph_agreement.py: the Z3 relation has exactly the model checker's edges on
    MCTaskArbiter2; a mutant of it (keeping resources after leaving) does not."""
    if not (ROOT / ".tools" / "bin" / "tla").exists():
        needs(False, "tla-checker (make setup builds it)")
    script = str(ROOT / "proofs" / "graph_agreement.py")
    proc = subprocess.run([sys.executable, script], capture_output=True, text=True,
                          timeout=600)
    assert proc.returncode == 0, proc.stdout[-3000:]
    assert "checked 2172 edges of 444 states" in proc.stdout and "AGREES" in proc.stdout
    proc = subprocess.run([sys.executable, script, "--mutant", "keep_resources_after_leaving"],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout[-3000:]       # it disagrees, as it must
    assert "DISAGREES" in proc.stdout
    assert "a step of the Z3 relation that the spec does not have" in proc.stdout


def test_a_multi_row_proof_fails_its_row_when_a_mutant_agrees() -> None:
    names = check.multi_row_names("graph_agreement")
    assert "acquire_without_free_check" in names and "keep_resources_after_leaving" in names
    head = "graph agreement: checked 10 edges of 4 states of M and 1 initial states: AGREES: x\n"
    lines = "".join(f"graph agreement (mutant {n}): checked 10 edges of 4 states: DISAGREES: y\n"
                    for n in names)
    rows = check.proof_results("proof graph_agreement", check.Run(head + lines, 0, 1.0, 1.0))
    assert [got for _, _, got, _ in rows] == ["proved"] + ["FAILED"] * len(names)
    assert all(got == expected for _, expected, got, _ in rows)
    # a mutant that agrees with the graph is a row that did not get what it expected
    agreeing = lines.replace(f"(mutant {names[0]}): checked 10 edges of 4 states: DISAGREES",
                             f"(mutant {names[0]}): checked 10 edges of 4 states: AGREES")
    rows = check.proof_results("proof graph_agreement", check.Run(head + agreeing, 1, 1.0, 1.0))
    assert rows[1][0].endswith(names[0]) and rows[1][2] == "proved" != rows[1][1]
    # a mutant whose line is missing (the script stopped) is undecided, not caught
    rows = check.proof_results("proof graph_agreement", check.Run(head, 2, 1.0, 1.0))
    assert all(got == "undecided" for _, _, got, _ in rows)
