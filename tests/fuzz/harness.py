"""The fuzz suite's machinery: a seeded generator and mutator of programs, queries,
percept scripts, layouts and traces, and an in-process runner of every ``teleor``
command with the oracle of issue #15: each run ends in success or in a diagnostic (exit
0, 1 or 2 with something said), never an internal error (exit 3, a traceback), never a
hang over 10 s, never unbounded memory."""

from __future__ import annotations

import contextlib
import io
import json
import os
import random
import re
import resource
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from tests.fuzz.progs import program as relation_program

ROOT = Path(__file__).resolve().parent.parent.parent
TIME_LIMIT_S = 10.0
MEMORY_LIMIT_MB = 1500       # growth of the process's peak RSS over one run

_CASE = re.compile(r"^\[case [^\]]*\]\n(.*?)(?=^\[case |\Z)", re.M | re.S)


def corpus() -> list[str]:
    """Seed programs: the examples, every case of the check and syntax test data, and a
    few generated relation programs."""
    out = [p.read_text() for p in sorted(ROOT.glob("examples/*.tr"))]
    out += [p.read_text() for p in sorted(ROOT.glob("examples/*.qlg"))]
    for data in sorted([*ROOT.glob("tests/check/data/*.test"),
                        *ROOT.glob("tests/lang/data/*.test")]):
        out += [m.group(1) for m in _CASE.finditer(data.read_text())]
    out += [relation_program(seed).source for seed in range(5)]
    return out


TOKENS = ["(", ")", "[", "]", "{", "}", ",", "&", "~>", "<=", "=", "\\=", "::", "..", "|",
          "-", "+", "*", "/", "not ", "true", "false", "X", "_", "f(", "1", "0.5", "'q'",
          '"s"', "%", "/*", "*/", "\n", "  ", "min ", "while ", "until ", "++", "$g",
          "task_atomic ", "tel_start ", "rel ", "percept ", "durative ", "::=", "1..3",
          "X = f(X)", "1e999", "9" * 5000, "- " * 400 + "1", "-" * 200 + "X",
          "(" * 150, ")" * 150, "[" * 150, "\x00", "\u00e9", "\t", "remember([p])"]


class Mutator:
    def __init__(self, rng: random.Random) -> None:
        self.rng = rng

    def text(self, src: str, n: int | None = None) -> str:
        """A few random edits of ``src``: deletions, insertions of grammar tokens and
        nasty literals, duplicated or swapped lines, changed numbers."""
        rng = self.rng
        for _ in range(n if n is not None else rng.randint(1, 4)):
            if not src:
                src = rng.choice(TOKENS)
                continue
            op = rng.random()
            i = rng.randrange(len(src) + 1)
            if op < 0.25:
                j = min(len(src), i + rng.randint(1, 12))
                src = src[:i] + src[j:]
            elif op < 0.6:
                src = src[:i] + rng.choice(TOKENS) + src[i:]
            elif op < 0.7:
                lines = src.split("\n")
                k = rng.randrange(len(lines))
                lines.insert(k, lines[k])
                src = "\n".join(lines)
            elif op < 0.8:
                lines = src.split("\n")
                a, b = rng.randrange(len(lines)), rng.randrange(len(lines))
                lines[a], lines[b] = lines[b], lines[a]
                src = "\n".join(lines)
            elif op < 0.9:
                src = re.sub(r"\d+", lambda m: rng.choice(
                    ["0", "-1", "99999999999999999999", "9" * 4400, "1.5", "1e308"]), src,
                    count=1)
            else:
                src = src[:i] + chr(rng.randrange(1, 0x3000)) + src[i:]
        return src

    def json_value(self, value: object) -> str:
        """JSON text of ``value``, perhaps broken: not an object, bad numbers, nesting,
        repeated keys, cut short."""
        rng = self.rng
        text = json.dumps(value)
        op = rng.random()
        if op < 0.15:
            return rng.choice(["[]", "5", "null", '"x"', "true", "{}", "[" * 3000 + "]" * 3000,
                               '{"a": ' * 2000 + "1" + "}" * 2000])
        if op < 0.3:
            return text.replace("1", rng.choice(["NaN", "Infinity", "-Infinity", "1e400",
                                                 "9" * 5000, "-1", "0.000001"]), 1)
        if op < 0.4 and text.startswith("{") and len(text) > 2:
            key = rng.choice(list(value)) if isinstance(value, dict) and value else "t"
            return text[:-1] + f", {json.dumps(key)}: {json.dumps(rng.choice([1, [], 'x']))}}}"
        if op < 0.5:
            return text[:rng.randrange(len(text) + 1)]
        if op < 0.6:
            return self.text(text, 1)
        return text


# ---------------------------------------------------------------- running commands
@dataclass
class Outcome:
    argv: list[str]
    code: int
    out: str
    err: str
    seconds: float

    def problem(self) -> str | None:
        """What breaks the oracle, or None."""
        text = self.out + self.err
        if self.seconds > TIME_LIMIT_S:
            return f"took {self.seconds:.1f} s"
        if self.code == 3 or "internal error" in text or "Traceback (most recent" in text:
            return f"internal error (exit {self.code}): {text[-600:]}"
        if self.code not in (0, 1, 2):
            return f"exit {self.code}"
        if self.code == 2 and not re.search(r"error|\[[\w-]+\]", text):
            return f"exit 2 with no diagnostic: {text[-300:]}"
        return None


