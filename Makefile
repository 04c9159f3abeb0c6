# teleor: the two commands a new user runs are `make demo` and `make test` (README.md).
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

TOOLS  := .tools
TLA_CHECKER_VERSION := 0.24.11
TLATOOLS_VERSION    := 0.2.0
TLA_BIN      := $(TOOLS)/bin/tla
TLATOOLS_BIN := $(TOOLS)/bin/tlatools
TLC_VERSION := 1.7.4
TLC_SHA256  := 936a262061c914694dfd669a543be24573c45d5aa0ff20a8b96b23d01e050e88
TLC_URL     := https://github.com/tlaplus/tlaplus/releases/download/v$(TLC_VERSION)/tla2tools.jar

.PHONY: setup test test-slow demo bench check tlc clean

# Idempotent: (re)creates .venv and installs the pinned dependencies when pyproject.toml
# changes; installs the TLA+ checkers (tla-checker, tlatools) into .tools/ with cargo.
setup: $(STAMP) $(TLA_BIN) $(TLATOOLS_BIN)

$(TLA_BIN):
	@command -v cargo >/dev/null || { echo "setup: cargo not found: install Rust (rustup) for make check"; exit 1; }
	cargo install tla-checker --version $(TLA_CHECKER_VERSION) --locked --root $(TOOLS) --quiet

$(TLATOOLS_BIN):
	@command -v cargo >/dev/null || { echo "setup: cargo not found: install Rust (rustup) for make check"; exit 1; }
	cargo install tlatools --version $(TLATOOLS_VERSION) --locked --root $(TOOLS) --quiet

$(STAMP): pyproject.toml
	@$(PYTHON) -c 'import sys; sys.exit(0 if sys.version_info >= (3, 11) else "teleor needs Python 3.11 or newer")'
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	@touch $@

# Type-check (mypy, strict on teleor/) and run the test suite (slow suites excluded).
test: setup
	$(BIN)/mypy
	$(BIN)/pytest

# The slow suites (.ci/run runs them too).
test-slow: setup
	$(BIN)/pytest -m slow

# The main job that exists so far: read every example program (both dialects), show the
# two-arm tower program in TeleoR 1.0 spelling, ask its tower guards of a world, and run the
# bottle-collecting task against a percept script.
demo: setup
	$(BIN)/teleor parse examples/*.tr examples/*.qlg
	$(BIN)/teleor check examples/towers_two_arm.tr
	@echo
	@echo "--- examples/towers_two_arm.tr, spelt as TeleoR 1.0 (teleor fmt --dialect teleor1):"
	@$(BIN)/teleor fmt --dialect teleor1 examples/towers_two_arm.tr
	@echo
	@echo "--- the tower guards asked of examples/towers_world.facts (teleor query --all):"
	$(BIN)/teleor query examples/towers_two_arm.tr "tower(L, T)" --facts examples/towers_world.facts --all
	$(BIN)/teleor query examples/towers_two_arm.tr "can_reach_block(Arm, 6, T)" --facts examples/towers_world.facts --all
	@echo
	@echo "--- a task run against a percept script: search, approach, grab (teleor trace):"
	$(BIN)/teleor trace examples/bottle.tr --task "collect()" --percepts examples/bottle_percepts.jsonl

# Model-check spec/ (every model, the reachability checks, every mutant) and run the Z3
# proofs; prints a table and exits 1 if anything is not as expected.  Uses TLC when
# TLA2TOOLS_JAR is set or tools/tla2tools.jar exists (see `make tlc`), else tla-checker.
check: setup
	$(BIN)/python spec/check.py

# Fetch the pinned TLC release and verify its SHA-256 (needs internet).
tlc: tools/tla2tools.jar

tools/tla2tools.jar:
	@mkdir -p tools
	curl -fsSL -o $@.part $(TLC_URL)
	echo "$(TLC_SHA256)  $@.part" | sha256sum --check --strict
	mv $@.part $@

# Every benchmark in bench/, each printing its figures, then one table of the targets.
bench: setup
	@$(BIN)/python -m pip install --quiet -e '.[dev,bench]'
	$(BIN)/python bench/summary.py

clean:
	rm -rf $(VENV) $(TOOLS) .mypy_cache .pytest_cache .hypothesis
