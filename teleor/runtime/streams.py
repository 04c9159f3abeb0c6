"""Streams: TeleoR 1.0's ``open/3``, ``close/1`` and the stream arguments of its reading
and writing actions.

``open(File, read | write | append, S)`` opens a file and binds S to ``stream_(N)``;
``get_line``, ``read_term``, ``read_op_term`` and ``peek`` read from such a stream,
``put_line``, ``write_list``, ``write_op_term`` and ``flush_output`` write to it (or to
``stdout``/``stderr``, which are the round's output).  The streams belong to the process,
as in 1.0.  Reading ``stdin`` is not provided: it would block the agent's evaluation loop
(``unsupported``).  A stream that is not open, or not open for the direction asked, raises
1.0's exception (``stream_not_open(...)``, ``stream_not_readable(...)``,
``stream_not_writeable(...)``), which ``try ... except`` catches.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from typing import IO

from teleor.logic.terms import Atom, Struct, Term, deref, term_text
from teleor.model.registry import UNSUPPORTED_ACTIONS

MODES = {"read": "r", "write": "w", "append": "a"}
STANDARD = ("stdin", "stdout", "stderr")


class StreamError(Exception):
    """A stream fault: the message, and 1.0's exception term for it."""

    def __init__(self, code: str, message: str, exception: Term) -> None:
        super().__init__(message)
        self.code = code
        self.message = message
        self.exception = exception


@dataclass
class _Open:
    file: IO[str]
    reading: bool
    name: str


_LOCK = threading.Lock()
_STREAMS: dict[int, _Open] = {}
_NEXT = [3]          # 0, 1, 2 are stdin, stdout, stderr, as in 1.0


def _exception(name: str, call: str) -> Term:
    return Struct(name, (call,))


def open_stream(filename: Term, mode: Term, call: str) -> Term:
    """Open ``filename`` for ``read``, ``write`` or ``append``: the stream ``stream_(N)``."""
    f, m = deref(filename), deref(mode)
    if type(f) is not Atom or type(m) is not Atom or m.name not in MODES:
        raise StreamError("eval-error", f"{call}: open needs a file name and read, write or "
                          "append", _exception("action_failure", call))
    try:
        handle = open(f.name, MODES[m.name], encoding="utf-8")
    except OSError as err:
        raise StreamError("eval-error", f"{call}: {err.strerror or err}",
                          _exception("action_failure", call)) from None
    with _LOCK:
        n = _NEXT[0]
        _NEXT[0] += 1
        _STREAMS[n] = _Open(handle, m.name == "read", f.name)
    return Struct("stream_", (n,))


def _number(stream: Term) -> int | None:
    s = deref(stream)
    if type(s) is Struct and s.name == "stream_" and len(s.args) == 1:
        n = deref(s.args[0])
        return n if type(n) is int else None
    return None


def standard(stream: Term) -> str | None:
    """``stdin``, ``stdout`` or ``stderr`` if ``stream`` is one of them."""
    s = deref(stream)
    return s.name if type(s) is Atom and s.name in STANDARD else None


def _get(stream: Term, reading: bool, call: str) -> _Open:
    n = _number(stream)
    if n is None:
        raise StreamError("eval-error", f"{call}: `{term_text(deref(stream))}` is not a "
                          "stream", _exception("stream_not_open", call))
    with _LOCK:
        got = _STREAMS.get(n)
    if got is None:
        raise StreamError("eval-error", f"{call}: stream_({n}) is not open",
                          _exception("stream_not_open", call))
    if got.reading != reading:
        what = "stream_not_readable" if reading else "stream_not_writeable"
        raise StreamError("eval-error", f"{call}: stream_({n}) ({got.name}) is not open for "
                          f"{'reading' if reading else 'writing'}", _exception(what, call))
    return got


def close_stream(stream: Term, call: str) -> None:
    if standard(stream) is not None:
        return                     # (1.0 does not close the standard streams either)
    got = _get_any(stream, call)
    got.file.close()
    n = _number(stream)
    with _LOCK:
        _STREAMS.pop(n if n is not None else -1, None)


def _get_any(stream: Term, call: str) -> _Open:
    n = _number(stream)
    with _LOCK:
        got = _STREAMS.get(n) if n is not None else None
    if got is None:
        raise StreamError("eval-error", f"{call}: `{term_text(deref(stream))}` is not an open "
                          "stream", _exception("stream_not_open", call))
    return got


def stdin_unsupported(call: str) -> StreamError:
    why = UNSUPPORTED_ACTIONS[("get_line", 1)]
    return StreamError("unsupported", f"{call}: {why}", _exception("action_failure", call))


def write(stream: Term, text: str, call: str) -> None:
    """Write ``text`` to a file stream (the standard ones are the caller's)."""
    got = _get(stream, False, call)
    got.file.write(text)


def flush(stream: Term, call: str) -> None:
    if standard(stream) is None:
        _get(stream, False, call).file.flush()


def read_line(stream: Term, call: str) -> str | None:
    """The next line, without its newline; None at the end of the file."""
    got = _get(stream, True, call)
    line = got.file.readline()
    if line == "":
        return None
    return line[:-1] if line.endswith("\n") else line


def peek_char(stream: Term, call: str) -> str:
    """The next character, not taken ('' at the end of the file)."""
    got = _get(stream, True, call)
    pos = got.file.tell()
    ch = got.file.read(1)
    got.file.seek(pos)
    return ch


def read_term_text(stream: Term, call: str) -> str | None:
    """The text of the next term: up to a full stop followed by white space or the end of
    the file, outside quotes and comments (without the stop); None at the end of the file."""
    got = _get(stream, True, call)
    out: list[str] = []
    quote: str | None = None
    while True:
        ch = got.file.read(1)
        if ch == "":
            text = "".join(out).strip()
            return text or None
        if quote is not None:
            out.append(ch)
            if ch == "\\":
                out.append(got.file.read(1))
            elif ch == quote:
                quote = None
            continue
        if ch in "\"'":
            quote = ch
            out.append(ch)
            continue
        if ch == "%":
            got.file.readline()
            out.append("\n")
            continue
        if ch == ".":
            pos = got.file.tell()
            nxt = got.file.read(1)
            if nxt == "" or nxt.isspace():
                text = "".join(out).strip()
                if text:
                    return text
                continue
            got.file.seek(pos)
        out.append(ch)