def _rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def run(argv: list[str], stdin: str = "") -> Outcome:
    """Run ``teleor ARGV`` in this process (on a thread, so a hang is caught), with its
    output captured."""
    from teleor.cli import main
    out, err = io.StringIO(), io.StringIO()
    result: list[int] = []

    def target() -> None:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                result.append(main(argv))
            except SystemExit as exc:        # argparse's usage errors
                result.append(exc.code if isinstance(exc.code, int) else 2)
            except BaseException as exc:     # anything else escaping main is a bug
                print(f"Traceback (most recent call last): {type(exc).__name__}: {exc}",
                      file=err)
                result.append(3)
    before = _rss_mb()
    streams = sys.stdout, sys.stderr
    t0 = time.perf_counter()
    th = threading.Thread(target=target, name="fuzz-case", daemon=True)
    th.start()
    th.join(TIME_LIMIT_S * 3)
    seconds = time.perf_counter() - t0
    if th.is_alive():          # hung: its redirection of the streams must not outlive it
        sys.stdout, sys.stderr = streams
        return Outcome(argv, -1, out.getvalue(), err.getvalue(), seconds)
    grown = _rss_mb() - before
    if grown > MEMORY_LIMIT_MB:
        return Outcome(argv, -2, out.getvalue(), f"peak memory grew {grown:.0f} MB", seconds)
    return Outcome(argv, result[0] if result else 3, out.getvalue(), err.getvalue(), seconds)


# ---------------------------------------------------------------- one fuzz case
def _queries(rng: random.Random, src: str) -> list[str]:
    names = sorted(set(re.findall(r"^([a-z]\w*)\(", src, re.M))) or ["p"]
    out = []
    for _ in range(2):
        name = rng.choice(names)
        n = rng.randint(0, 3)
        args = [rng.choice(["X", "Y", "_", "a", "1", "[X, ..Y]", "f(X)", "[]", "9" * 4400,
                            "-1"]) for _ in range(n)]
        q = f"{name}({', '.join(args)})" if args else name
        q += rng.choice(["", " & X = f(X)", " & length(X, N)", " & not p", " & X = Y",
                         " & Z is 1 / 0", " & L = [_, _, .._]"])
        out.append(q)
    out.append(rng.choice(["X = f(X)", "X = f(Y) & Y = g(X)", "f(X, Y) = f(Y, g(X))",
                           "X = [a, ..X]", "length(L, N)", "1 / 0 = X", "X = " + "- " * 501
                           + "1"]))
    return out


def _script(rng: random.Random, m: Mutator, n: int) -> str:
    lines = []
    t = 0.0
    facts = ["on(1, table1)", "on(2, table1)", "on(1, 2)", "holding(arm1, 1)", "go",
             "reading(1, 2)", "on(3, table1)", "on(4, 3)", "holding(arm1, 2)", "see(bottle)"]
    if rng.random() < 0.3:
        facts += rng.sample(["on(X, 1)", "p(" + "9" * 5000 + ")", "f(", "[]", "X = f(X)",
                             "on(1, " + "[" * 200 + ")"], 2)
    for _ in range(n):
        t += rng.choice([0.0, 0.5, 1.0, -2.0])
        kind = rng.random()
        if kind < 0.4:
            obj: dict[str, object] = {"t": t, "percepts": rng.sample(facts, 3)}
        elif kind < 0.6:
            obj = {"t": t, "add": rng.sample(facts, 2), "remove": rng.sample(facts, 1)}
        elif kind < 0.75:
            obj = {"t": t, "message": rng.choice(["hello", "go(1)", "", "f(", []]),
                   "from": rng.choice(["bob", "x@y", [], 5])}
        else:
            obj = {"t": t}
        lines.append(m.json_value(obj) if rng.random() < 0.3 else json.dumps(obj))
    return "\n".join(lines) + "\n"


