# teleor: the two commands a new user runs are `make demo` and `make test` (README.md).
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
NATIVE := teleor/lang/.native-built

TOOLS  := .tools
TLA_CHECKER_VERSION := 0.24.11
TLATOOLS_VERSION    := 0.2.0
TLA_BIN      := $(TOOLS)/bin/tla
TLATOOLS_BIN := $(TOOLS)/bin/tlatools
TLC_VERSION := 1.7.4
TLC_SHA256  := 936a262061c914694dfd669a543be24573c45d5aa0ff20a8b96b23d01e050e88
TLC_URL     := https://github.com/tlaplus/tlaplus/releases/download/v$(TLC_VERSION)/tla2tools.jar

.PHONY: setup checkers test test-slow demo screenshot bench check check-full mutation tlc oracle clean

# Idempotent: (re)creates .venv and installs the pinned dependencies when pyproject.toml
# changes (`make demo` needs only this); `checkers` builds the two TLA+ checkers
# (tla-checker, tlatools) into .tools/ with cargo, once (`make check` and `make test` need them).
setup: $(STAMP) $(NATIVE) checkers

# The command that asked for the checkers (named when cargo is missing).
NEEDS_CHECKERS = make $(or $(firstword $(filter check test test-slow setup checkers,$(MAKECMDGOALS))),setup)

# Builds whichever checker is missing, saying so first, with cargo's progress visible.
checkers:
	@if [ -x $(TLA_BIN) ] && [ -x $(TLATOOLS_BIN) ]; then exit 0; fi; \
	command -v cargo >/dev/null || { echo "$(NEEDS_CHECKERS): cargo not found: \`$(NEEDS_CHECKERS)\` needs the TLA+ checkers (tla-checker, tlatools), which are built with Rust's cargo; install Rust (https://rustup.rs) and run it again.  (\`make demo\` does not need them.)" >&2; exit 1; }; \
	echo "building the TLA+ checkers, once, a few minutes (cargo install tla-checker $(TLA_CHECKER_VERSION), tlatools $(TLATOOLS_VERSION) into $(TOOLS)/)"; \
	set -e; \
	[ -x $(TLA_BIN) ] || cargo install tla-checker --version $(TLA_CHECKER_VERSION) --locked --root $(TOOLS); \
	[ -x $(TLATOOLS_BIN) ] || cargo install tlatools --version $(TLATOOLS_VERSION) --locked --root $(TOOLS)

$(STAMP): pyproject.toml
	@$(PYTHON) -c 'import sys; sys.exit(0 if sys.version_info >= (3, 11) else "teleor needs Python 3.11 or newer")'
	@echo "setting up $(VENV): the pinned Python dependencies (about a minute, once)"
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	@$(BIN)/python -m pip install --quiet --upgrade pip
	@$(BIN)/python -m pip install --quiet -e '.[dev]'
	@touch $@

# The parser's driver compiled with mypyc beside teleor/lang/lalr.py (about 15 s; needs a C
# compiler).  Without one, or if the build fails, the parser uses the pure Python driver,
# which builds the same AST (teleor/lang/native.py), and the next make tries again.
$(NATIVE): $(STAMP) teleor/lang/lalr.py teleor/lang/native.py
	@if $(BIN)/python -m teleor.lang.native build; then touch $@; fi

# Type-check (mypy, strict on teleor/ and sim2d/) and run the test suite (slow suites excluded).
test: $(STAMP) $(NATIVE) checkers
	$(BIN)/mypy
	$(BIN)/pytest

# The slow suites (.ci/run runs them too), one test file per pytest process.
test-slow: $(STAMP) $(NATIVE) checkers
	@files=$$($(BIN)/pytest -m slow --collect-only -q 2>/dev/null | sed -n 's/^\(tests\/[^:]*\.py\): [0-9]*$$/\1/p'); \
	for f in $$files; do echo "$(BIN)/pytest -m slow $$f"; $(BIN)/pytest -m slow "$$f" || exit $$?; done

