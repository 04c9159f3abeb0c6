"""The list of known differences (tests/differential/known.py) against docs/semantics.md's
section 14, "Where teleor differs from TeleoR 1.0": the same names, each with its case; and
the pending list, which empties once lane arbiter's fixes are in."""

from __future__ import annotations

import re

from tests.differential import harness, known
from tests.differential.case import CASES, load
from tests.differential.oracle import ROOT, parse_log

DOC = ROOT / "docs" / "semantics.md"


def _section() -> str:
    text = DOC.read_text()
    start = text.index("## 14. Where teleor differs from TeleoR 1.0")
    end = text.find("\n## ", start + 1)
    return text[start:] if end < 0 else text[start:end]


def _entries(part: str) -> list[tuple[str, str]]:
    return re.findall(r"^\* \*\*`([a-z0-9-]+)`\*\* \(case `([a-z0-9-]+)`\)", part, re.M)


def test_the_docs_list_the_known_differences() -> None:
    section = _section()
    kept_part, _, pending_part = section.partition("**Pending**")
    assert _entries(kept_part) == [(k.name, k.case) for k in known.KNOWN]
    assert _entries(pending_part) == [(k.name, k.case) for k in known.PENDING]
    for k in known.ALL:
        assert k.status == ("kept" if k in known.KNOWN else "pending")


def test_each_pending_difference_is_still_a_difference() -> None:
    """A pending entry whose case agrees now has been fixed (lane arbiter merged): remove it
    from known.PENDING and from docs/semantics.md, and rename its case."""
    fixed = []
    for k in known.PENDING:
        case = load(CASES / k.case)
        assert case.oracle is not None
        v = harness.explain(case.program, case.steps, case.args,
                            parse_log(case.oracle).records)
        if k.name not in v.names():
            fixed.append(f"{k.name}: case {k.case} now gives `{v.text()[:200]}`")
    assert not fixed, "pending differences fixed: " + "; ".join(fixed)
