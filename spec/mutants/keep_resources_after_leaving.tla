\* MUTANT keep_resources_after_leaving: breaks one rule of TaskArbiter.tla on purpose; MCTaskArbiter3 must violate NoHoldAndWait.
----------------------------- MODULE TaskArbiter -----------------------------
(***************************************************************************)
(* The multi-task resource arbiter of TeleoR (Clark & Robinson, the        *)
(* multi-tasking paper, section 3), with TeleoR 1.0's same-update re-entry *)
(* and a task set that grows and shrinks within the bound Tasks.           *)
(*                                                                         *)
(* Tasks share robotic resources.  A task enters its outermost task-atomic *)
(* call only with every resource that call may use; it waits while any of  *)
(* them clashes (Overlap) with a resource in use, or with one needed by a  *)
(* task that has waited longer.  The order in which tasks respond to one   *)
(* percept update:                                                         *)
(*   1. running tasks and idle tasks (in any order);                       *)
(*   2. waiting tasks, in wait order (longest waiting first);              *)
(*   3. tasks that left their atomic call in step 1 of this update (status *)
(*      "left"): each responds again, as an idle task, so that it may      *)
(*      enter another atomic call with the resources just freed, or wait.  *)
(* Waiting tasks may change their needs and keep their place.              *)
(*                                                                         *)
(* Tasks start (Start), end normally (End), are killed (Kill) or fail      *)
(* (Fail); a task that is not live has status "absent", holds nothing and  *)
(* has no place in the wait order.                                         *)
(*                                                                         *)
(* teleor/runtime/arbiter.py transcribes this module: the same variable    *)
(* names, and one method per action, named in the comment of each action.  *)
(***************************************************************************)
EXTENDS Naturals, Sequences, FiniteSets

CONSTANTS
    Tasks,      \* the bound on the task set: every task that may ever be live
    Resources,  \* the robotic resources (every value of a resource type)
    Needs,      \* Needs[t]: the resource sets task t's atomic calls may need
    Overlap,    \* pairs of resources that clash (overlapping_resources): at least
                \* every <<r, r>>; the identity relation when nothing overlaps
    Dynamic     \* the tasks that may start and stop during a run (the others are live
                \* from the start and stay); a model's bound on task churn

ASSUME \A t \in Tasks : Needs[t] \subseteq (SUBSET Resources) \ {{}}
ASSUME Overlap \subseteq Resources \X Resources
ASSUME \A r \in Resources : <<r, r>> \in Overlap
ASSUME \A a, b \in Resources : <<a, b>> \in Overlap => <<b, a>> \in Overlap
ASSUME Dynamic \subseteq Tasks

VARIABLES
    status,  \* status[t] \in {"absent", "idle", "waiting", "running", "left"}
    need,    \* need[t]: the resources t waits for (waiting) or entered with (running)
    holds,   \* holds[t]: the resources t holds; {} unless running
    order,   \* order[t]: t's place in the wait order (1 = waiting longest), 0 if not waiting
    time_,   \* the percept-update counter, kept modulo 2: only "has seen the latest"
             \* matters, and rounds never overlap
    seen_,   \* seen_[t] = time_ once t has responded to the latest update (0 if absent)
    jumped   \* history: TRUE once a task entered while an earlier waiter still waited
             \* (a queue jump, as the paper's Task4 makes); for the reachability check

vars == <<status, need, holds, order, time_, seen_, jumped>>

Status == {"absent", "idle", "waiting", "running", "left"}

-----------------------------------------------------------------------------
(* Helpers *)

Live == {t \in Tasks : status[t] # "absent"}
Waiting == {t \in Tasks : status[t] = "waiting"}
Running == {t \in Tasks : status[t] = "running"}
InUse == UNION {holds[t] : t \in Tasks}
EarlierWaiters(t) == {e \in Tasks : 0 < order[e] /\ order[e] < order[t]}

\* Two resource sets clash when a resource of one overlaps a resource of the other.
Clash(A, B) == \E a \in A : \E b \in B : <<a, b>> \in Overlap

\* t joins the wait order last; t leaves it and those behind it move up.
Join(t) == order' = [order EXCEPT ![t] = Cardinality(Waiting) + 1]
Leave(t) == order' = [u \in Tasks |-> IF u = t THEN 0
                                      ELSE IF order[u] > order[t] THEN order[u] - 1
                                      ELSE order[u]]
Responded(t) == seen_[t] = time_

\* A waiting task may enter with S: nothing of S clashes with a resource in use, nor
\* with one needed by a task that has waited longer.
CanAcquire(t, S) ==
    /\ ~Clash(S, InUse)
    /\ \A e \in EarlierWaiters(t) : ~Clash(need[e], S)

\* A task that is not waiting may enter with S only if nothing of S clashes with a
\* resource in use or needed by a waiting task (every waiting task has waited longer).
CanEnter(t, S) ==
    /\ ~Clash(S, InUse)
    /\ \A w \in Waiting : ~Clash(need[w], S)

\* Response order: the three steps of the header.  A waiting task responds only after
\* every running and idle task and every earlier waiter; a task that left its atomic
\* call in this update responds again only after every waiting task.
MayRespond(t) ==
    /\ status[t] # "absent"
    /\ ~Responded(t)
    /\ status[t] = "waiting" =>
           /\ \A r \in Tasks : status[r] \in {"running", "idle"} => Responded(r)
           /\ \A e \in EarlierWaiters(t) : Responded(e)
    /\ status[t] = "left" => \A w \in Waiting : Responded(w)

Respond(t) == seen_' = [seen_ EXCEPT ![t] = time_]

\* t is no longer live: it holds nothing, needs nothing, has no place in the wait order.
Remove(t) ==
    /\ t \in Dynamic
    /\ status[t] # "absent"
    /\ status' = [status EXCEPT ![t] = "absent"]
    /\ need' = [need EXCEPT ![t] = {}]
    /\ holds' = [holds EXCEPT ![t] = {}]
    /\ IF status[t] = "waiting" THEN Leave(t) ELSE UNCHANGED order
    /\ seen_' = [seen_ EXCEPT ![t] = 0]
    /\ UNCHANGED <<time_, jumped>>

-----------------------------------------------------------------------------
Init ==
    /\ status \in {f \in [Tasks -> {"absent", "idle"}] :
                      \A t \in Tasks \ Dynamic : f[t] = "idle"}
    /\ need = [t \in Tasks |-> {}]
    /\ holds = [t \in Tasks |-> {}]
    /\ order = [t \in Tasks |-> 0]
    /\ time_ = 0
    /\ seen_ = [t \in Tasks |-> 0]
    /\ jumped = FALSE

\* A new percept batch (Arbiter.percept_update): once every live task has responded
\* to the last one.
PerceptUpdate ==
    /\ \A t \in Live : Responded(t)
    /\ time_' = 1 - time_
    /\ UNCHANGED <<status, need, holds, order, seen_, jumped>>

\* A task starts, idle; it has seen the latest update, so it responds from the next one
\* (Arbiter.add_task).
Start(t) ==
    /\ t \in Dynamic
    /\ status[t] = "absent"
    /\ status' = [status EXCEPT ![t] = "idle"]
    /\ seen_' = [seen_ EXCEPT ![t] = time_]
    /\ UNCHANGED <<need, holds, order, time_, jumped>>

\* A task ends normally when it responds (its goal is achieved)
\* (Arbiter.remove_task(t, "End")).
End(t) ==
    /\ MayRespond(t)
    /\ Remove(t)

\* A task is killed, at any time (Arbiter.remove_task(t, "Kill")).
Kill(t) == Remove(t)

\* A task fails, at any time of an update: during its response, or after it
\* (Arbiter.remove_task(t, "Fail")).
Fail(t) == Remove(t)

\* A running task stays in its atomic call (Arbiter.run_stay).
RunStay(t) ==
    /\ status[t] = "running"
    /\ MayRespond(t)
    /\ Respond(t)
    /\ UNCHANGED <<status, need, holds, order, time_, jumped>>

\* A running task leaves its atomic call and releases its resources; it responds again
\* in step 3 of this update (Arbiter.run_leave).
RunLeave(t) ==
    /\ status[t] = "running"
    /\ MayRespond(t)
    /\ status' = [status EXCEPT ![t] = "left"]
    /\ need' = [need EXCEPT ![t] = {}]
    /\ holds' = holds
    /\ UNCHANGED <<order, time_, seen_, jumped>>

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

\* An idle task, or one that left its call in this update, needs no atomic call
\* (Arbiter.idle_stay).
IdleStay(t) ==
    /\ status[t] \in {"idle", "left"}
    /\ MayRespond(t)
    /\ status' = [status EXCEPT ![t] = "idle"]
    /\ Respond(t)
    /\ UNCHANGED <<need, holds, order, time_, jumped>>

\* An idle (or left) task wants to enter an atomic call with S and may: it runs at
\* once (Arbiter.idle_enter).
IdleEnter(t, S) ==
    /\ status[t] \in {"idle", "left"}
    /\ MayRespond(t)
    /\ S \in Needs[t]
    /\ CanEnter(t, S)
    /\ status' = [status EXCEPT ![t] = "running"]
    /\ need' = [need EXCEPT ![t] = S]
    /\ holds' = [holds EXCEPT ![t] = S]
    /\ Respond(t)
    /\ UNCHANGED <<order, time_, jumped>>

\* An idle (or left) task wants to enter with S and may not: it starts waiting, last
\* in the wait order (Arbiter.idle_wait).
IdleWait(t, S) ==
    /\ status[t] \in {"idle", "left"}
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
         [] status[t] = "waiting" ->
              \/ WaitKeep(t)
              \/ \E S \in Needs[t] : WaitChange(t, S)
              \/ \E S \in Needs[t] : Acquire(t, S)
              \/ StopWaiting(t)
         [] OTHER ->
              \/ IdleStay(t)
              \/ \E S \in Needs[t] : IdleEnter(t, S)
              \/ \E S \in Needs[t] : IdleWait(t, S)

\* Tasks coming and going.  End, Kill and Fail change the state in the same way, Remove
\* (they differ in when they may happen, and in what the trace calls them); End's steps
\* are among Kill's, so Start(t) \/ Remove(t) is Start(t) \/ End(t) \/ Kill(t) \/ Fail(t),
\* written so that a checker evaluates Remove once.
Lifecycle(t) == Start(t) \/ Remove(t)

Next == PerceptUpdate \/ \E t \in Tasks : TaskStep(t) \/ Lifecycle(t)

Spec == Init /\ [][Next]_vars

-----------------------------------------------------------------------------
(* Liveness.  The fairness the paper relies on: percept updates keep coming, every  *)
(* live task responds to each of them, and a running task eventually leaves its    *)
(* atomic call (its goal is achieved, or it gives up).  Starvation freedom is about *)
(* a task that keeps waiting for the same resources, so the live model's waiting    *)
(* tasks do not change their needs; everybody else still comes and goes as they     *)
(* like, and tasks may start, end, be killed or fail (with no fairness: they need   *)
(* not).                                                                           *)

StableStep(t) ==
    /\ MayRespond(t)
    /\ CASE status[t] = "running" ->
              \/ RunStay(t)
              \/ RunLeave(t)
         [] status[t] = "waiting" ->
              \/ WaitKeep(t)
              \/ Acquire(t, need[t])
         [] OTHER ->
              \/ IdleStay(t)
              \/ \E S \in Needs[t] : IdleEnter(t, S)
              \/ \E S \in Needs[t] : IdleWait(t, S)

StableNext == PerceptUpdate \/ \E t \in Tasks : StableStep(t) \/ Lifecycle(t)

Fairness ==
    /\ WF_vars(PerceptUpdate)
    /\ \A t \in Tasks : WF_vars(StableStep(t))
    /\ \A t \in Tasks : SF_vars(RunLeave(t))

LiveSpec == Init /\ [][StableNext]_vars /\ Fairness

-----------------------------------------------------------------------------
(* Properties.  They are stated with helpers of their own (Touch, Free), not with the  *)
(* actions' (Clash, CanAcquire, ...), so that a bug in an action's helper cannot change *)
(* what the property means.                                                           *)

Touch(A, B) == \E a \in A : \E b \in B : <<a, b>> \in Overlap

\* t's needs clash with no resource in use and with no need of a task that has waited
\* longer than t (every waiting task, if t is not waiting).
Free(t) ==
    /\ \A u \in Tasks : ~Touch(need[t], holds[u])
    /\ \A e \in Tasks : (/\ status[e] = "waiting" /\ e # t
                       /\ (status[t] = "waiting" => order[e] < order[t]))
                          => ~Touch(need[e], need[t])

TypeOK ==
    /\ status \in [Tasks -> Status]
    /\ need \in [Tasks -> SUBSET Resources]
    /\ holds \in [Tasks -> SUBSET Resources]
    /\ order \in [Tasks -> 0..Cardinality(Tasks)]
    /\ time_ \in {0, 1}
    /\ seen_ \in [Tasks -> {0, 1}]
    /\ jumped \in BOOLEAN

\* No two tasks hold resources that overlap.
MutualExclusion ==
    \A t1, t2 \in Tasks : t1 # t2 =>
        \A a \in holds[t1] : \A b \in holds[t2] : <<a, b>> \notin Overlap

\* A task holds resources only while running, and then exactly those it entered with;
\* a task that is not waiting or running needs nothing.
NoHoldAndWait ==
    \A t \in Tasks :
        /\ status[t] # "running" => holds[t] = {}
        /\ status[t] = "running" => holds[t] = need[t] /\ need[t] # {}
        /\ status[t] \in {"idle", "left", "absent"} => need[t] = {}

\* The wait order numbers exactly the waiting tasks 1, 2, ..., each once; a task that
\* left its call in this update has yet to respond again; an absent task has seen_ 0.
WaitOrderOK ==
    /\ \A t \in Tasks : (order[t] = 0) <=> (status[t] # "waiting")
    /\ {order[t] : t \in Waiting} = 1..Cardinality(Waiting)
    /\ \A t \in Tasks : status[t] = "left" => ~Responded(t)
    /\ \A t \in Tasks : status[t] = "absent" => seen_[t] = 0

\* Deadlock freedom, as a state property the checker can fail: whenever a task waits,
\* some task can make progress: one runs (and will leave its call), or one waiter may
\* Acquire what it waits for when its turn comes (by the actions' own rule, CanAcquire).  (Only running tasks hold resources,
\* and a waiter defers only to longer waiters, so the wait-for relation has no cycle.)
DeadlockFree ==
    Waiting # {} =>
        \/ \E t \in Tasks : status[t] = "running"
        \/ \E t \in Waiting : CanAcquire(t, need[t])

SafetyInvariant ==
    TypeOK /\ MutualExclusion /\ NoHoldAndWait /\ WaitOrderOK /\ DeadlockFree

\* Response order, as an action property: the three steps of the header.  (A response
\* of t: seen_[t] becomes time_ within an update, and t is still live.)
ResponseOrder ==
    [][\A t \in Tasks :
          (~Responded(t) /\ seen_'[t] = time_ /\ time_' = time_ /\ status'[t] # "absent") =>
              /\ status[t] = "waiting" =>
                     /\ \A r \in Tasks : status[r] \in {"running", "idle"} => Responded(r)
                     /\ \A e \in EarlierWaiters(t) : Responded(e)
              /\ status[t] = "left" => \A w \in Waiting : Responded(w)]_vars

\* A waiting task that changes its needs keeps its place: two tasks that wait before
\* and after a step stay in the same order.
WaitOrderKept ==
    [][\A t1, t2 \in Tasks :
          (/\ t1 # t2
           /\ status[t1] = "waiting" /\ status[t2] = "waiting"
           /\ status'[t1] = "waiting" /\ status'[t2] = "waiting") =>
              (order[t1] < order[t2] <=> order'[t1] < order'[t2])]_vars

\* Nobody enters with a resource that clashes with one a longer waiter needs.
FairEntry ==
    [][\A t \in Tasks :
          (status[t] # "running" /\ status'[t] = "running") =>
              \A e \in Tasks :
                  (/\ status[e] = "waiting" /\ e # t
                   /\ (status[t] = "waiting" => e \in EarlierWaiters(t))) =>
                      ~Touch(need[e], need'[t])]_vars

\* A task that is waiting after its response could not have had what it waits for:
\* its needs clash with a resource in use or with a longer waiter's needs.  (A free
\* and unclaimed waiter does not stay waiting; nor does a task start to wait for
\* resources it could have entered with.)
NoNeedlessWait ==
    [][\A t \in Tasks :
          (~Responded(t) /\ seen_'[t] = time_ /\ time_' = time_ /\ status'[t] = "waiting")
              => ~Free(t)']_vars

\* A task that keeps waiting for the same resources eventually runs, unless it stops
\* being live.
StarvationFreedom ==
    \A t \in Tasks : (status[t] = "waiting") ~> (status[t] \in {"running", "absent"})

-----------------------------------------------------------------------------
(* Reachability: each of these must be VIOLATED, or the model is vacuous. *)

NobodyRuns == \A t \in Tasks : status[t] # "running"
NoContention == ~(\E t1, t2 \in Tasks : /\ status[t1] = "waiting"
                                        /\ status[t2] = "running"
                                        /\ Touch(need[t1], holds[t2]))
NoQueueJump == ~jumped
NoReentry == ~(\E t \in Tasks : status[t] = "left" /\ \E u \in Tasks : status[u] = "waiting"
                                                     /\ Responded(u))
NoRestart == ~(\E t \in Tasks : status[t] = "absent")
=============================================================================
