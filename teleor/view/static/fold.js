// Trace events (docs/trace.md) folded into what the view shows: the same fold as
// teleor/view/fold.py, line for line (tests/view/test_browser.py holds the two to the
// same results).  state() and timeline() give what Fold.state() and Fold.timeline() give;
// dump() and Fold.load() what Fold.dump() and Fold.load() do.

export const MAX_NOTES = 50;
export const MAX_PERCEPT_MARKS = 20000;

const isNum = (x) => typeof x === "number";
const isStr = (x) => typeof x === "string";
const isObj = (x) => x !== null && typeof x === "object" && !Array.isArray(x);
const isStrs = (x) => Array.isArray(x) && x.every(isStr);
const strs = (x) => (Array.isArray(x) ? x.filter(isStr) : []);
const obj = (x) => (isObj(x) ? x : {});
const list = (x) => (Array.isArray(x) ? x : []);
const int = (x, d = 0) => (Number.isInteger(x) ? x : d);
const num = (x) => (isNum(x) ? x : 0);
const text = (x) => (isStr(x) ? x : JSON.stringify(x));
const has = (o, k) => Object.prototype.hasOwnProperty.call(o, k);

function sortedKeys(o) {
  const out = {};
  for (const k of Object.keys(o).sort()) out[k] = o[k];
  return out;
}

export function problem(ev) {
  if (!isObj(ev) || !isStr(ev.event)) return 'each line is a trace event: {"event": ..., "time": ...}';
  const kind = ev.event;
  if (!isNum(ev.time)) return `a \`${kind}\` event without a numeric time`;
  const bad = `this \`${kind}\` event's fields are not as docs/trace.md gives them`;
  const optStrs = (k) => !has(ev, k) || isStrs(ev[k]);
  if (kind === "round") {
    const stack = has(ev, "stack") ? ev.stack : [];
    const ok = isStr(ev.task) && Array.isArray(stack) &&
      stack.every((s) => isObj(s) && isStr(s.call) && int(s.rule, -1) >= 0 &&
                         (!has(s, "bindings") || isObj(s.bindings))) &&
      optStrs("actions") && optStrs("controls") && optStrs("remember") && optStrs("forget") &&
      (ev.task_name === undefined || ev.task_name === null || isStr(ev.task_name)) &&
      (!has(ev, "globals") || isObj(ev.globals)) &&
      (ev.error === undefined || ev.error === null || isObj(ev.error) || isStr(ev.error));
    return ok ? null : bad + " (task, stack, actions, controls, error)";
  }
  if (kind === "arbiter") {
    if (!isObj(ev.tasks)) return "an arbiter event without `tasks` (docs/trace.md)";
    for (const [name, st] of Object.entries(ev.tasks)) {
      if (!(isObj(st) && (!has(st, "status") || isStr(st.status)) &&
            (!has(st, "holds") || isStrs(st.holds)) && (!has(st, "need") || isStrs(st.need)) &&
            (!has(st, "order") || Number.isInteger(st.order))))
        return `arbiter state of ${name} is not an object of status, holds, need, order`;
    }
    const seq = has(ev, "sequence") ? ev.sequence : [];
    if (!(Array.isArray(seq) && seq.every((s) => Array.isArray(s) && s.length === 3 && isStr(s[0])) &&
          (!has(ev, "failed") || isObj(ev.failed)))) return bad + " (sequence, failed)";
    return null;
  }
  if (kind === "percepts") {
    const ok = optStrs("facts") && (!has(ev, "rejected") || Array.isArray(ev.rejected));
    return ok ? null : bad + " (facts, rejected)";
  }
  if (kind === "store") {
    const ok = [ev.percepts, ev.beliefs].every((p) => isObj(p) &&
        (!has(p, "add") || isStrs(p.add)) && (!has(p, "remove") || isStrs(p.remove))) &&
      (!has(ev, "globals") || isObj(ev.globals));
    return ok ? null : bad + " (percepts, beliefs, globals)";
  }
  if (kind === "task") {
    const ok = isStr(ev.task) && (ev.what === "start" || ev.what === "kill");
    return ok ? null : bad + " (task, what)";
  }
  if (kind === "hook" || kind === "beliefs") {
    return optStrs("remember") && optStrs("forget") ? null : bad + " (remember, forget)";
  }
  return null;
}

