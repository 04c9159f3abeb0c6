"""Checks of numbers given on the command line and in input files (issue #15): no NaN, no
infinity, no negative times; and JSON read without internal errors.

The ``argparse`` types here turn a bad value into a usage error (exit 2) naming the
option: ``--rate nan`` is ``argument --rate: must be a finite number > 0, not 'nan'``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
from typing import Any, Callable


def number(low: float | None = 0.0, high: float | None = None, low_open: bool = False,
           integer: bool = False) -> Callable[[str], Any]:
    """An argparse type: a finite number in ``[low, high]`` (``(low, high]`` with
    ``low_open``)."""
    parts = []
    if low is not None:
        parts.append(f"{'>' if low_open else '>='} {low:g}")
    if high is not None:
        parts.append(f"<= {high:g}")
    want = f"must be a finite {'whole ' if integer else ''}number" + (
        f" {' and '.join(parts)}" if parts else "")

    def check(text: str) -> Any:
        try:
            value: float = int(text) if integer else float(text)
        except (ValueError, OverflowError):
            raise argparse.ArgumentTypeError(f"{want}, not {text!r}") from None
        if not math.isfinite(value) or (low is not None and (
                value < low or (low_open and value == low))) or (
                high is not None and value > high):
            raise argparse.ArgumentTypeError(f"{want}, not {text!r}")
        return value
    check.__name__ = "number"   # argparse names the type in some messages
    return check


seconds = number(0.0)
"""A time or a duration: finite and not negative."""
positive = number(0.0, low_open=True)
"""A rate: finite and above zero."""
probability = number(0.0, 1.0)
"""A probability: 0 to 1."""


class JsonError(ValueError):
    """A line or file that is not JSON the tools can read (``column`` is 1-based)."""

    def __init__(self, message: str, column: int = 1, line: int = 1, key: str | None = None
                 ) -> None:
        super().__init__(message)
        self.message = message
        self.key = key
        self.column = column
        self.line = line


def _no_constant(name: str) -> Any:
    raise JsonError(f"`{name}` is not a JSON number")


def _finite_float(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):
        raise JsonError(f"`{text}` is too large a number")
    return value


def _unique(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise JsonError(f"duplicate key {json.dumps(key)}: each key once", key=key)
        out[key] = value
    return out


def loads(text: str) -> Any:
    """``json.loads`` that refuses ``NaN``/``Infinity`` and turns every way it can fail
    (bad syntax, an integer over Python's digit limit, nesting too deep for the
    interpreter, an object with a key twice) into :class:`JsonError`."""
    try:
        return json.loads(text, parse_constant=_no_constant, parse_float=_finite_float,
                          object_pairs_hook=_unique)
    except json.JSONDecodeError as err:
        raise JsonError(err.msg, err.colno, err.lineno) from None
    except RecursionError:
        raise JsonError("nested too deeply") from None
    except ValueError as err:        # int conversion limit (4,300 digits)
        if isinstance(err, JsonError):
            raise
        raise JsonError(f"a number that cannot be read: {str(err).split(';')[0]}") from None


DEFAULT_WEB_HOST = "127.0.0.1"


def web_address(text: str) -> tuple[str, int]:
    """``[HOST:]PORT`` for ``--web`` (an IPv6 host in brackets, ``[::1]:8765``); the host
    defaults to the loopback address, so the page is served to this machine only."""
    host, port = DEFAULT_WEB_HOST, text.strip()
    if port.startswith("["):
        end = port.find("]")
        if end < 0 or port[end + 1:end + 2] != ":":
            raise argparse.ArgumentTypeError(f"`{text}` is not [HOST:]PORT (an IPv6 host "
                                             "is written in brackets: [::1]:8765)")
        host, port = port[1:end], port[end + 2:]
    elif ":" in port:
        host, port = port.rsplit(":", 1)
        host = host or DEFAULT_WEB_HOST
    if not port.isdigit() or not 0 <= int(port) <= 65535:
        raise argparse.ArgumentTypeError(f"`{text}` is not [HOST:]PORT: the port is a number "
                                         "from 0 to 65535 (0: any free port)")
    return host, int(port)


def unwritable(path: str) -> str | None:
    """Why an output file cannot be written at ``path`` (a directory, a missing or
    read-only folder), or ``None`` if it can (checked before a long run, not after)."""
    if os.path.isdir(path):
        return "it is a directory"
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        return f"the folder `{os.path.dirname(path) or '.'}` does not exist"
    if os.path.exists(path) and not os.access(path, os.W_OK):
        return "the file is read-only"
    if not os.path.exists(path) and not os.access(folder, os.W_OK):
        return f"the folder `{os.path.dirname(path) or '.'}` is read-only"
    return None