# The main job: check the two-arm tower program, run its three tower tasks in the sim2d
# world (blocks start on the other arm's table, so they cross through shared), write
# demo/towers.gif and demo/trace.jsonl, print the summary, and check the run's arbiter
# steps against the TLA+ spec (with tlatools once `make check` has built it; until then the
# project's own replay of the spec's actions, saying so), and draw demo/timeline.png.
# Needs only the venv (and compiles the parser's driver where it can, once): never waits for
# the model checkers.
demo: $(STAMP) $(NATIVE)
	$(BIN)/teleor check examples/towers_two_arm.tr
	@mkdir -p demo
	$(BIN)/teleor run examples/towers_two_arm.tr --world two-arm --scenario demo --until-done \
		--record demo/towers.gif --trace demo/trace.jsonl
	$(BIN)/teleor conform demo/trace.jsonl --program examples/towers_two_arm.tr
	$(BIN)/teleor plot demo/trace.jsonl -o demo/timeline.png

# A picture of the browser view during the demo's run (README): the demo with --web, its
# page in the headless Chromium the browser tests use, paused at 12.5 s and saved.
screenshot: $(STAMP) $(NATIVE)
	$(BIN)/python -m teleor.view.screenshot docs/view.png

# Model-check spec/ (every model, the reachability checks, every mutant) and run the Z3
# proofs (the induction, and the Z3 relation against the model checker's graph of
# MCTaskArbiter2, with its mutants); prints a line per row (wall and CPU seconds) and exits 1
# if anything is not as expected.  Runs every row
# under TLC (TLA2TOOLS_JAR, else ../shared/tools/tla2tools.jar, else tools/tla2tools.jar:
# see `make tlc`) and tla-checker (.tools/bin/tla) when both exist, and fails when they
# disagree.
check: $(STAMP) checkers
	$(BIN)/python spec/check.py

# make check, and the models too slow for it (spec/full/: liveness on 4 tasks with changes
# of mind, about 8 minutes under TLC); run by hand (.ci/run runs `make check`).
check-full: $(STAMP) checkers
	$(BIN)/python spec/check.py --full

# Mutation testing of teleor/runtime/arbiter.py with mutmut (config: pyproject.toml's
# [tool.mutmut]); each mutant runs the arbiter's rule, API and small-model graph tests.
# Prints the score; the survivors and why each is equivalent: README.md (the formal model).
mutation: $(STAMP) checkers
	rm -rf mutants
	$(BIN)/mutmut run --max-children 2
	$(BIN)/mutmut results

# TeleoR 1.0, the differential tests' oracle (tests/differential/), built from the TeleoR 1.0
# tools folder (../shared/tools/teleor1, or TELEOR1_TOOLS) into .tools/teleor1 with its
# build.sh: about 90-190 s on two cores the first time, nothing afterwards (build.sh checks
# its stamp).  Needs the Debian packages build-essential pkg-config libpcre2-dev
# libglib2.0-dev python3 xz-utils (.ci/run installs them).
TELEOR1_TOOLS ?= $(firstword $(wildcard ../shared/tools/teleor1 ../../shared/tools/teleor1 /work/shared/tools/teleor1))
ORACLE := $(TOOLS)/teleor1

oracle:
	@test -n "$(TELEOR1_TOOLS)" && test -x "$(TELEOR1_TOOLS)/build.sh" || { echo "make oracle: the TeleoR 1.0 tools folder (build.sh, run1.sh) is not at ../shared/tools/teleor1: give TELEOR1_TOOLS=FOLDER" >&2; exit 1; }
	sh "$(TELEOR1_TOOLS)/build.sh" "$(ORACLE)"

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

# Leaves the oracle (.tools/teleor1) alone: building it again takes minutes.  A .tools that
# is a symbolic link (a worktree sharing the main checkout's tools) is not emptied.
clean:
	rm -rf $(VENV) .mypy_cache .pytest_cache .hypothesis $(NATIVE) teleor/lang/_lalr_native*.so
	@if [ -d $(TOOLS) ] && [ ! -L $(TOOLS) ]; then \
	  find $(TOOLS) -mindepth 1 -maxdepth 1 ! -name teleor1 -exec rm -rf {} +; fi