function newTask() {
  return {call: null, status: "idle", arbiter: null, order: 0, holds: [], need: [], stack: [],
          actions: [], durative: [], error: null, reason: null, goal: false, cause: null,
          round: null};
}

function taskJson(t) {
  return {call: t.call, status: t.status, arbiter: t.arbiter, order: t.order,
          holds: [...t.holds], need: [...t.need], stack: t.stack.map((f) => ({...f, bindings: {...f.bindings}})),
          actions: [...t.actions], durative: [...t.durative],
          error: t.error === null ? null : {...t.error}, reason: t.reason, goal: t.goal,
          cause: t.cause, round: t.round};
}

const newChanged = (update = null, time = null) => ({update, time, add: [], remove: [], globals: []});

// [t0, t1 | null, value, label], merged as teleor plot merges them
function add(lane, t0, t1, value, label = "") {
  if (t1 !== null && t1 <= t0) return;
  if (lane.length) {
    const last = lane[lane.length - 1];
    if (last[2] === value && last[3] === label && (last[1] === null || last[1] >= t0)) {
      if (last[1] !== null && (t1 === null || t1 > last[1])) last[1] = t1;
      return;
    }
  }
  lane.push([t0, t1, value, label]);
}

function control(running, c, actions) {
  const drop = (a) => { const i = running.indexOf(a); if (i >= 0) running.splice(i, 1); };
  if (c.startsWith("start(") && c.endsWith(")")) {
    const a = c.slice(6, -1);
    if (!running.includes(a)) running.push(a);
  } else if (c.startsWith("stop(") && c.endsWith(")")) {
    drop(c.slice(5, -1));
  } else if (c.startsWith("modify(") && c.endsWith(")")) {
    for (const a of actions) {
      if (c.endsWith(`, ${a})`) && c.length > a.length + 10) {
        drop(c.slice(7, c.length - a.length - 3));
        if (!running.includes(a)) running.push(a);
        return;
      }
    }
  }
}

export class Fold {
  constructor() {
    this.count = 0; this.time = null; this.update = 0; this.multi = false;
    this.order = []; this.tasks = {}; this.holder = {}; this.waiters = {};
    this.percepts = new Set(); this.beliefs = new Set(); this.globals = {};
    this.changed = newChanged(); this.exact = false; this.notes = []; this.summary = null;
    this._start = null; this._end = null; this._calls = {}; this._lanes = {}; this._res = {};
    this._rules = {}; this._marks = []; this._perceptMarks = 0; this._updates = 0;
    this._sig = {}; this._acting = {}; this._failedSeen = new Set(); this._killed = new Set();
    this._single = {}; this._open = null; this._running = {};
  }

  apply(ev) {
    if (problem(ev) !== null) return;
    this.count += 1;
    const kind = ev.event, t = num(ev.time);
    if (kind !== "summary") this.time = t;
    this._start = this._start === null ? t : Math.min(this._start, t);
    this._end = this._end === null ? t : Math.max(this._end, t);
    if (Number.isInteger(ev.update)) this.update = Math.max(ev.update, this.update);
    const h = HANDLERS[kind];
    if (h) h.call(this, ev, t);
  }

  _task(name, call = null) {
    let st = this.tasks[name];
    if (st === undefined) {
      st = this.tasks[name] = newTask();
      this.order.push(name);
      if (!has(this._lanes, name)) this._lanes[name] = [];
      this._rules[name] = [];
    }
    if (call && st.call === null) {
      st.call = call;
      if (!has(this._calls, name)) this._calls[name] = call;
    }
    return st;
  }

  _note(t, s) { this.notes.push([t, s]); if (this.notes.length > MAX_NOTES) this.notes.splice(0, this.notes.length - MAX_NOTES); }

  _mark(t, kind, s, task = null) {
    this._marks.push([t, kind, s, task]);
    if (kind === "percepts") {
      this._perceptMarks += 1;
      if (this._perceptMarks > 2 * MAX_PERCEPT_MARKS) {
        const times = this._marks.filter((m) => m[1] === "percepts").map((m) => m[0]);
        const first = times[times.length - MAX_PERCEPT_MARKS];
        this._marks = this._marks.filter((m) => m[1] !== "percepts" || m[0] >= first);
        this._perceptMarks = this._marks.filter((m) => m[1] === "percepts").length;
      }
    }
  }

