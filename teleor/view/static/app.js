// The browser view of a teleor run (docs/view.md): a WebSocket brings the run's trace
// events (docs/trace.md); fold.js folds them into what every panel shows, exactly as
// teleor/view/fold.py does on the server; the time slider moves every panel to an
// earlier point, from checkpoints of the fold.

import { Fold } from "/static/fold.js";
import { TimelineView } from "/static/timeline.js";

const $ = (id) => document.getElementById(id);
const CHECKPOINT = 400;           // events between two checkpoints of the fold
const HISTORY = 200000;           // live: the most events kept for the slider

const view = {
  mode: null, info: {}, palette: null, control: false, problems: [],
  fold: new Fold(),               // every event so far
  base: null,                     // the fold the history starts from (a snapshot)
  history: [],                    // the events since `base`
  checkpoints: [],                // [index into history, light fold after it]
  follow: true,                   // the panels show the latest state
  at: null,                       // the slider's time when not following
  shown: null,                    // the state on show
  snapshots: 0, batches: 0, frames: 0, loaded: false, ended: false, connected: false,
  latencies: [],                  // ms from the server's publishing to the page's drawing
  received: [],                   // ms from the server's publishing to the page's having folded it
  arrived: [],                    // ms from the server's publishing to the page's receiving
  pending: [],                    // wall times of batches applied but not yet drawn
  replies: [], nextId: 1, paused: false, frameTime: null,
};
window.teleorView = view;         // for tests and the curious

