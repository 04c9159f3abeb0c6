"""The built-in listing, now owned by the model's registry (:mod:`teleor.model.registry`);
these names stay for the modules and tests that import them from here."""

from __future__ import annotations

from teleor.model.registry import SIGNATURES, UNSUPPORTED_ACTIONS, builtin_decls, keys_of

RUNTIME_UNSUPPORTED = UNSUPPORTED_ACTIONS
"""Built-in actions the checker accepts but the runtime stops at, and why."""

__all__ = ["RUNTIME_UNSUPPORTED", "SIGNATURES", "builtin_decls", "keys_of"]