  _round(ev, t) {
    const name = String(ev.task_name || ev.task);
    const st = this._task(name, String(ev.task));
    const old = st.stack, stack = [];
    list(ev.stack).forEach((raw, depth) => {
      const e = obj(raw);
      const bindings = {};
      for (const [k, v] of Object.entries(obj(e.bindings))) bindings[k] = text(v);
      const f = {call: String(e.call), rule: int(e.rule), bindings, new: Boolean(e.new),
                 text: isStr(e.text) ? e.text : null, line: Number.isInteger(e.line) ? e.line : null};
      if (f.text === null && depth < old.length && old[depth].rule === f.rule && old[depth].call === f.call) {
        f.text = old[depth].text; f.line = old[depth].line;
      }
      stack.push(f);
    });
    st.stack = stack;
    const actions = strs(ev.actions);
    st.actions = actions;
    st.cause = isStr(ev.cause) ? ev.cause : null;
    st.round = t;
    if (!has(this._running, name)) this._running[name] = [];
    const running = this._running[name];
    for (const c of strs(ev.controls)) control(running, c, actions);
    const err = ev.error;
    if (err) {
      running.length = 0;
      const code = isObj(err) ? text(has(err, "code") ? err.code : "error") : text(err);
      const message = isObj(err) ? text(has(err, "message") ? err.message : "") : "";
      st.error = {code, message};
      st.reason = message ? `${code}: ${message}` : code;
      st.status = "failed";
    }
    st.durative = actions.filter((a) => running.includes(a));
    st.goal = Boolean(!err && stack.length && stack[0].rule === 1);
    this._approxBeliefs(ev);
    if (!this.exact) Object.assign(this.globals, obj(ev.globals));
    const sig = JSON.stringify(stack.map((f) => [f.call, f.rule, sortedKeys(f.bindings)]));
    if (stack.length && this._sig[name] !== sig) this._rules[name].push(t);
    if (stack.length) this._sig[name] = sig;
    this._acting[name] = actions.length > 0;
    if (err) {
      this._mark(t, "failure", `${name}: ${st.error ? st.error.code : ""}`, name);
      this._failedSeen.add(name);
      this._singleStatus(name, t, "failed");
    } else if (!this.multi) {
      this._singleStatus(name, t, actions.length ? "running" : "idle");
      if (st.status !== "killed") st.status = actions.length ? "running" : "idle";
    }
  }

  _singleStatus(name, t, status) {
    if (this.multi) return;
    const prev = this._single[name];
    if (prev !== undefined) {
      const [t0, s0] = prev;
      add(this._lanes[name], t0, s0 === "failed" || s0 === "killed" ? null : t, s0);
    }
    this._single[name] = [t, status];
  }

  _arbiter(ev, t) {
    if (!this.multi) {
      this.multi = true;
      for (const lane of Object.values(this._lanes)) lane.length = 0;
      this._single = {};
    }
    const tasks = {};
    for (const [n, st] of Object.entries(obj(ev.tasks))) tasks[n] = obj(st);
    for (const [name, st] of Object.entries(tasks)) {
      const task = this._task(name);
      const status = text(has(st, "status") ? st.status : "idle");
      task.arbiter = status;
      task.order = int(st.order);
      task.holds = strs(st.holds);
      task.need = strs(st.need);
      task.status = status === "idle" && this._acting[name] ? "running" : status;
    }
    for (const entry of list(ev.sequence).map(list)) {
      const who = String(entry[0]), act = entry[1];
      if ((act === "Kill" || act === "Remove") && !has(tasks, who)) this._kill(who, t);
      else if (act === "Start" || act === "Add") {
        const task = this._task(who);
        this._killed.delete(who);
        if (task.status === "killed") task.status = "idle";
      }
    }
    const failed = obj(ev.failed);
    for (const [name, why] of Object.entries(failed)) {
      const task = this._task(name);
      task.status = "failed"; task.reason = text(why);
      task.holds = []; task.need = []; task.durative = [];
      if (!this._failedSeen.has(name)) {
        this._failedSeen.add(name);
        this._mark(t, "failure", `${name}: ${text(why)}`, name);
      }
    }
    for (const r of Object.keys(this.holder)) { this.holder[r] = null; this.waiters[r] = []; }
    for (const [name, st] of Object.entries(tasks)) {
      for (const r of strs(st.holds)) { this.holder[r] = name; if (!has(this.waiters, r)) this.waiters[r] = []; }
      for (const r of strs(st.need)) {
        if (!has(this.holder, r)) this.holder[r] = null;
        if (!has(this.waiters, r)) this.waiters[r] = [];
      }
    }
    const waiting = Object.entries(tasks).filter(([, st]) => st.status === "waiting")
      .map(([name, st]) => [int(st.order), name])
      .sort((a, b) => (a[0] - b[0]) || (a[1] < b[1] ? -1 : a[1] > b[1] ? 1 : 0));
    for (const [, name] of waiting) for (const r of strs(tasks[name].need)) this.waiters[r].push(name);
    if (this._open !== null) Fold._close(this._open, t, this._lanes, this._res);
    this._open = {time: t, tasks, failed: Object.keys(failed), acting: {...this._acting},
                  killed: [...this._killed].sort()};
    for (const st of Object.values(tasks)) for (const r of strs(st.need)) if (!has(this._res, r)) this._res[r] = [];
  }

