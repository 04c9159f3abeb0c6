\* MUTANT acquire_without_free_check: breaks one rule of TaskArbiter.tla on purpose; MCTaskArbiter3 must violate MutualExclusion.
----------------------------- MODULE TaskArbiter -----------------------------
(***************************************************************************)
(* The multi-task resource arbiter of TeleoR (Clark & Robinson, the        *)
(* multi-tasking paper, section 3).                                         *)
(*                                                                         *)
(* Tasks share robotic resources.  A task enters its outermost task-atomic *)
(* call only with every resource that call may use; it waits while any of  *)
(* them is in use, or is needed by a task that has waited longer.  After   *)
(* each percept update running tasks respond first, then waiting tasks in  *)
(* wait order.  Waiting tasks may change their needs and keep their place. *)
(*                                                                         *)
(* teleor/runtime/arbiter.py transcribes this module: the same variable    *)
(* names, and one method per action, named in the comment of each action.  *)
(***************************************************************************)
EXTENDS Naturals, Sequences, FiniteSets

CONSTANTS
    Tasks,      \* the tasks of the agent
    Resources,  \* the robotic resources (every value of a resource type)
    Needs       \* Needs[t]: the resource sets task t's atomic calls may need

ASSUME \A t \in Tasks : Needs[t] \subseteq (SUBSET Resources) \ {{}}

VARIABLES
    status,  \* status[t] \in {"idle", "waiting", "running"}
    need,    \* need[t]: the resources t waits for (waiting) or entered with (running)
    holds,   \* holds[t]: the resources t holds; {} unless running
    order,   \* order[t]: t's place in the wait order (1 = waiting longest), 0 if not waiting
    time_,   \* the percept-update counter, kept modulo 2: only "has seen the latest"
             \* matters, and rounds never overlap
    seen_,   \* seen_[t] = time_ once t has responded to the latest update
    jumped   \* history: TRUE once a task entered while an earlier waiter still waited
             \* (a queue jump, as the paper's Task4 makes); for the reachability check

vars == <<status, need, holds, order, time_, seen_, jumped>>

Status == {"idle", "waiting", "running"}

-----------------------------------------------------------------------------
(* Helpers *)

Waiting == {t \in Tasks : status[t] = "waiting"}
Running == {t \in Tasks : status[t] = "running"}
InUse == UNION {holds[t] : t \in Tasks}
EarlierWaiters(t) == {e \in Tasks : 0 < order[e] /\ order[e] < order[t]}

\* t joins the wait order last; t leaves it and those behind it move up.
Join(t) == order' = [order EXCEPT ![t] = Cardinality(Waiting) + 1]
Leave(t) == order' = [u \in Tasks |-> IF u = t THEN 0
                                      ELSE IF order[u] > order[t] THEN order[u] - 1
                                      ELSE order[u]]
Responded(t) == seen_[t] = time_

\* A waiting task may enter with S: every resource is free and none is needed by
\* a task that has waited longer.
CanAcquire(t, S) ==
    /\ \A e \in EarlierWaiters(t) : need[e] \cap S = {}

\* A task that is not waiting may enter with S only if no waiting task needs any of S
\* (every waiting task has waited longer).
CanEnter(t, S) ==
    /\ S \cap InUse = {}
    /\ \A w \in Waiting : need[w] \cap S = {}

\* Response order: no waiting task responds before every running task and every
\* earlier waiter has responded to the latest update.
MayRespond(t) ==
    /\ ~Responded(t)
    /\ status[t] = "waiting" =>
           /\ \A r \in Running : Responded(r)
           /\ \A e \in EarlierWaiters(t) : Responded(e)

Respond(t) == seen_' = [seen_ EXCEPT ![t] = time_]

-----------------------------------------------------------------------------
Init ==
    /\ status = [t \in Tasks |-> "idle"]
    /\ need = [t \in Tasks |-> {}]
    /\ holds = [t \in Tasks |-> {}]
    /\ order = [t \in Tasks |-> 0]
    /\ time_ = 0
    /\ seen_ = [t \in Tasks |-> 0]
    /\ jumped = FALSE

\* A new percept batch (Arbiter.percept_update): once every task has responded to
\* the last one.
PerceptUpdate ==
    /\ \A t \in Tasks : Responded(t)
    /\ time_' = 1 - time_
    /\ UNCHANGED <<status, need, holds, order, seen_, jumped>>

\* A running task stays in its atomic call (Arbiter.run_stay).
RunStay(t) ==
    /\ status[t] = "running"
    /\ MayRespond(t)
    /\ Respond(t)
    /\ UNCHANGED <<status, need, holds, order, time_, jumped>>