const esc = (s) => String(s).replace(/[&<>"']/g, (c) => ({"&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;", "'": "&#39;"}[c]));
const fmt = (t) => (t === null || t === undefined ? "–" : `${t.toFixed(2)} s`);

let ws = null;
const timeline = new TimelineView($("timeline"), $("tip"), (t) => goTo(t));

// ------------------------------------------------------------------- the connection
function connect() {
  const url = `${location.protocol === "https:" ? "wss" : "ws"}://${location.host}/ws`;
  ws = new WebSocket(url);
  ws.binaryType = "arraybuffer";
  ws.onopen = () => { view.connected = true; conn(); };
  ws.onclose = () => { view.connected = false; conn(); if (!view.loaded || view.mode === "live") setTimeout(connect, 1500); };
  ws.onerror = () => {};
  ws.onmessage = (m) => {
    if (typeof m.data === "string") onText(JSON.parse(m.data));
    else onFrame(m.data);
  };
}

function send(obj) { if (ws && ws.readyState === WebSocket.OPEN) ws.send(JSON.stringify(obj)); }

function conn() {
  const c = $("conn");
  c.className = "conn " + (view.connected ? "up" : "down");
  c.title = view.connected ? "connected to teleor" : "not connected (trying again)";
}

function onText(msg) {
  switch (msg.kind) {
    case "hello": hello(msg); break;
    case "snapshot": snapshot(msg); break;
    case "events": events(msg); break;
    case "loaded": view.loaded = true; scheduleDraw(); break;
    case "ended": view.ended = true; scheduleDraw(); break;
    case "reply": reply(msg); break;
  }
}

function hello(msg) {
  view.mode = msg.mode; view.info = msg.info || {}; view.palette = msg.palette;
  view.control = msg.control; view.problems = msg.problems || []; view.ended = msg.ended;
  timeline.setPalette(msg.palette);
  const root = document.documentElement.style;
  root.setProperty("--idle", msg.palette.idle); root.setProperty("--failed", msg.palette.failed);
  root.setProperty("--killed", msg.palette.killed); root.setProperty("--alert", msg.palette.alert);
  $("title").textContent = view.info.title || "";
  $("title").title = view.info.title || "";
  document.title = `teleor view · ${view.info.title || ""}`;
  const mode = $("mode");
  mode.textContent = msg.mode === "live" ? `live${view.info.speed ? " · " + view.info.speed + "× real time" : ""}` : "recorded trace";
  mode.className = "badge " + (msg.mode === "live" ? "live" : "trace");
  $("live").textContent = msg.mode === "live" ? "● live" : "end";
  $("live").title = msg.mode === "live" ? "follow the run (End)" : "the end of the trace (End)";
  for (const id of ["start-form", "message-form"]) $(id).classList.toggle("hidden", !view.control);
  $("world-controls").classList.toggle("hidden", !(view.control && view.info.world));
  showProblems();
}

function snapshot(msg) {
  view.fold = Fold.load(msg.fold);
  view.base = view.fold.light();
  view.history = []; view.checkpoints = [];
  view.snapshots += 1;
  send({kind: "ack", seq: msg.seq});
  scheduleDraw();
}

function events(msg) {
  view.arrived.push((Date.now() / 1000 - msg.wall) * 1000);
  if (view.arrived.length > 5000) view.arrived.splice(0, view.arrived.length - 5000);
  const f = view.fold;
  for (const ev of msg.events) {
    try {
      f.apply(ev);
    } catch (err) {
      view.problems.push({line: null, column: null, message: `an event the page could not read: ${err}`, text: JSON.stringify(ev).slice(0, 200)});
      showProblems();
      continue;
    }
    view.history.push(ev);
    if (view.history.length % CHECKPOINT === 0) view.checkpoints.push([view.history.length, f.light()]);
  }
  if (view.mode === "live" && view.history.length > HISTORY) trimHistory();
  view.batches += 1;
  view.pending.push(msg.wall);
  view.received.push((Date.now() / 1000 - msg.wall) * 1000);
  if (view.received.length > 5000) view.received.splice(0, view.received.length - 5000);
  send({kind: "ack", seq: msg.seq});
  scheduleDraw();
}

function trimHistory() {
  // keep the newer half: the base moves to the checkpoint where it starts
  const cut = view.checkpoints.find(([i]) => i >= view.history.length / 2);
  if (!cut) return;
  const [i, fold] = cut;
  view.base = fold; view.history = view.history.slice(i);
  view.checkpoints = view.checkpoints.filter(([j]) => j > i).map(([j, c]) => [j - i, c]);
}

function onFrame(buf) {
  const dv = new DataView(buf);
  const n = dv.getUint32(0);
  const head = JSON.parse(new TextDecoder().decode(new Uint8Array(buf, 4, n)));
  const png = new Blob([new Uint8Array(buf, 4 + n)], {type: "image/png"});
  const img = $("world"), old = img.src;
  img.src = URL.createObjectURL(png);
  if (old && old.startsWith("blob:")) URL.revokeObjectURL(old);
  $("world-box").classList.remove("hidden");
  view.frameTime = head.time; view.frames += 1;
  $("world-time").textContent = `t = ${head.time.toFixed(1)} s`;
  send({kind: "ack", frame: head.seq});
}

// ------------------------------------------------------------------- time
function bounds() {
  const tl = view.fold.timeline();
  return [tl.start, tl.end];
}

// the state at time t: after the events up to the last one at or before t (a percept
// batch's time is written as given, the others to the microsecond, so times may step back
// by less than a microsecond)
function stateAt(t) {
  const h = view.history;
  let fold = view.base, from = 0;
  for (const [i, c] of view.checkpoints) {
    if (h[i - 1] && h[i - 1].time <= t) { fold = c; from = i; } else break;
  }
  let last = from - 1;
  for (let i = from; i < h.length && h[i].time <= t + 1e-5; i++) if (h[i].time <= t) last = i;
  fold = fold === null ? new Fold() : fold.light();
  for (let i = from; i <= last; i++) fold.apply(h[i]);
  return fold.state();
}

function goTo(t) {
  const [lo, hi] = bounds();
  if (t >= hi && view.mode === "live") { setFollow(true); return; }
  view.follow = false; view.at = Math.max(lo, Math.min(hi, t));
  $("live").classList.remove("on");
  scheduleDraw();
}

function setFollow(on) {
  view.follow = on;
  $("live").classList.toggle("on", on);
  if (on) view.at = null;
  scheduleDraw();
}

// the times of the events of one kind, for jumping
function eventTimes(kind) {
  const tl = view.fold.timeline(), out = [];
  const marks = (k) => tl.marks.filter((m) => m[1] === k).map((m) => m[0]);
  if (kind === "rule" || kind === "any") for (const ts of Object.values(tl.rules)) out.push(...ts);
  if (kind === "wait" || kind === "any") for (const lane of Object.values(tl.lanes)) for (const s of lane) if (s[2] === "waiting") out.push(s[0]);
  for (const k of ["failure", "killed", "disturbance", "safety", "fault"]) if (kind === k || kind === "any") out.push(...marks(k));
  if (kind === "update") out.push(...marks("percepts"), ...marks("rejected"));
  return [...new Set(out)].sort((a, b) => a - b);
}

function jump(dir) {
  const times = eventTimes($("jump-kind").value);
  const now = view.follow ? bounds()[1] : view.at;
  const t = dir > 0 ? times.find((x) => x > now + 1e-9) : [...times].reverse().find((x) => x < now - 1e-9);
  if (t !== undefined) goTo(t);
}

// ------------------------------------------------------------------- drawing
// set an element's HTML only when it changes (a panel that did not change costs nothing)
function setHTML(el, html) {
  if (el._html !== html) { el._html = html; el.innerHTML = html; }
}

let drawing = false, timelineAt = 0;
function scheduleDraw() {
  if (drawing) return;
  drawing = true;
  requestAnimationFrame(() => { drawing = false; draw(); });
}

function colourOf(name, st) {
  const i = st.order.indexOf(name);
  return view.palette.tasks[(i < 0 ? 0 : i) % view.palette.tasks.length];
}

function paleOf(hex) {
  const n = parseInt(hex.slice(1), 16);
  return `rgba(${(n >> 16) & 255}, ${(n >> 8) & 255}, ${n & 255}, .22)`;
}

function draw() {
  if (!view.palette) return;
  const t0 = performance.now();
  drawAll();
  view.drawMs = (view.drawMs || []);
  view.drawMs.push(performance.now() - t0);
  if (view.drawMs.length > 200) view.drawMs.shift();
}

function drawAll() {
  const st = view.follow ? view.fold.state() : stateAt(view.at);
  view.shown = st;
  const t = view.follow ? st.time : view.at;
  $("clock").textContent = `t = ${t === null ? "–" : t.toFixed(2) + " s"}`;
  $("update").textContent = st.update ? `update ${st.update}` : "";
  // the timeline grows at most 5 times a second while following a run
  const nowMs = performance.now();
  if (!view.follow || view.mode !== "live" || nowMs - timelineAt > 200 || view.ended) {
    timelineAt = nowMs;
    const tl = view.fold.timeline();
    const slider = $("slider");
    slider.min = tl.start; slider.max = tl.end; slider.value = view.follow ? tl.end : view.at;
    $("slider-time").textContent = fmt(view.follow ? tl.end : view.at);
    timeline.cursor = view.follow ? null : view.at;
    timeline.setData(tl);
  } else scheduleLater();
  drawOutcome(st);
  drawTasks(st);
  drawResources(st);
  drawBeliefs(st);
  drawNotes(st);
  const now = Date.now() / 1000;
  for (const wall of view.pending) if (wall) view.latencies.push((now - wall) * 1000);
  if (view.latencies.length > 5000) view.latencies.splice(0, view.latencies.length - 5000);
  view.pending = [];
  view.drawn = (view.drawn || 0) + 1;
}

// a draw soon, for the timeline skipped just now
let later = null;
function scheduleLater() {
  if (later === null) later = setTimeout(() => { later = null; scheduleDraw(); }, 220);
}

function drawOutcome(st) {
  const o = $("outcome");
  const s = st.summary;
  if (s && s.outcome) {
    o.textContent = s.outcome === "done" ? "done: every goal holds" : s.outcome;
    o.className = "badge " + (s.outcome === "done" ? "done" : "bad");
  } else if (view.ended && view.mode === "live") {
    o.textContent = "run over"; o.className = "badge";
  } else o.className = "badge hidden";
}

function statusText(t) {
  if (t.status === "waiting") return `waiting #${t.order}`;
  if (t.status === "failed") return "failed";
  return t.status;
}

function drawTasks(st) {
  const box = $("tasks");
  $("task-count").textContent = st.order.length ? `${st.order.length}` : "";
  const html = [];
  for (const name of st.order) {
    const t = st.tasks[name], c = colourOf(name, st);
    const held = t.holds.map((r) => `<span class="chip held">${esc(r)}</span>`).join("");
    const wants = t.status === "waiting" ? t.need.map((r) => `<span class="chip">${esc(r)}</span>`).join("") : "";
    const stack = t.stack.map((f, d) => {
      const binds = Object.entries(f.bindings).map(([k, v]) => `<span class="chip">${esc(k)} = ${esc(v)}</span>`).join("");
      return `<li class="${f.new ? "new" : ""}" style="--d:${Math.min(d, 6)}"><span class="rule">#${f.rule}</span>` +
        `<span class="proc">${esc(f.call)}</span>` +
        (f.text ? `<span class="text" title="rule ${f.rule}${f.line ? ", line " + f.line : ""}">${esc(f.text)}</span>` : "") +
        (binds ? `<div class="bind">${binds}</div>` : "") + "</li>";
    }).join("");
    const acts = t.actions.map((a) => `<span class="action ${t.durative.includes(a) ? "durative" : "discrete"}" title="${t.durative.includes(a) ? "a durative action it is running" : "a discrete action"}">${esc(a)}</span>`).join("");
    const kill = view.control && !["killed", "failed"].includes(t.status) ? `<button class="kill" data-task="${esc(name)}" title="kill ${esc(name)}">kill</button>` : "";
    html.push(`<div class="task ${t.status}" data-task="${esc(name)}" style="--c:${c};--cp:${paleOf(c)}">
      <div class="head"><span class="name">${esc(name)}</span>
        <span class="status ${t.status}">${esc(statusText(t))}</span>
        ${t.goal ? '<span class="goal" title="its first rule, the goal, fires">✓ goal holds</span>' : ""}${kill}</div>
      ${t.call && t.call !== name ? `<div class="call">${esc(t.call)}</div>` : ""}
      ${(view.info.goals || {})[name] ? `<div class="goal-text">goal: <code>${esc(view.info.goals[name])}</code></div>` : ""}
      ${held ? `<div class="res-line">holds ${held}</div>` : ""}
      ${wants ? `<div class="res-line">waits for ${wants}</div>` : ""}
      ${t.reason && (t.status === "failed") ? `<div class="error">${esc(t.reason)}</div>` : ""}
      ${t.stack.length ? `<ul class="stack">${stack}</ul>` : ""}
      ${acts ? `<div class="actions">${acts}</div>` : ""}
    </div>`);
  }
  setHTML(box, html.join("") || '<div class="muted">no task yet</div>');
}

function drawResources(st) {
  const rows = [];
  for (const [r, info] of Object.entries(st.resources)) {
    const h = info.holder;
    const holder = h ? `<span class="holder" style="background:${colourOf(h, st)}">${esc(h)}</span>` : '<span class="free">free</span>';
    const waiters = info.waiters.map((w) => {
      const c = colourOf(w, st);
      return `<span class="waiter" style="--c:${c};--cp:${paleOf(c)}">#${st.tasks[w] ? st.tasks[w].order : "?"} ${esc(w)}</span>`;
    }).join("");
    rows.push(`<tr data-resource="${esc(r)}"><td class="r">${esc(r)}</td><td class="h">${holder}</td><td class="w">${waiters}</td></tr>`);
  }
  setHTML($("resources").querySelector("tbody"), rows.join(""));
  $("no-resources").classList.toggle("hidden", rows.length > 0 || !st.order.length);
}

function highlight(s, q) {
  if (!q) return esc(s);
  const i = s.toLowerCase().indexOf(q);
  if (i < 0) return esc(s);
  return esc(s.slice(0, i)) + "<mark>" + esc(s.slice(i, i + q.length)) + "</mark>" + esc(s.slice(i + q.length));
}

function drawBeliefs(st) {
  const q = $("search").value.trim().toLowerCase();
  const added = new Set(st.changed.add);
  const match = (f) => !q || f.toLowerCase().includes(q);
  const group = (title, facts, cls = "") => {
    const shown = facts.filter(match);
    let last = null;
    const items = [];
    for (const f of shown) {
      const pred = f.split("(")[0];
      if (pred !== last && shown.length > 12 && !cls) items.push(`<li class="pred">${esc(pred)}</li>`);
      last = pred;
      const c = cls || (added.has(f) ? "added" : "");
      items.push(`<li class="${c}" title="${c === "added" ? "came in the last update" : c ? "went in the last update" : ""}">${highlight(f, q)}</li>`);
    }
    return `<div class="group"><h3>${title} <span class="muted">${shown.length}${q && shown.length !== facts.length ? " of " + facts.length : ""}</span></h3><ul class="facts">${items.join("")}</ul></div>`;
  };
  const gl = Object.entries(st.globals).map(([k, v]) => [`$${k} = ${v}`, st.changed.globals.includes(k)]);
  const globals = gl.filter(([g]) => match(g)).map(([g, ch]) => `<li class="${ch ? "added" : ""}">${highlight(g, q)}</li>`).join("");
  const gone = st.changed.remove.filter((f) => !st.percepts.includes(f) && !st.beliefs.includes(f));
  setHTML($("beliefs"),
    group("percepts", st.percepts) + group("remembered", st.beliefs) +
    (gl.length ? `<div class="group"><h3>globals <span class="muted">${gl.length}</span></h3><ul class="facts">${globals}</ul></div>` : "") +
    (gone.length ? group(`gone in update ${st.changed.update}`, gone, "removed") : ""));
  $("belief-count").textContent = `${st.percepts.length + st.beliefs.length} facts`;
  const ch = st.changed;
  $("changes").textContent = ch.update === null ? "" :
    `update ${ch.update}: +${ch.add.length} −${ch.remove.length}${ch.globals.length ? ", " + ch.globals.length + " global(s) set" : ""}` +
    (st.exact ? "" : " (an older trace: read from its percepts and remember/forget)");
}

function drawNotes(st) {
  const alert = (n) => /^(SAFETY|disturbance|world)/.test(n);
  setHTML($("notes"), st.notes.slice(-12).reverse().map(([t, n]) =>
    `<li class="${alert(n) ? "alert" : ""}"><span class="t">${t.toFixed(2)}</span>${esc(n)}</li>`).join("") ||
    '<li class="muted">no disturbance, fault or warning</li>');
}

function showProblems() {
  const p = $("problems");
  if (!view.problems.length) { p.classList.add("hidden"); return; }
  p.classList.remove("hidden");
  p.innerHTML = `<b>${view.problems.length} line${view.problems.length === 1 ? "" : "s"} of the trace could not be read; the rest is shown:</b><br>` +
    view.problems.slice(0, 50).map((x) => `${x.line !== null ? "line " + x.line + ": " : ""}${esc(x.message)}` +
      (x.text ? ` <span class="muted">${esc(x.text.slice(0, 120))}</span>` : "")).join("<br>");
}

// ------------------------------------------------------------------- controls
function request(op, fields) {
  const id = view.nextId++;
  send({kind: "control", id, op, ...fields});
  return id;
}

function reply(msg) {
  view.replies.push(msg);
  const li = document.createElement("li");
  li.className = msg.ok ? "ok" : "refused";
  li.textContent = msg.message;
  const box = $("replies");
  box.prepend(li);
  while (box.children.length > 6) box.lastChild.remove();
  if (msg.ok && /paused/.test(msg.message)) setPaused(true);
  if (msg.ok && /resumed/.test(msg.message)) setPaused(false);
}

function setPaused(on) {
  view.paused = on;
  $("pause").classList.toggle("hidden", on);
  $("resume").classList.toggle("hidden", !on);
}

$("start-form").addEventListener("submit", (e) => {
  e.preventDefault();
  request("start", {task: $("start-task").value});
});
$("message-form").addEventListener("submit", (e) => {
  e.preventDefault();
  request("message", {message: $("message-text").value, from: $("message-from").value});
});
$("tasks").addEventListener("click", (e) => {
  const b = e.target.closest("button.kill");
  if (b) request("kill", {task: b.dataset.task});
});
$("pause").addEventListener("click", () => request("pause", {}));
$("resume").addEventListener("click", () => request("resume", {}));
$("search").addEventListener("input", () => scheduleDraw());
$("slider").addEventListener("input", (e) => goTo(parseFloat(e.target.value)));
$("next").addEventListener("click", () => jump(1));
$("prev").addEventListener("click", () => jump(-1));
$("live").addEventListener("click", () => (view.mode === "live" ? setFollow(true) : goTo(bounds()[1])));
$("fit").addEventListener("click", () => timeline.fit());
document.addEventListener("keydown", (e) => {
  if (e.target.tagName === "INPUT" || e.target.tagName === "SELECT") return;
  if (e.key === "ArrowRight") { jump(1); e.preventDefault(); }
  else if (e.key === "ArrowLeft") { jump(-1); e.preventDefault(); }
  else if (e.key === "End") { view.mode === "live" ? setFollow(true) : goTo(bounds()[1]); }
  else if (e.key === "Home") goTo(bounds()[0]);
});

// for tests: the state the panels show at time t (null: now)
view.stateAt = (t) => (t === null ? view.fold.state() : stateAt(t));
view.timeline = () => view.fold.timeline();
view.goTo = goTo;
view.sendRaw = (text) => ws.send(text);
connect();