  static _close(o, t1, lanes, res) {
    for (const [name, st] of Object.entries(o.tasks)) {
      let status = text(has(st, "status") ? st.status : "idle");
      if (status === "idle" && o.acting[name]) status = "running";
      const order = int(st.order);
      const label = status === "waiting" && order ? `#${order}` : "";
      if (!has(lanes, name)) lanes[name] = [];
      add(lanes[name], o.time, t1, status, label);
      for (const r of strs(st.holds)) { if (!has(res, r)) res[r] = []; add(res[r], o.time, t1, name); }
    }
    for (const name of o.failed) if (!has(o.tasks, name)) { if (!has(lanes, name)) lanes[name] = []; add(lanes[name], o.time, t1, "failed"); }
    for (const name of o.killed) {
      if (!has(o.tasks, name) && !o.failed.includes(name)) { if (!has(lanes, name)) lanes[name] = []; add(lanes[name], o.time, t1, "killed"); }
    }
  }

  _kill(name, t) {
    const task = this._task(name);
    if (task.status === "failed" && this._failedSeen.has(name)) return;
    task.status = "killed"; task.holds = []; task.need = []; task.durative = [];
    delete this._running[name];
    if (!this._killed.has(name)) { this._killed.add(name); this._mark(t, "killed", `${name} killed`, name); }
  }

  _taskEvent(ev, t) {
    const name = String(ev.task);
    const task = this._task(name, isStr(ev.call) && ev.call ? ev.call : null);
    if (ev.what === "kill") { this._kill(name, t); this._singleStatus(name, t, "killed"); }
    else { this._killed.delete(name); task.status = "idle"; this._singleStatus(name, t, "idle"); }
  }

  _percepts(ev, t) {
    this._updates += 1;
    const rejected = ev.rejected;
    const n = Array.isArray(rejected) ? rejected.length : 0;
    this._mark(t, n ? "rejected" : "percepts", n ? `${n} rejected` : "");
    if (!this.exact) {
      const bad = new Set(Array.isArray(rejected) ? rejected.map((r) => obj(r).fact) : []);
      const facts = new Set(strs(ev.facts).filter((f) => !bad.has(f)));
      const added = [...facts].filter((f) => !this.percepts.has(f)).sort();
      const removed = [...this.percepts].filter((f) => !facts.has(f)).sort();
      this._changed(ev, added, removed, []);
      this.percepts = facts;
    }
  }

  _store(ev, t) {
    this.exact = true;
    const p = obj(ev.percepts), b = obj(ev.beliefs);
    for (const f of strs(p.remove)) this.percepts.delete(f);
    for (const f of strs(p.add)) this.percepts.add(f);
    for (const f of strs(b.remove)) this.beliefs.delete(f);
    for (const f of strs(b.add)) this.beliefs.add(f);
    const gl = obj(ev.globals);
    Object.assign(this.globals, gl);
    this._changed(ev, [...strs(p.add), ...strs(b.add)], [...strs(p.remove), ...strs(b.remove)], Object.keys(gl).sort());
  }

