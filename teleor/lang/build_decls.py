"""Builders for type definitions and declarations: polymorphic type heads, string and
number enumerations, zero-argument constructors, higher-order ``rel(...)``/``fun(...)``
types with nested modes, named parameters with ``default`` values, ``mrel``/``mfun`` and
documentation strings."""

from __future__ import annotations

from typing import Any

from lark import Token

from teleor import diagnostics as d
from teleor.lang import ast as A
from teleor.lang.build_base import BuildBase, unquote

DECL_KIND = {
    "percept": "percept", "tel_percept": "percept", "durative": "durative",
    "tel_action": "durative", "discrete": "discrete", "tel": "tel", "tel_start": "tel_start",
    "task_start": "tel_start", "tel_atomic": "tel_atomic", "task_atomic": "tel_atomic",
    "rel": "rel", "fun": "fun", "act": "act", "dyn": "dyn", "mrel": "rel", "mfun": "fun",
}
CODE_TYPES = ("rel", "dyn", "act", "tel", "fun")


def _doc(kids: list[Any]) -> str | None:
    last = kids[-1] if kids else None
    if isinstance(last, Token) and last.type == "STRING":
        return unquote(str(last))
    return None


class DeclBuilders(BuildBase):
    # ---- type definitions
    def typedef_kw(self, meta: Any, kids: list[Any]) -> A.TypeDef:
        return A.TypeDef(str(kids[1]), kids[3], (), _doc(kids), self.mspan(meta))

    def typedef_poly(self, meta: Any, kids: list[Any]) -> A.TypeDef:
        # DEF FUNCTOR LPAR var_list? RPAR (DEFINE | EQEQ) type_body STRING?
        params: list[A.Var] = kids[3] if isinstance(kids[3], list) else []
        body = next(k for k in kids[4:] if isinstance(k, (A.Range, A.Alternatives)))
        return A.TypeDef(str(kids[1]), body, tuple(v.name for v in params), _doc(kids),
                         self.mspan(meta))

    def type_str(self, meta: Any, kids: list[Any]) -> A.TypeConst:
        return A.TypeConst(unquote(str(kids[0])), self.mspan(meta))

    def type_num(self, meta: Any, kids: list[Any]) -> A.TypeConst:
        k = kids[0]
        value: int | float = k if isinstance(k, int) else float(k)
        return A.TypeConst(value, self.mspan(meta))

    def type_var(self, meta: Any, kids: list[Any]) -> A.TypeVar:
        return A.TypeVar(str(kids[0]), self.mspan(meta))

    def type_app(self, meta: Any, kids: list[Any]) -> A.TypeExpr:
        # FUNCTOR LPAR arg_types RPAR (ARROW type)?
        name = str(kids[0])
        params: list[A.ArgType] = kids[2] if isinstance(kids[2], list) else []
        result = kids[-1] if len(kids) >= 5 and isinstance(kids[-2], Token) \
            and kids[-2].type == "ARROW" else None
        span = self.mspan(meta)
        if name in CODE_TYPES:
            if (result is not None) != (name == "fun"):
                raise self.fail(d.BAD_TYPE, span, "a `fun(...)` type needs its result type "
                                "(`fun(T1) -> T2`); only `fun` types have one")
            return A.CodeType(A.CodeKind(name), tuple(params), result, span)
        if result is not None:
            raise self.fail(d.BAD_TYPE, span, f"`{name}(...) -> T` is not a type; a function "
                            "type is written `fun(T1) -> T2`")
        for p in params:
            if p.name is not None or p.default is not None:
                raise self.fail(d.BAD_TYPE, p.span, "argument names and defaults belong in "
                                "declarations, not inside a type")
        if any(p.explicit_mode for p in params):
            return A.TypeApp(name, tuple(p.type for p in params),
                             tuple(p.mode if p.explicit_mode else "" for p in params), span)
        return A.TypeApp(name, tuple(p.type for p in params), (), span)

    def arg_type(self, meta: Any, kids: list[Any]) -> A.ArgType:
        # (VAR COLON)? mode? type (DEFAULT unary)?
        name = None
        rest = list(kids)
        if rest and isinstance(rest[0], Token) and rest[0].type == "VAR":
            name = str(rest[0])
            rest = rest[2:]
        default = None
        if len(rest) >= 2 and isinstance(rest[-2], Token) and rest[-2].type == "DEFAULT":
            default = self.term(rest[-1])
            rest = rest[:-2]
        mode = "!"
        explicit = False
        if len(rest) == 2:
            mode, explicit = str(rest[0]), True
        return A.ArgType(rest[-1], mode, explicit, name, default, self.mspan(meta))

    def declkw(self, meta: Any, kids: list[Any]) -> tuple[A.DeclKind, bool]:
        word = str(kids[0])
        return A.DeclKind(DECL_KIND[word]), word in ("mrel", "mfun")

    def decl(self, meta: Any, kids: list[Any]) -> list[A.Decl]:
        kind, memo = kids[0]
        doc = _doc(kids)
        out = []
        sigs = [k for k in kids[1:] if isinstance(k, tuple)]
        for i, (name, params, result, span) in enumerate(sigs):
            if result is not None and kind != "fun":
                raise self.fail(d.BAD_TYPE, span, "only a `fun` declaration has a result type (`-> T`)")
            if params is None and i > 0 and sigs[i - 1][1] is not None:
                prev = sigs[i - 1][0]
                raise self.fail(d.BAD_TYPE, span,
                                f"`{name}` has no argument types; if it is a second argument "
                                f"type of `{prev}`, put them all in brackets: `{prev}: (..., {name})`")
            if params is None and kind not in ("tel_atomic", "tel_start"):
                raise self.fail(d.BAD_TYPE, span,
                                f"`{name}` needs its argument types, e.g. `{name}(t1, t2)`")
            if kind == "fun" and result is None:
                raise self.fail(d.BAD_TYPE, span, f"function `{name}` needs a result type: `-> T`")
            if params and kind not in ("rel", "act", "fun"):
                for p in params:
                    if p.default is not None:
                        raise self.fail(d.BAD_TYPE, p.span, "only relations, functions and "
                                        "actions have `default` arguments")
            out.append(A.Decl(kind, name, params, result, memo,
                              doc if i == len(sigs) - 1 else None, span))
        return out
