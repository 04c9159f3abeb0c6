"""The bugs issue 14 planted in teleor/runtime/arbiter.py, one at a time, in a copy of the
package: each must fail the arbiter's rule tests (tests/conformance/test_arbiter_rules.py,
tests/runtime/test_arbiter_paper.py), and the unmutated copy must pass them.  (Not a
mutation-testing tool's run: the list is fixed here.)"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
TESTS = [ROOT / "tests" / "conformance" / "test_arbiter_rules.py",
         ROOT / "tests" / "runtime" / "test_arbiter_paper.py"]

# name: (text of arbiter.py, the bug)
MUTANTS = {
    "a waiter checked only against the first waiter": (
        "                    if self.order[e] == place:\n                        acc |= self.need[e]",
        "                    if self.order[e] == place == 1:\n"
        "                        acc |= self.need[e]"),
    "a running task whose wish shrinks keeps the rest": (
        "            if wants == self.holds[t]:\n                self.run_stay(t)",
        "            if wants is not None and wants <= self.holds[t]:\n"
        "                self.run_stay(t)"),
    "removing a waiter leaves a gap in the wait order": (
        "        if self.status[t] == WAITING:\n            self._leave(t)\n        for d in",
        "        for d in"),
    "idle tasks respond after waiters": (
        "        return first + waiters + left",
        "        return ([t for t in first if self.status[t] == RUNNING] + waiters\n"
        "                + [t for t in first if self.status[t] == IDLE] + left)"),
    "a task that leaves its call is not retried in the update": (
        "            self.run_leave(t)\n            return Step(\"RunLeave\", t)",
        "            self.run_leave(t)\n            self.status[t] = IDLE\n"
        "            self._respond(t)\n            return Step(\"RunLeave\", t)"),
    "overlapping_resources ignored": ("        ov = self.overlap\n", "        ov = None\n"),
}


def run_tests(root: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider",
                           "-p", "no:randomly", str(root / "tests")], cwd=root,
                          capture_output=True, text=True, timeout=600,
                          env={"PYTHONPATH": str(root), "PATH": "/usr/bin:/bin"})


@pytest.fixture(scope="module")
def copy(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("mutants")
    shutil.copytree(ROOT / "teleor", root / "teleor")
    (root / "tests").mkdir()
    for t in TESTS:
        shutil.copy(t, root / "tests" / t.name)
    proc = run_tests(root)
    assert proc.returncode == 0, proc.stdout[-2000:]   # the copy, unmutated, passes
    return root


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(MUTANTS))
def test_a_planted_arbiter_bug_fails_a_test(copy: Path, name: str) -> None:
    target = copy / "teleor" / "runtime" / "arbiter.py"
    original = (ROOT / "teleor" / "runtime" / "arbiter.py").read_text()
    old, new = MUTANTS[name]
    assert original.count(old) == 1, f"{name}: arbiter.py changed; update the mutant"
    target.write_text(original.replace(old, new))
    try:
        proc = run_tests(copy)
    finally:
        target.write_text(original)
    assert proc.returncode == 1, f"{name} survived:\n{proc.stdout[-1500:]}"