  _changed(ev, added, removed, globals) {
    let ch = this.changed;
    const upd = Number.isInteger(ev.update) ? ev.update : null;
    if (ch.update !== upd || upd === null) this.changed = ch = newChanged(upd, num(ev.time));
    for (const f of removed) {
      const i = ch.add.indexOf(f);
      if (i >= 0) ch.add.splice(i, 1); else ch.remove.push(f);
    }
    for (const f of added) {
      const i = ch.remove.indexOf(f);
      if (i >= 0) ch.remove.splice(i, 1); else ch.add.push(f);
    }
    ch.globals = [...new Set([...ch.globals, ...globals])].sort();
  }

  _approxBeliefs(ev) {
    if (this.exact) return;
    const gone = strs(ev.forget).filter((f) => this.beliefs.has(f));
    const came = strs(ev.remember).filter((f) => !this.beliefs.has(f));
    for (const f of gone) this.beliefs.delete(f);
    for (const f of came) this.beliefs.add(f);
    if (gone.length || came.length) this._changed(ev, came, gone, []);
  }

  _hook(ev) { this._approxBeliefs(ev); }

  _disturbance(ev, t) {
    const d = text(has(ev, "disturbance") ? ev.disturbance : "");
    this._mark(t, "disturbance", d);
    this._note(t, `disturbance ${d}` + (ev.result ? `: ${text(ev.result)}` : ""));
  }

  _safety(ev, t) {
    const what = `${text(ev.kind)}: ${text(has(ev, "detail") ? ev.detail : "")}`;
    this._mark(t, "safety", what);
    this._note(t, `SAFETY ${what}`);
  }

  _world(ev, t) {
    if (ev.note) { this._mark(t, "fault", text(ev.note)); this._note(t, `world: ${text(ev.note)}`); }
  }

  _noted(ev, t) {
    const what = ev.note || ev.message;
    if (what) this._note(t, `${text(ev.event)}: ${text(what)}`);
  }

  _summary(ev) {
    const s = {};
    for (const [k, v] of Object.entries(ev)) if (!k.startsWith("_")) s[k] = v;
    this.summary = s;
  }

  state() {
    const tasks = {};
    for (const n of this.order) tasks[n] = taskJson(this.tasks[n]);
    const resources = {};
    for (const r of Object.keys(this.holder).sort()) resources[r] = {holder: this.holder[r], waiters: [...this.waiters[r]]};
    return {time: this.time, update: this.update, multi: this.multi, order: [...this.order], tasks,
            resources, percepts: [...this.percepts].sort(), beliefs: [...this.beliefs].sort(),
            globals: sortedKeys(this.globals),
            changed: {...this.changed, add: [...this.changed.add], remove: [...this.changed.remove], globals: [...this.changed.globals]},
            exact: this.exact, notes: this.notes.map((n) => [...n]),
            summary: this.summary === null ? null : {...this.summary}};
  }

  timeline() {
    const start = this._start !== null ? this._start : 0, end = this._end !== null ? this._end : 0;
    const copy = (lanes) => { const o = {}; for (const [n, l] of Object.entries(lanes)) o[n] = l.map((s) => [...s]); return o; };
    const lanes = copy(this._lanes), res = copy(this._res);
    if (this.multi && this._open !== null) {
      const t0 = this._open.time;
      Fold._close(this._open, end > t0 ? end : t0 + Math.max(1e-3, (end - start) * 1e-3), lanes, res);
    } else if (!this.multi) {
      for (const [name, [t0, status]] of Object.entries(this._single)) add(lanes[name], t0, null, status);
    }
    const out = (lane) => {
      const segs = lane.map((s) => [s[0], s[1] === null ? end : s[1], s[2], s[3]]);
      if (segs.length && segs[segs.length - 1][2] === "failed" && segs[segs.length - 1][1] < end) segs[segs.length - 1][1] = end;
      return segs;
    };
    const resources = {};
    for (const r of Object.keys(res).sort()) resources[r] = out(res[r]);
    const lanesOut = {};
    for (const [n, l] of Object.entries(lanes)) lanesOut[n] = out(l);
    const rules = {};
    for (const [n, v] of Object.entries(this._rules)) rules[n] = [...v];
    return {start, end, multi: this.multi, tasks: [...this.order], calls: {...this._calls},
            resources, lanes: lanesOut, rules, marks: this._marks.map((m) => [...m]), updates: this._updates};
  }

  // a copy without the timeline's history (its lanes, ticks and marks start empty): what
  // a time slider's checkpoints keep, since the timeline is drawn whole
  light() {
    const d = this.dump();
    for (const k of ["lanes", "res", "rules"]) for (const n of Object.keys(d[k])) d[k][n] = [];
    d.marks = []; d.percept_marks = 0;
    return Fold.load(JSON.parse(JSON.stringify(d)));
  }

