"""docs/language.md against the implementation: its built-in tables list exactly what the
engine and the checker know (both ways), its relation and function examples give the
answers it says, and its side-by-side spellings parse to the same syntax tree."""

from __future__ import annotations

import re

import pytest

from teleor.check import symbols
from teleor.lang import parser
from teleor.lang.parser import parse_query
from teleor.logic import builtins as B
from teleor.logic.builtins import EvalError
from teleor.logic.compile import CONTROL_RELATIONS
from teleor.logic.solve import Engine
from tests.conftest import ROOT

DOC = (ROOT / "docs" / "language.md").read_text()
ROW = re.compile(r"^\| `([a-z_][A-Za-z0-9_]*)/(\d+)` \| ([a-z ]+) \| (.*?) \| `(.*?)` \| (.*?) \|$", re.M)
Key = tuple[str, int]


def rows() -> list[tuple[Key, str, str, str]]:
    """(name/arity, kind, example, first answer) of every row of the built-in tables."""
    section = DOC[DOC.index("## 10. Built-in"):]
    return [((m.group(1), int(m.group(2))), m.group(3), m.group(5), m.group(6).strip("`"))
            for m in ROW.finditer(section)]


def documented(*kinds: str) -> set[Key]:
    return {key for key, kind, _, _ in rows() if kind in kinds}


def test_no_row_is_listed_twice() -> None:
    keys = [key for key, _, _, _ in rows()]
    assert len(keys) == len(set(keys)) and len(keys) > 40


def test_every_built_in_relation_is_documented_and_nothing_else() -> None:
    registry = (set(symbols.BUILTIN_RELATIONS) | set(B.LIST_RELATIONS) | set(CONTROL_RELATIONS)
                | {("type", 2)})
    assert documented("relation", "agent relation") == registry


def test_the_agent_relations_are_the_facts_the_agent_keeps() -> None:
    import teleor
    from teleor.runtime.beliefs import Update
    program = teleor.load(str(ROOT / "examples" / "towers_two_arm.tr"))
    agent = teleor.Agent(program, tasks=[("t1", "makeTower(arm1, [1], table1)")])
    agent.percepts(["on(1, table2)"], time=0.0)
    store = agent._replay.agent.store
    store.apply(Update())
    kept = set(store.snapshot()) - set(store.percept_decls)
    assert documented("agent relation") >= kept
    assert documented("agent relation") <= set(symbols.BUILTIN_RELATIONS)


def test_every_built_in_function_is_documented_and_nothing_else() -> None:
    assert documented("function") == set(symbols.BUILTIN_FUNCTIONS) | set(B.BUILTIN_FUNCTIONS)


def test_every_built_in_action_is_documented_and_nothing_else() -> None:
    assert documented("action") == set(symbols.BUILTIN_ACTIONS)


ENGINE = Engine(parser.parse_text("colour ::= red | green | blue\n").program)


@pytest.mark.parametrize("key, example, answer",
                         [(k, e, a) for k, kind, e, a in rows()
                          if kind in ("relation", "function")], ids=lambda x: str(x))
def test_each_example_gives_the_answer_the_table_says(key: Key, example: str,
                                                      answer: str) -> None:
    assert re.search(rf"\b{key[0]}\b", example), "the example uses its own built-in"
    if answer == "unsupported":                # a built-in of 1.0 not provided: says why
        with pytest.raises(EvalError, match="is not provided by this runtime"):
            ENGINE.query(example).answers({}, {}, limit=1).__next__()
        return
    got = [a.text() for a in ENGINE.query(example).answers({}, {}, limit=1)]
    assert (got[0] if got else "false") == answer


@pytest.mark.parametrize("key, example", [(k, e) for k, kind, e, _ in rows()
                                          if kind in ("action", "agent relation")],
                         ids=lambda x: str(x))
def test_each_action_and_agent_relation_example_is_a_call_of_it(key: Key, example: str) -> None:
    call = parse_query(example)
    name = getattr(call, "name", None)
    args = getattr(call, "args", ())
    assert (name, len(args)) == key


def cells(title: str) -> list[tuple[str, str]]:
    """The (paper, TeleoR 1.0) code cells of the side-by-side table under ``title``."""
    start = DOC.index(title)
    table = DOC[start:DOC.index("\n\n", DOC.index("|---|", start))]
    out = []
    for line in table.splitlines()[2:]:
        parts = [p.strip() for p in re.split(r"(?<!\\)\|", line)[1:-1]]
        paper, one = parts[1], parts[2]
        code = re.fullmatch(r"`([^`]*)`(?: \(.*\))?", paper)
        if code is None:
            continue
        other = re.fullmatch(r"`([^`]*)`(?: \(.*\)| or .*)?", one)
        out.append((code.group(1).replace("\\|", "|"),
                    code.group(1).replace("\\|", "|") if one == "same" or other is None
                    else other.group(1).replace("\\|", "|")))
    return out


def item(text: str) -> object:
    result = parser.parse_text(text + "\n")
    assert result.ok, (text, [d.message for d in result.diagnostics])
    return result.program


def rule(text: str) -> object:
    return item("p() {\n  " + text + "\n}")


@pytest.mark.parametrize("title, wrap", [("| declares | paper | TeleoR 1.0 |", item),
                                         ("| type | paper | TeleoR 1.0 |", item),
                                         ("| form | paper | TeleoR 1.0 |\n|---|---|---|\n| plain", rule),
                                         ("| form | paper | TeleoR 1.0 |\n|---|---|---|\n| nothing", rule)])
def test_both_spellings_read_as_the_same_program(title: str, wrap: object) -> None:
    pairs = cells(title)
    assert len(pairs) >= 5
    compared = 0
    for paper, one in pairs:
        if wrap is item and (" " not in paper or paper[0] in "([" or "," in paper.split()[0]):
            continue                                      # a type expression, not an item
        if "then" in paper:                               # two lines described in words
            continue
        a, b = wrap(paper), wrap(one)                     # type: ignore[operator]
        assert a == b, (paper, one)
        compared += 1
    assert compared >= 4
