"""TeleoR 1.0 itself as an agent on a Pedro router, for tests: its interpreter (``qem`` with
``teleor.qx``, as the tools' run1.py starts it) registered under a name, a program
consulted, and commands typed at its prompt one at a time (its top level loses input that
arrives with the previous command).  Its output is collected, so a test can read what the
program wrote."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import threading
import time
from pathlib import Path

from tests.net.pedro_router import teleor1_home

PROMPT = "| ?~>"


class Teleor1Agent:
    def __init__(self, port: int, name: str, program: Path, workdir: Path) -> None:
        home = teleor1_home()
        qp, qulog = home / "qp", home / "qulog"
        workdir.mkdir(parents=True, exist_ok=True)
        self.program = workdir / program.name
        shutil.copy(program, self.program)
        env = dict(os.environ, QPHOME=str(qp),
                   PATH=f"{qp / 'bin'}{os.pathsep}{qulog / 'bin'}{os.pathsep}"
                        f"{os.environ.get('PATH', '')}")
        self.p = subprocess.Popen(
            [str(qp / "bin" / "qem"), "-d", "2500", "-s", "300", "-Q",
             str(qulog / "bin" / "teleor.qx"), "-N", "localhost", "-P", str(port), "-A", name,
             "--"], stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
            cwd=workdir, env=env, start_new_session=True)
        self.name = name
        self._out: list[str] = []
        self._cv = threading.Condition()
        threading.Thread(target=self._read, daemon=True).start()
        if not self._wait_prompts(1, 60):
            raise RuntimeError(f"TeleoR 1.0 did not start:\n{self.output()}")

    def _read(self) -> None:
        assert self.p.stdout is not None
        while True:
            chunk = self.p.stdout.read1(4096)  # type: ignore[attr-defined]
            if not chunk:
                break
            with self._cv:
                self._out.append(chunk.decode("utf-8", "replace"))
                self._cv.notify_all()

    def output(self) -> str:
        with self._cv:
            return "".join(self._out)

    def _prompts(self) -> int:
        return self.output().count(PROMPT)

    def _wait_prompts(self, n: int, timeout: float) -> bool:
        end = time.monotonic() + timeout
        with self._cv:
            while "".join(self._out).count(PROMPT) < n:
                left = end - time.monotonic()
                if left <= 0 or self.p.poll() is not None:
                    return False
                self._cv.wait(min(left, 0.2))
        return True

    def command(self, text: str, timeout: float = 60.0) -> str:
        """Type one command; what the interpreter printed until its next prompt."""
        n = self._prompts()
        start = len(self.output())
        assert self.p.stdin is not None
        self.p.stdin.write((text.strip().rstrip(".") + ".\n").encode())
        self.p.stdin.flush()
        self._wait_prompts(n + 1, timeout)
        return self.output()[start:]

    def consult(self) -> None:
        out = self.command(f"consult '{self.program.stem}'", 120)
        if "consulted" not in out or "rror" in out:
            raise RuntimeError(f"TeleoR 1.0 did not consult {self.program.name}:\n{out}")

    def wait_output(self, text: str, timeout: float = 20.0) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if text in self.output():
                return True
            time.sleep(0.05)
        return text in self.output()

    def stop(self) -> None:
        if self.p.poll() is None:
            try:
                os.killpg(self.p.pid, signal.SIGTERM)
            except ProcessLookupError:
                pass
            try:
                self.p.wait(5)
            except subprocess.TimeoutExpired:
                os.killpg(self.p.pid, signal.SIGKILL)
                self.p.wait()
