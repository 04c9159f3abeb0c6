"""teleor: the TeleoR teleo-reactive robot-agent language -- parser, analyser, runtime."""

from __future__ import annotations

__version__ = "0.1.0"
