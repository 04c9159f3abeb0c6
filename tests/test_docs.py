"""docs/diagnostics.md lists every registered code, and each example gives its code."""

from __future__ import annotations

import re
from pathlib import Path

from teleor.check import check_program
from teleor.diagnostics import REGISTRY
from teleor.lang import consult

DOC = Path(__file__).resolve().parent.parent / "docs" / "diagnostics.md"
SECTION = re.compile(r"^### `([\w-]+)`[^\n]*\n(.*?)(?=^### |^## |\Z)", re.M | re.S)
EXAMPLE = re.compile(r"```tr\n(.*?)```", re.S)


def sections() -> dict[str, str]:
    return {m.group(1): m.group(2) for m in SECTION.finditer(DOC.read_text())}


def test_every_registered_code_is_documented() -> None:
    assert set(sections()) == set(REGISTRY)


def test_every_documented_example_gives_its_code(tmp_path: Path) -> None:
    checked = 0
    for code, text in sections().items():
        for example in EXAMPLE.findall(text):
            # loaded as a file, so that the diagnostics of consulting (`?- [file]`,
            # `?- pconsult(F)`) are among those given
            path = tmp_path / "example.tr"
            path.write_text(example)
            result = consult.load_file(str(path))
            codes = [d.code.code for d in result.diagnostics]
            if not any(d.is_error for d in result.diagnostics):
                codes += [d.code.code for d in check_program(result.program,
                                                             "example.tr").diagnostics]
            assert code in codes, (code, example)
            checked += 1
    assert checked >= 33
