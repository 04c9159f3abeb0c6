# teleor: the two commands a new user runs are `make demo` and `make test` (README.md).
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: setup test test-slow demo bench clean

# Idempotent: (re)creates .venv and installs the pinned dependencies when pyproject.toml changes.
setup: $(STAMP)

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

# The main job that exists so far: read every example program (both dialects) and show the
# two-arm tower program in TeleoR 1.0 spelling.
demo: setup
	$(BIN)/teleor parse examples/*.tr examples/*.qlg
	@echo
	@echo "--- examples/towers_two_arm.tr, spelt as TeleoR 1.0 (teleor fmt --dialect teleor1):"
	@$(BIN)/teleor fmt --dialect teleor1 examples/towers_two_arm.tr

# Every benchmark in bench/, each printing its figures.
bench: setup
	@for b in bench/*.py; do echo "== $$b"; $(BIN)/python $$b || exit 1; done

clean:
	rm -rf $(VENV) .mypy_cache .pytest_cache .hypothesis
