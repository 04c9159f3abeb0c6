"""The parser's driver compiled with mypyc (teleor/lang/native.py) builds what the pure
Python driver builds: the same nodes with the same spans and the same diagnostics, for
every program in the repository, the bench file and bad input; a build from another
``lalr.py`` is never used; ``TELEOR_PURE_PARSER=1`` turns it off.  Where the compiled
driver is not in use these tests skip, unless ``TELEOR_REQUIRE_NATIVE=1`` (``.ci/run``)
makes that a failure."""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
from pathlib import Path
from types import ModuleType
from typing import Iterator

import pytest

from teleor.lang import lalr, native, parser
from tests.lang.test_fast_parse import dump

ROOT = Path(__file__).resolve().parents[2]
_spec = importlib.util.spec_from_file_location("bench_parse", ROOT / "bench" / "parse.py")
assert _spec is not None and _spec.loader is not None
_bench_parse = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_bench_parse)
generate = _bench_parse.generate  # bench/parse.py's program

PROGRAMS = sorted(p for ext in ("tr", "qlg") for p in ROOT.glob(f"**/*.{ext}")
                  if ".venv" not in p.parts)
BAD = ["p(X) { q(X) r(X) }", "p <= q &", "f(((((((((((((1)))))))))))))", "p { a ~> b for }",
       "x(" * 300 + ")" * 300, "p('a\\nb')", "def t ::= 3..1", "p <= X = 1 + ."]


@pytest.fixture()
def compiled() -> ModuleType:
    mod, why = native._compiled()
    if mod is None:
        if os.environ.get("TELEOR_REQUIRE_NATIVE", "") not in ("", "0"):
            pytest.fail(f"TELEOR_REQUIRE_NATIVE is set and the compiled driver is not in use: {why}")
        pytest.skip(f"the compiled driver is not in use: {why}")
    return mod


def _with(driver: ModuleType, texts: list[str]) -> Iterator[object]:
    saved = parser._driver, parser._fast
    parser._driver, parser._fast = driver, None
    try:
        for text in texts:
            result = parser.parse_text(text, "t.tr")
            yield dump(result.program), [(str(d), d.message, d.span) for d in result.diagnostics]
    finally:
        parser._driver, parser._fast = saved


def test_compiled_and_pure_build_the_same(compiled: ModuleType) -> None:
    texts = [p.read_text(encoding="utf-8") for p in PROGRAMS] + [generate(1500)] + BAD
    assert len(texts) > 30
    assert list(_with(compiled, texts)) == list(_with(lalr, texts))


def test_the_parser_uses_it_when_built(compiled: ModuleType) -> None:
    assert parser._driver is compiled
    assert type(parser._get_fast()).__module__ == "teleor.lang._lalr_native"
    assert "compiled with mypyc" in native.status()


def test_a_build_from_another_source_is_not_used(compiled: ModuleType,
                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(native, "source_hash", lambda: "0" * 64)
    assert native.load() is lalr
    assert "older lalr.py" in native.status()


def test_the_switch_turns_it_off(compiled: ModuleType, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(native.ENV_PURE, "1")
    assert native.load() is lalr
    out = subprocess.run([sys.executable, "-m", "teleor.lang.native", "status"],
                         capture_output=True, text=True, env={**os.environ}, check=True)
    assert out.stdout.startswith("parser driver: pure Python (TELEOR_PURE_PARSER is set)")


def test_a_build_is_checked_even_when_switched_off(compiled: ModuleType,
                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    """``make`` run with TELEOR_PURE_PARSER=1 set must not take its fresh build for a
    failed one (and delete it)."""
    monkeypatch.setenv(native.ENV_PURE, "1")
    assert native._compiled()[0] is None
    assert native._compiled(honour_switch=False)[0] is compiled


def test_no_compiler_is_a_failed_build_that_keeps_the_old_one_out(
        compiled: ModuleType, monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    """Without a C compiler the build says so and exits 1 (make tries again next time)."""
    monkeypatch.setattr(native, "_compiler", lambda: None)
    monkeypatch.setattr(native, "SOURCE", tmp_path / "lalr.py")  # nothing real is removed
    (tmp_path / "lalr.py").write_text("x = 1\n")
    done, why = native.build()
    assert not done and why.startswith("no C compiler")
    assert native.main(["build"]) == 1
