---------------------------- MODULE MCTaskArbiter ----------------------------
(* Models of TaskArbiter for model checking: constants bound by operator          *)
(* overrides in the MCTaskArbiter*.cfg files.  Tasks and resources are model       *)
(* values.  No model uses SYMMETRY: TLC and tla-checker read that line differently, *)
(* and every model here is small enough to check whole.                            *)
EXTENDS TaskArbiter, TLC

CONSTANTS t1, t2, t3, t4, r1, r2, r3, r4, arm1, arm2, table1, shared, table2

\* --- 3 tasks, 3 resources: overlapping needs, so every pair of tasks can contend
Tasks3 == {t1, t2, t3}
Resources3 == {r1, r2, r3}
Needs3 == [t \in Tasks3 |-> {{r1}, {r1, r2}, {r2, r3}}]

\* --- 4 tasks, 4 resources: each task needs a pair around a ring of resources, or
\* one resource of the opposite pair (the dining philosophers, with a change of mind)
Tasks4 == {t1, t2, t3, t4}
Resources4 == {r1, r2, r3, r4}
Needs4 == (t1 :> {{r1, r2}, {r3}}) @@ (t2 :> {{r2, r3}, {r4}})
          @@ (t3 :> {{r3, r4}, {r1}}) @@ (t4 :> {{r4, r1}, {r2}})

\* --- the paper's world: two arms, three tables, three tower tasks.  t1 and t3 build
\* on table1 (arm1's home), t2 on table2.  Each set is the resources of one
\* moveToLoc(Arm, Blk, BlkTab, Loc, LocTab) call of examples/towers_two_arm.tr.
TasksPaper == {t1, t2, t3}
ResourcesPaper == {arm1, arm2, table1, shared, table2}
Home1 == {{arm1, table1}, {arm1, shared, table1}, {arm2, table2, shared}}
Home2 == {{arm2, table2}, {arm2, shared, table2}, {arm1, table1, shared}}
NeedsPaper == [t \in TasksPaper |-> IF t = t2 THEN Home2 ELSE Home1]
=============================================================================
