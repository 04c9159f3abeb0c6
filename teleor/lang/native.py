"""The parser's driver (:mod:`teleor.lang.lalr`) compiled with mypyc, where it can be.

``make`` runs ``python -m teleor.lang.native build``: it compiles a copy of ``lalr.py``,
named ``_lalr_native`` and stamped with the SHA-256 of the source it was made from, into an
extension module beside this file.  :func:`load` gives the parser that module when it was
built from the ``lalr.py`` that is here now, and ``lalr.py`` itself otherwise: when there is
no C compiler, the build failed, the source changed since, or ``TELEOR_PURE_PARSER=1`` is
set.  Both build the same AST (``tests/lang/test_native_parser.py``; ``.ci/run`` also runs
the language tests on the pure driver); the compiled one runs in about 0.9 of the time.
``python -m teleor.lang.native status`` says which one the parser uses, and why; ``build``
exits 1 when it could not compile (``make`` then carries on with the pure driver and tries
again next time).
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.machinery
import os
import shutil
import subprocess
import sys
import sysconfig
import tempfile
from pathlib import Path
from types import ModuleType

from teleor.lang import lalr

SOURCE = Path(__file__).with_name("lalr.py")
NAME = "_lalr_native"
ENV_PURE = "TELEOR_PURE_PARSER"
BUILD_TIMEOUT_S = 600


def source_hash() -> str:
    """SHA-256 of ``lalr.py`` as it is now."""
    return hashlib.sha256(SOURCE.read_bytes()).hexdigest()


def _compiled(honour_switch: bool = True) -> tuple[ModuleType | None, str]:
    """The compiled driver if it is usable (and, with ``honour_switch``, not switched off
    by ``TELEOR_PURE_PARSER``), else None; and why."""
    if honour_switch and os.environ.get(ENV_PURE, "") not in ("", "0"):
        return None, f"{ENV_PURE} is set"
    try:
        mod = importlib.import_module(f"teleor.lang.{NAME}")
    except ImportError:
        return None, "not built (make builds it with mypyc when a C compiler is present)"
    except Exception as err:  # a broken build: the pure driver still works
        return None, f"the build does not load: {err}"
    if getattr(mod, "SOURCE_SHA256", None) != source_hash():
        return None, "built from an older lalr.py (make rebuilds it)"
    return mod, f"compiled with mypyc ({Path(mod.__file__ or NAME).name})"


def load() -> ModuleType:
    """The driver module the parser uses: the compiled one when it is usable, else
    :mod:`teleor.lang.lalr`."""
    mod, _why = _compiled()
    return mod if mod is not None else lalr


def status() -> str:
    mod, why = _compiled()
    return f"parser driver: {why}" if mod is not None else f"parser driver: pure Python ({why})"


def _remove_built(dest: Path) -> None:
    for suffix in importlib.machinery.EXTENSION_SUFFIXES:
        for path in dest.glob(f"{NAME}*{suffix}"):
            path.unlink()


def _compiler() -> str | None:
    """The C compiler Python's build would call, if it is on the PATH."""
    cc = (sysconfig.get_config_var("CC") or "cc").split()
    return shutil.which(cc[0]) if cc else None


def build() -> tuple[bool, str]:
    """Compile the driver beside this file; (done?, what happened).  A failure leaves no
    compiled module behind, so the parser uses the pure driver."""
    dest = SOURCE.parent
    try:
        _remove_built(dest)
    except OSError as err:
        return False, f"cannot replace the old build: {err}"
    if _compiler() is None:
        return False, f"no C compiler ({sysconfig.get_config_var('CC') or 'cc'}) on the PATH"
    digest = source_hash()
    with tempfile.TemporaryDirectory(prefix="teleor-native-") as tmp:
        pkg = Path(tmp, "teleor", "lang")
        pkg.mkdir(parents=True)
        Path(tmp, "teleor", "__init__.py").write_text("")
        Path(pkg, "__init__.py").write_text("")
        text = SOURCE.read_text(encoding="utf-8")
        Path(pkg, f"{NAME}.py").write_text(
            f"{text}\n\nSOURCE_SHA256 = {digest!r}  # lalr.py this was compiled from\n",
            encoding="utf-8")
        try:
            proc = subprocess.run([sys.executable, "-m", "mypyc", f"teleor/lang/{NAME}.py"],
                                  cwd=tmp, capture_output=True, text=True,
                                  timeout=BUILD_TIMEOUT_S)
        except (OSError, subprocess.TimeoutExpired) as err:
            return False, f"mypyc did not run: {err}"
        if proc.returncode != 0:
            tail = (proc.stderr or proc.stdout).strip().splitlines()[-3:]
            return False, "mypyc failed: " + " / ".join(tail)
        built = [p for suffix in importlib.machinery.EXTENSION_SUFFIXES
                 for p in pkg.glob(f"{NAME}*{suffix}")]
        if not built:
            return False, "mypyc produced no extension module"
        try:
            for path in built:
                shutil.copy2(path, dest / path.name)
        except OSError as err:
            _remove_built(dest)
            return False, f"cannot install the build: {err}"
    importlib.invalidate_caches()
    mod, why = _compiled(honour_switch=False)  # the build is checked even when switched off
    if mod is None:
        _remove_built(dest)
        return False, why
    return True, why


def main(argv: list[str]) -> int:
    if argv == ["build"]:
        done, why = build()
        if done:
            print(f"parser driver {why}")
            return 0
        print(f"parser driver: not compiled ({why}); the pure Python driver is used")
        return 1
    if argv == ["status"]:
        print(status())
        return 0
    print("usage: python -m teleor.lang.native build|status", file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
