"""Messages: what a rule sends, and what ``handle_message`` receives.

A sent message (``Msg to Agent``, ``Msg to_thread Thread``, in a rule's actions, after
``++`` or in an action rule) may be any term (TeleoR 1.0's ``to`` takes ``??term``), but,
as in TeleoR 1.0, a term built with a constructor must be built with one that something
declares: a constructor of some declared type (the program's, or one of 1.0's own such as
``res_(...)``), or a declared relation, action, procedure, percept or robot action (whose
calls are terms of their call types), or a function (which is evaluated).  A constructor
nothing declares (often a misspelt one) is a ``message-type`` error; the arguments of a
declared one are checked against its declaration by :mod:`teleor.check.types`.

When the program declares no message type, such a send is an ``undeclared-constructor``
warning instead (the paper's own ``task_wrapper`` sends an undeclared ``help(...)``).

The program's message type -- the type ``message`` (``def message ::= help(term, nat) |
retry(term)``), or the declared type of ``handle_message``'s first argument -- only says
what reaches ``handle_message`` (TeleoR 1.0's system declaration is
``handle_message(!message, !agent_handle)``): every pattern of a ``handle_message`` rule
must be a value of it (when ``handle_message`` has no declaration of its own; a declared
one is checked with the other declarations, :mod:`teleor.check.types`).  A pattern that
cannot be one is a ``message-type`` error naming the constructor or argument at fault.
Variables fit anything here: what they hold is checked where they are bound.
"""

from __future__ import annotations

from typing import Any, assert_never

from teleor import diagnostics as d
from teleor.check.types import expr_text
from teleor.model import ANY, BUILTINS, FLOAT, TOP, Key, Model, Shapes, Types, key_of, meet
from teleor.diagnostics import Diagnostic
from teleor.lang import ast as A


def message_type(types: Types) -> tuple[Shapes, str] | None:
    """The shapes of the program's messages and how to name them, if it declares them."""
    if "message" in types.defs:
        return types.named("message"), "the program's message type"
    decl = types.decls.get(("handle_message", 2))
    if decl is not None and decl.params is not None:
        shapes = types.expand(decl.params[0].type)
        if shapes != TOP:
            return shapes, "the type of handle_message's message argument"
    return None


def _alternatives(shapes: Shapes) -> str:
    names = sorted({f"{s[1]}/{len(s[2])}" for s in shapes if s[0] == "struct"} |
                   {str(s[1]) for s in shapes if s[0] == "a"})
    return ", ".join(names[:8]) + (", ..." if len(names) > 8 else "")


def _shapes_text(shapes: Shapes) -> str:
    words = []
    for s in sorted(shapes, key=repr):
        if s[0] in ("nat", "int", "float", "atom", "string"):
            words.append({"nat": "a nat", "int": "an int", "float": "a number",
                          "atom": "an atom", "string": "a string"}[s[0]])
        elif s[0] == "range":
            words.append(f"in {s[1]}..{s[2]}")
        elif s[0] in ("a", "i"):
            words.append(f"`{s[1]}`")
        elif s[0] == "s":
            words.append(f'"{s[1]}"')
        elif s[0] == "struct":
            words.append(f"{s[1]}/{len(s[2])}")
        elif s[0] == "list":
            words.append("a list")
    return " or ".join(words[:6]) + (" or ..." if len(words) > 6 else "") or "of its type"


