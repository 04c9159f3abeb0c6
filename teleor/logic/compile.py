"""The logic engine's compiler, by the names its users import (a facade).

The engine is split by job:

* :mod:`teleor.logic.context`: one inference's :class:`Context`, the goal protocol, the depth
  limits, :func:`first_answer` / :func:`holds`;
* :mod:`teleor.logic.templates`: slots, templates, scopes, head matching by closures;
* :mod:`teleor.logic.facttable`: the indexed tables of dynamic facts;
* :mod:`teleor.logic.goals`: the goal representation both back ends read;
* :mod:`teleor.logic.interp`: the closure interpreter (the reference semantics);
* :mod:`teleor.logic.codegen`: the code generator (an :class:`~teleor.logic.codegen.Emitter`);
* :mod:`teleor.logic.relations`: :class:`Pred`, :class:`Fun`;
* :mod:`teleor.logic.database`: :class:`Database`, which loads a program through them.
"""

from __future__ import annotations

from teleor.logic.codegen import CodegenError, Emitter, args_matcher
from teleor.logic.context import (MAX_DEPTH, RECURSION_LIMIT, Context, FactSource, Goal, Key,
                                  first_answer, holds, too_deep)
from teleor.logic.database import DYNAMIC_KINDS, Database
from teleor.logic.facttable import FactTable
from teleor.logic.goals import CONTROL_RELATIONS, META_CALLS
from teleor.logic.relations import Clause, Fun, FunRuleC, Pred
from teleor.logic.templates import (ArgsFn, HeadFn, Scope, SEval, SFun, Slot, build,
                                    closure_matcher, head_matcher, unify_head)

__all__ = ["ArgsFn", "CONTROL_RELATIONS", "Clause", "CodegenError", "Context", "DYNAMIC_KINDS",
           "Database", "Emitter", "FactSource", "FactTable", "Fun", "FunRuleC", "Goal", "HeadFn",
           "Key", "MAX_DEPTH", "META_CALLS", "Pred", "RECURSION_LIMIT", "SEval", "SFun", "Scope",
           "Slot", "args_matcher", "build", "closure_matcher", "first_answer", "head_matcher",
           "holds", "too_deep", "unify_head"]
