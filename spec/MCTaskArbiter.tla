---------------------------- MODULE MCTaskArbiter ----------------------------
(* Models of TaskArbiter for model checking: constants bound by operator          *)
(* overrides in the MCTaskArbiter*.cfg files.  Tasks and resources are model       *)
(* values.  No model uses SYMMETRY: TLC and tla-checker read that line differently, *)
(* and every model here is small enough to check whole.  The tasks in Dynamic may *)
(* be live or not at the start, and start, end, are killed and fail during a run.  *)
EXTENDS TaskArbiter, TLC

CONSTANTS t1, t2, t3, t4, r1, r2, r3, r4, arm1, arm2, table1, shared, table2

\* Task churn: every task, one task (t3), or none may start and stop during a run.
DynamicOne == {t3}
NoTask == {}

\* Nothing overlaps but a resource with itself (the default of overlapping_resources).
Identity(R) == {<<r, r>> : r \in R}

\* --- 3 tasks, 3 resources: overlapping needs, so every pair of tasks can contend
Tasks3 == {t1, t2, t3}
Resources3 == {r1, r2, r3}
Needs3 == [t \in Tasks3 |-> {{r1}, {r1, r2}, {r2, r3}}]
Overlap3 == Identity(Resources3)

\* --- 2 tasks, 2 resources, both may start and stop: small enough to export the whole
\* state graph and compare it with the Z3 relation of proofs/, edge by edge
\* (proofs/graph_agreement.py), and with the Python arbiter's in the mutation run
Tasks2 == {t1, t2}
Resources2 == {r1, r2}
Needs2 == [t \in Tasks2 |-> {{r1}, {r1, r2}, {r2}}]
Overlap2 == Identity(Resources2)

\* --- 3 tasks, 3 resources, each needed alone; r1 and r2 are distinct values that
\* overlap physically (overlapping_resources(r1, r2)), so {r1} and {r2} clash
NeedsOverlap == [t \in Tasks3 |-> {{r1}, {r2}, {r3}}]
OverlapOverlap == Identity(Resources3) \cup {<<r1, r2>>, <<r2, r1>>}

\* --- 4 tasks, 4 resources: each task needs a pair around a ring of resources, or
\* one resource of the opposite pair (the dining philosophers, with a change of mind)
Tasks4 == {t1, t2, t3, t4}
Resources4 == {r1, r2, r3, r4}
Needs4 == (t1 :> {{r1, r2}, {r3}}) @@ (t2 :> {{r2, r3}, {r4}})
          @@ (t3 :> {{r3, r4}, {r1}}) @@ (t4 :> {{r4, r1}, {r2}})
Overlap4 == Identity(Resources4)
\* for liveness, the ring alone (no change of mind), small enough for the checkers'
\* liveness search within make check's budget (with Needs4 it has 61,932 states and
\* takes TLC 8 minutes here)
Needs4Ring == (t1 :> {{r1, r2}}) @@ (t2 :> {{r2, r3}}) @@ (t3 :> {{r3, r4}}) @@ (t4 :> {{r4, r1}})

\* --- the paper's world: two arms, three tables, three tower tasks.  t1 and t3 build
\* on table1 (arm1's home), t2 on table2.  Each set is the resources of one
\* moveToLoc(Arm, Blk, BlkTab, Loc, LocTab) call of examples/towers_two_arm.tr.
TasksPaper == {t1, t2, t3}
ResourcesPaper == {arm1, arm2, table1, shared, table2}
Home1 == {{arm1, table1}, {arm1, shared, table1}, {arm2, table2, shared}}
Home2 == {{arm2, table2}, {arm2, shared, table2}, {arm1, table1, shared}}
NeedsPaper == [t \in TasksPaper |-> IF t = t2 THEN Home2 ELSE Home1]
OverlapPaper == Identity(ResourcesPaper)
=============================================================================
