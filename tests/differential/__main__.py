"""``python -m tests.differential``: the harness by hand (README of tests/differential)."""

from tests.differential.cli import main

raise SystemExit(main())