def fuzz_case(seed: int, tmp: Path, corpus_: list[str]) -> list[Outcome]:
    """One seeded case: a mutated program through parse, fmt, check, query and trace,
    or a mutated percept script, layout or trace through trace, run and conform."""
    rng = random.Random(seed)
    m = Mutator(rng)
    kind = seed % 10
    base = rng.choice(corpus_)
    if kind in (7, 8):               # a program with a percept script that fits it
        name, script_name, tasks = rng.choice(SCRIPTED)
        base = (ROOT / "examples" / name).read_text()
    light = kind >= 5                # queries and traces: programs that mostly still parse
    src = (m.text(base, 1) if rng.random() < 0.3 else base) if light else (
        m.text(base) if rng.random() < 0.85 else base)
    prog = tmp / f"p{seed}.tr"
    prog.write_text(src, encoding="utf-8", errors="surrogatepass")
    outcomes: list[Outcome] = []
    if kind <= 2:
        outcomes.append(run(["parse", str(prog)]))
        fmt = run(["fmt", str(prog)])
        outcomes.append(fmt)
        if fmt.code == 0:
            again = tmp / f"f{seed}.tr"
            again.write_text(fmt.out, encoding="utf-8")
            reparsed = run(["parse", str(again)])
            if reparsed.code != 0:
                reparsed.code = 3          # fmt made a valid file invalid: a bug
                reparsed.err += f"\nfmt output does not parse:\n{fmt.out[:2000]}"
            outcomes.append(reparsed)
    elif kind <= 4:
        outcomes.append(run(["check", "--no-z3", str(prog)]))
    elif kind <= 6:
        facts = tmp / f"w{seed}.facts"
        facts.write_text(m.text("on(1, table1)\non(2, 1)\nholding(arm1, 3)\nseen(a)\n", 2))
        for q in _queries(rng, src):
            argv = ["query", str(prog), q, rng.choice(["--all", "--limit=3", "--limit=1"])]
            if rng.random() < 0.5:
                argv += ["--facts", str(facts)]
            outcomes.append(run(argv))
    elif kind <= 8:
        script = tmp / f"s{seed}.jsonl"
        if rng.random() < 0.3:
            script.write_text(_script(rng, m, rng.randint(1, 6)))
        else:
            lines = (ROOT / "examples" / script_name).read_text().splitlines()
            for _ in range(rng.randint(0, 2)):
                i = rng.randrange(len(lines))
                lines[i] = m.json_value(_json(lines[i])) if rng.random() < 0.5 else \
                    m.text(lines[i], 1)
            script.write_text("\n".join(lines) + "\n")
        argv = ["trace", str(prog), "--percepts", str(script), "--format",
                rng.choice(["text", "jsonl"])]
        for task in (tasks if rng.random() < 0.9 else [rng.choice(tasks)] * 2):
            argv += ["--task", task if rng.random() < 0.9 else m.text(task, 1)]
        if rng.random() < 0.3:
            argv.append("--debug")
        if rng.random() < 0.2:
            argv += ["--until", rng.choice(["20", "nan", "-1", "inf", "1e999"])]
        if rng.random() < 0.2:
            argv += ["--until", rng.choice(["5", "nan", "-1", "inf", "1e9"])]
        outcomes.append(run(argv))
    else:
        outcomes.append(_conform_or_layout(rng, m, seed, tmp))
    return outcomes


def _json(line: str) -> object:
    """A line's JSON value (a line an earlier mutation broke: as a string)."""
    try:
        return json.loads(line)
    except ValueError:
        return line


SCRIPTED = [("towers_one_arm.tr", "towers_percepts.jsonl",
             ["a=makeTower([2, 1])", "b=makeTower([4, 3])"]),
            ("towers_one_arm.tr", "towers_percepts.jsonl", ["makeTower([3, 2, 1])"]),
            ("bottle.tr", "bottle_percepts.jsonl", ["collect()"])]

_TRACE: list[str] = []


def _base_trace() -> list[str]:
    if not _TRACE:
        o = run(["trace", str(ROOT / "examples" / "towers_one_arm.tr"), "--task",
                 "a=makeTower([2, 1])", "--task", "b=makeTower([4, 3])", "--percepts",
                 str(ROOT / "examples" / "towers_percepts.jsonl"), "--format", "jsonl"])
        _TRACE.extend(o.out.splitlines())
    return _TRACE


def _conform_or_layout(rng: random.Random, m: Mutator, seed: int, tmp: Path) -> Outcome:
    if rng.random() < 0.75:
        lines = list(_base_trace())
        for _ in range(rng.randint(1, 3)):
            i = rng.randrange(len(lines))
            op = rng.random()
            if op < 0.5:
                lines[i] = m.json_value(_json(lines[i]))
            elif op < 0.7:
                del lines[i]
            else:
                ev = _json(lines[i])
                if isinstance(ev, dict) and ev.get("event") == "arbiter":
                    key = rng.choice(list(ev))
                    ev[key] = rng.choice([None, [], {}, 5, "x", [[1, 2]], {"a": "b"}])
                lines[i] = json.dumps(ev)
        trace = tmp / f"t{seed}.jsonl"
        trace.write_text("\n".join(lines) + "\n")
        return run(["conform", str(trace), "--tlatools", str(tmp / "no-tlatools")])
    layout = tmp / f"l{seed}.json"
    layout.write_text(m.json_value(rng.choice([
        {"table1": [[1, 2]], "shared": [], "table2": [[3]]},
        {"table1": [[1], [2]], "table2": [[3, 4, 5]]},
        {"table3": [[1]]}, {"table1": [[1, 1]]}, {"table1": "x"}])))
    argv = ["run", str(ROOT / "examples" / "towers_two_arm.tr"), "--layout", str(layout),
            "--quiet", "--max-sim-time", rng.choice(["2", "nan", "-3", "inf"]),
            "--rate", rng.choice(["10", "0", "nan", "-1", "1e999"])]
    return run(argv)
