"""A differential case: a folder ``NAME/`` with ``program.qlg``, ``script.txt``, ``args``,
``oracle.jsonl`` (TeleoR 1.0's log, run1's JSON output with ``--quiet 0.05``) and
``README.md`` (what the case shows).  The format is HOUSE.md's; :func:`load` and
:meth:`Case.save` read and write it."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from tests.differential.script import CaseArgs, Step, read_args, read_script

CASES = Path(__file__).with_name("cases")


@dataclass
class Case:
    name: str
    program: str
    script: str
    args: CaseArgs
    oracle: str | None = None      # the stored log (run1's output), if any
    readme: str = ""

    @property
    def steps(self) -> list[Step]:
        return read_script(self.script)

    def save(self, folder: Path) -> None:
        folder.mkdir(parents=True, exist_ok=True)
        (folder / "program.qlg").write_text(self.program)
        (folder / "script.txt").write_text(self.script)
        (folder / "args").write_text(self.args.line() + "\n")
        if self.oracle is not None:
            (folder / "oracle.jsonl").write_text(self.oracle)
        if self.readme:
            (folder / "README.md").write_text(self.readme.rstrip("\n") + "\n")


def load(folder: Path) -> Case:
    oracle = folder / "oracle.jsonl"
    readme = folder / "README.md"
    return Case(folder.name, (folder / "program.qlg").read_text(),
                (folder / "script.txt").read_text(), read_args((folder / "args").read_text()),
                oracle.read_text() if oracle.is_file() else None,
                readme.read_text() if readme.is_file() else "")


def fixed_cases() -> list[Case]:
    return [load(p) for p in sorted(CASES.iterdir()) if (p / "program.qlg").is_file()]