\* A running task leaves its atomic call, releasing its resources, and is idle
\* (Arbiter.run_leave).
RunLeave(t) ==
    /\ status[t] = "running"
    /\ MayRespond(t)
    /\ status' = [status EXCEPT ![t] = "idle"]
    /\ need' = [need EXCEPT ![t] = {}]
    /\ holds' = [holds EXCEPT ![t] = {}]
    /\ Respond(t)
    /\ UNCHANGED <<order, time_, jumped>>

\* A running task leaves its atomic call, releasing its resources, and starts waiting
\* to enter another with S: it is the most recent waiter (Arbiter.run_leave_and_wait).
RunLeaveAndWait(t, S) ==
    /\ status[t] = "running"
    /\ MayRespond(t)
    /\ S \in Needs[t]
    /\ status' = [status EXCEPT ![t] = "waiting"]
    /\ need' = [need EXCEPT ![t] = S]
    /\ holds' = [holds EXCEPT ![t] = {}]
    /\ Join(t)
    /\ Respond(t)
    /\ UNCHANGED <<time_, jumped>>

\* A waiting task still needs the same resources and cannot have them
\* (Arbiter.wait_keep).
WaitKeep(t) ==
    /\ status[t] = "waiting"
    /\ MayRespond(t)
    /\ ~CanAcquire(t, need[t])
    /\ Respond(t)
    /\ UNCHANGED <<status, need, holds, order, time_, jumped>>

\* A waiting task now needs S and cannot have it; it keeps its place in the wait
\* order (Arbiter.wait_change).
WaitChange(t, S) ==
    /\ status[t] = "waiting"
    /\ MayRespond(t)
    /\ S \in Needs[t]
    /\ S # need[t]
    /\ ~CanAcquire(t, S)
    /\ need' = [need EXCEPT ![t] = S]
    /\ Respond(t)
    /\ UNCHANGED <<status, holds, order, time_, jumped>>

\* A waiting task that needs S and may have it enters: it runs, holding S
\* (Arbiter.acquire).
Acquire(t, S) ==
    /\ status[t] = "waiting"
    /\ MayRespond(t)
    /\ S \in Needs[t]
    /\ CanAcquire(t, S)
    /\ status' = [status EXCEPT ![t] = "running"]
    /\ need' = [need EXCEPT ![t] = S]
    /\ holds' = [holds EXCEPT ![t] = S]
    /\ Leave(t)
    /\ jumped' = (jumped \/ \E e \in EarlierWaiters(t) : status[e] = "waiting")
    /\ Respond(t)
    /\ UNCHANGED <<time_>>

\* A waiting task no longer needs an atomic call (its goal holds, or its rules now
\* fire elsewhere) and is idle (Arbiter.stop_waiting).
StopWaiting(t) ==
    /\ status[t] = "waiting"
    /\ MayRespond(t)
    /\ status' = [status EXCEPT ![t] = "idle"]
    /\ need' = [need EXCEPT ![t] = {}]
    /\ Leave(t)
    /\ Respond(t)
    /\ UNCHANGED <<holds, time_, jumped>>

\* An idle task needs no atomic call (Arbiter.idle_stay).
IdleStay(t) ==
    /\ status[t] = "idle"
    /\ MayRespond(t)
    /\ Respond(t)
    /\ UNCHANGED <<status, need, holds, order, time_, jumped>>

\* An idle task wants to enter an atomic call with S and may: it runs at once
\* (Arbiter.idle_enter).
IdleEnter(t, S) ==
    /\ status[t] = "idle"
    /\ MayRespond(t)
    /\ S \in Needs[t]
    /\ CanEnter(t, S)
    /\ status' = [status EXCEPT ![t] = "running"]
    /\ need' = [need EXCEPT ![t] = S]
    /\ holds' = [holds EXCEPT ![t] = S]
    /\ Respond(t)
    /\ UNCHANGED <<order, time_, jumped>>

\* An idle task wants to enter with S and may not: it starts waiting, last in the
\* wait order (Arbiter.idle_wait).
IdleWait(t, S) ==
    /\ status[t] = "idle"
    /\ MayRespond(t)
    /\ S \in Needs[t]
    /\ ~CanEnter(t, S)
    /\ status' = [status EXCEPT ![t] = "waiting"]
    /\ need' = [need EXCEPT ![t] = S]
    /\ Join(t)
    /\ Respond(t)
    /\ UNCHANGED <<holds, time_, jumped>>

\* One task's response, grouped by its status so a checker tries only what can apply.
TaskStep(t) ==
    /\ MayRespond(t)
    /\ CASE status[t] = "running" ->
              \/ RunStay(t)
              \/ RunLeave(t)
              \/ \E S \in Needs[t] : RunLeaveAndWait(t, S)
         [] status[t] = "waiting" ->
              \/ WaitKeep(t)
              \/ \E S \in Needs[t] : WaitChange(t, S)
              \/ \E S \in Needs[t] : Acquire(t, S)
              \/ StopWaiting(t)
         [] OTHER ->
              \/ IdleStay(t)
              \/ \E S \in Needs[t] : IdleEnter(t, S)
              \/ \E S \in Needs[t] : IdleWait(t, S)