  dump() {
    const segs = (lanes) => { const o = {}; for (const [n, l] of Object.entries(lanes)) o[n] = l.map((s) => [...s]); return o; };
    const tasks = {};
    for (const [n, t] of Object.entries(this.tasks)) tasks[n] = taskJson(t);
    const single = {};
    for (const [n, v] of Object.entries(this._single)) single[n] = [...v];
    const running = {};
    for (const [n, v] of Object.entries(this._running)) running[n] = [...v];
    return {count: this.count, time: this.time, update: this.update, multi: this.multi,
            order: [...this.order], tasks, holder: {...this.holder},
            waiters: Object.fromEntries(Object.entries(this.waiters).map(([r, w]) => [r, [...w]])),
            percepts: [...this.percepts].sort(), beliefs: [...this.beliefs].sort(),
            globals: {...this.globals}, changed: JSON.parse(JSON.stringify(this.changed)), exact: this.exact,
            notes: this.notes.map((n) => [...n]), summary: this.summary,
            start: this._start, end: this._end, calls: {...this._calls}, lanes: segs(this._lanes),
            res: segs(this._res), rules: Object.fromEntries(Object.entries(this._rules).map(([n, v]) => [n, [...v]])),
            marks: this._marks.map((m) => [...m]), percept_marks: this._perceptMarks, updates: this._updates,
            sig: {...this._sig}, acting: {...this._acting}, failed_seen: [...this._failedSeen].sort(),
            killed: [...this._killed].sort(), single,
            open: this._open === null ? null : {time: this._open.time, tasks: this._open.tasks,
              failed: [...this._open.failed], acting: {...this._open.acting}, killed: [...this._open.killed]},
            running};
  }

  static load(d) {
    const f = new Fold();
    if (d === null || d === undefined) return f;
    f.count = d.count; f.time = d.time; f.update = d.update; f.multi = d.multi; f.order = [...d.order];
    for (const [n, t] of Object.entries(d.tasks)) f.tasks[n] = taskJson(t);
    f.holder = {...d.holder};
    f.waiters = Object.fromEntries(Object.entries(d.waiters).map(([r, w]) => [r, [...w]]));
    f.percepts = new Set(d.percepts); f.beliefs = new Set(d.beliefs); f.globals = {...d.globals};
    f.changed = JSON.parse(JSON.stringify(d.changed)); f.exact = d.exact;
    f.notes = d.notes.map((n) => [...n]); f.summary = d.summary;
    f._start = d.start; f._end = d.end; f._calls = {...d.calls};
    const segs = (x) => { const o = {}; for (const [n, l] of Object.entries(x)) o[n] = l.map((s) => [...s]); return o; };
    f._lanes = segs(d.lanes); f._res = segs(d.res);
    f._rules = Object.fromEntries(Object.entries(d.rules).map(([n, v]) => [n, [...v]]));
    f._marks = d.marks.map((m) => [...m]); f._perceptMarks = d.percept_marks; f._updates = d.updates;
    f._sig = {...d.sig}; f._acting = {...d.acting}; f._failedSeen = new Set(d.failed_seen);
    f._killed = new Set(d.killed);
    f._single = Object.fromEntries(Object.entries(d.single).map(([n, v]) => [n, [...v]]));
    f._open = d.open === null ? null : {time: d.open.time, tasks: d.open.tasks, failed: [...d.open.failed],
                                       acting: {...d.open.acting}, killed: [...d.open.killed]};
    f._running = Object.fromEntries(Object.entries(d.running).map(([n, v]) => [n, [...v]]));
    return f;
  }
}

const HANDLERS = {
  round: Fold.prototype._round, arbiter: Fold.prototype._arbiter, percepts: Fold.prototype._percepts,
  store: Fold.prototype._store, task: Fold.prototype._taskEvent, hook: Fold.prototype._hook,
  beliefs: Fold.prototype._hook, disturbance: Fold.prototype._disturbance, safety: Fold.prototype._safety,
  world: Fold.prototype._world, note: Fold.prototype._noted, warning: Fold.prototype._noted,
  diagnostic: Fold.prototype._noted, summary: Fold.prototype._summary,
};