def fits(e: A.Expr, shapes: Shapes) -> str | None:
    """Why term ``e`` cannot be a value of ``shapes`` (``None``: it can)."""
    if shapes == TOP or ANY in shapes:
        return None
    match e:
        case A.Neg() if isinstance(e.operand, A.Num):
            return fits(A.Num(-e.operand.value, e.span), shapes)
        case A.Atom() | A.Num() | A.Str():
            v = (("a", e.name) if isinstance(e, A.Atom) else ("s", e.value)
                 if isinstance(e, A.Str) else ("i", e.value) if isinstance(e.value, int)
                 else FLOAT)
            return None if meet(frozenset({v}), shapes) else \
                f"`{expr_text(e)}` is not {_shapes_text(shapes)}"
        case A.Call():
            structs = [s for s in shapes if s[0] == "struct" and s[1] == e.name
                       and len(s[2]) == len(e.args)]
            if not structs:
                return f"`{expr_text(e)}` is none of {_alternatives(shapes)}"
            for i, a in enumerate(e.args):
                part: Shapes = frozenset().union(*(s[2][i] for s in structs))
                why = fits(a, part)
                if why is not None:
                    return f"argument {i + 1} of {e.name}: {why}"
            return None
        case A.ListExpr():
            inner = [s[1] for s in shapes if s[0] == "list"]
            if not inner:
                return "a list is not one"
            elem: Shapes = frozenset().union(*inner)
            for x in e.items:
                why = fits(x, elem)
                if why is not None:
                    return f"an element: {why}"
            return None
        case A.TupleExpr():
            tuples = [s for s in shapes if s[0] == "tuple" and len(s[1]) == len(e.items)]
            return None if tuples else f"a tuple of {len(e.items)} is not one"
        case (A.Var() | A.Neg() | A.BinOp() | A.GlobalRef() | A.Handle() | A.Comprehension()
              | A.SetExpr() | A.SetComprehension() | A.UnOp() | A.Apply()):
            return None               # a value known only when the message is sent
        case _:
            assert_never(e)


def _sends(node: Any) -> list[A.Send]:
    out = []
    stack = [node]
    while stack:
        x = stack.pop()
        if isinstance(x, A.Send):
            out.append(x)
        elif isinstance(x, (tuple, list)):
            stack.extend(x)
        elif hasattr(x, "__dataclass_fields__") and not isinstance(x, (A.Decl, A.TypeDef)):
            stack.extend(getattr(x, f) for f in x.__dataclass_fields__ if f != "span")
    return sorted(out, key=lambda s: (s.span.line, s.span.column))


def undeclared(e: A.Expr, types: Types, known: set[Key]) -> A.Call | None:
    """The first term inside ``e`` built with a constructor nothing declares (``known``:
    the program's and the built-in code, by key), or None."""
    stack: list[A.Expr] = [e]
    while stack:
        x = stack.pop()
        match x:
            case A.Call():
                key = key_of(x)
                if key in known:
                    continue          # a call term or a function: its declaration checks it
                if types.constructor(key) is None:
                    return x
                stack.extend(reversed(x.args))
            case A.ListExpr() | A.TupleExpr() | A.SetExpr():
                stack.extend(reversed(x.items))
                if isinstance(x, A.ListExpr) and x.tail is not None:
                    stack.append(x.tail)
            case _:
                pass
    return None


def check_messages(prog: A.Program, file: str, model: Model | None = None
                   ) -> list[Diagnostic]:
    model = model if model is not None else Model.of(prog)
    types = model.types
    known = (set(types.decls) | set(BUILTINS.entries) | model.functions
             | set(model.rel_rules) | set(model.act_rules) | set(model.procedures))
    out = []
    got = message_type(types)
    for send in _sends(prog.items):
        bad = undeclared(send.message, types, known)
        if bad is None:
            continue
        why = (f"`{expr_text(bad)}` is not a term of any declared type: no type has the "
               f"constructor {bad.name}/{len(bad.args)}, and no relation, action or "
               f"procedure of that name is declared")
        if got is not None:
            out.append(Diagnostic.error(d.MESSAGE_TYPE, bad.span, why, file))
        else:
            out.append(Diagnostic.warning(
                d.UNDECLARED_CONSTRUCTOR, bad.span, why + " (TeleoR 1.0 refuses such a "
                f"message: declare its type, e.g. `def message ::= {bad.name}(...)`)", file))
    if got is None or ("handle_message", 2) in types.decls:
        return out
    shapes, what = got
    for it in prog.items:
        if isinstance(it, A.ActRule) and isinstance(it.head, A.Call) and \
                it.head.name == "handle_message" and len(it.head.args) == 2:
            pat = it.head.args[0]
            unfit = fits(pat, shapes)
            if unfit is not None:
                out.append(Diagnostic.error(
                    d.MESSAGE_TYPE, getattr(pat, "span", it.span),
                    f"handle_message never receives `{expr_text(pat)}`: it is not a "
                    f"message of {what}: {unfit}", file))
    return out