Next == PerceptUpdate \/ \E t \in Tasks : TaskStep(t)

Spec == Init /\ [][Next]_vars

-----------------------------------------------------------------------------
(* Liveness.  The fairness the paper relies on: percept updates keep coming, every  *)
(* task responds to each of them, and a running task eventually leaves its atomic   *)
(* call (its goal is achieved, or it gives up).  Starvation freedom is about a task *)
(* that keeps waiting for the same resources, so the live model's waiting tasks do  *)
(* not change their needs (everybody else still comes and goes as they like).       *)

StableStep(t) ==
    /\ MayRespond(t)
    /\ CASE status[t] = "running" ->
              \/ RunStay(t)
              \/ RunLeave(t)
              \/ \E S \in Needs[t] : RunLeaveAndWait(t, S)
         [] status[t] = "waiting" ->
              \/ WaitKeep(t)
              \/ Acquire(t, need[t])
         [] OTHER ->
              \/ IdleStay(t)
              \/ \E S \in Needs[t] : IdleEnter(t, S)
              \/ \E S \in Needs[t] : IdleWait(t, S)

StableNext == PerceptUpdate \/ \E t \in Tasks : StableStep(t)

Fairness ==
    /\ WF_vars(PerceptUpdate)
    /\ \A t \in Tasks : WF_vars(StableStep(t))
    /\ \A t \in Tasks : SF_vars(RunLeave(t) \/ \E S \in Needs[t] : RunLeaveAndWait(t, S))

LiveSpec == Init /\ [][StableNext]_vars /\ Fairness

-----------------------------------------------------------------------------
(* Properties *)

TypeOK ==
    /\ status \in [Tasks -> Status]
    /\ need \in [Tasks -> SUBSET Resources]
    /\ holds \in [Tasks -> SUBSET Resources]
    /\ order \in [Tasks -> 0..Cardinality(Tasks)]
    /\ time_ \in {0, 1}
    /\ seen_ \in [Tasks -> {0, 1}]
    /\ jumped \in BOOLEAN

\* No resource is held by two tasks.
MutualExclusion ==
    \A t1, t2 \in Tasks : t1 # t2 => holds[t1] \cap holds[t2] = {}

\* A task holds resources only while running, and then exactly those it entered with:
\* nobody waits while holding anything (so no cycle of waits can form: no deadlock).
NoHoldAndWait ==
    \A t \in Tasks :
        /\ status[t] # "running" => holds[t] = {}
        /\ status[t] = "running" => holds[t] = need[t] /\ need[t] # {}
        /\ status[t] = "idle" => need[t] = {}

\* The wait order numbers exactly the waiting tasks 1, 2, ..., each once.
WaitOrderOK ==
    /\ \A t \in Tasks : (order[t] = 0) <=> (status[t] # "waiting")
    /\ {order[t] : t \in Waiting} = 1..Cardinality(Waiting)

SafetyInvariant == TypeOK /\ MutualExclusion /\ NoHoldAndWait /\ WaitOrderOK

\* Response order, as an action property.
ResponseOrder ==
    [][\A t \in Tasks :
          (status[t] = "waiting" /\ ~Responded(t) /\ seen_'[t] = time_) =>
              /\ \A r \in Running : Responded(r)
              /\ \A e \in EarlierWaiters(t) : Responded(e)]_vars

\* A waiting task that changes its needs keeps its place: two tasks that wait before
\* and after a step stay in the same order.
WaitOrderKept ==
    [][\A t1, t2 \in Tasks :
          (/\ t1 # t2
           /\ status[t1] = "waiting" /\ status[t2] = "waiting"
           /\ status'[t1] = "waiting" /\ status'[t2] = "waiting") =>
              (order[t1] < order[t2] <=> order'[t1] < order'[t2])]_vars

\* Nobody enters with a resource that a task which has waited longer needs.
FairEntry ==
    [][\A t \in Tasks :
          (status[t] # "running" /\ status'[t] = "running") =>
              \A e \in Tasks :
                  (/\ status[e] = "waiting" /\ e # t
                   /\ (status[t] = "waiting" => e \in EarlierWaiters(t))) =>
                      need[e] \cap need'[t] = {}]_vars

\* A task that keeps waiting for the same resources eventually runs.
StarvationFreedom ==
    \A t \in Tasks : (status[t] = "waiting") ~> (status[t] = "running")

-----------------------------------------------------------------------------
(* Reachability: each of these must be VIOLATED, or the model is vacuous. *)

NobodyRuns == \A t \in Tasks : status[t] # "running"
NoContention == ~(\E t1, t2 \in Tasks : /\ status[t1] = "waiting"
                                        /\ status[t2] = "running"
                                        /\ need[t1] \cap holds[t2] # {})
NoQueueJump == ~jumped
=============================================================================
