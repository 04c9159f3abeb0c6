// The timeline of teleor plot, on a canvas, growing as the run goes: a lane per resource
// coloured by its holder, a lane per task (running, waiting with its place, idle, failed,
// killed) with ticks where its fired rules change, and an events lane (percept batches,
// rejected facts, disturbances, safety events, faults, failures, kills).  Wheel zooms, a
// drag pans, a click picks a time, a double-click shows the whole run.

const LANE = 22, GAP = 4, LEFT = 150, TOP = 6, AXIS = 20;

function pale(hex, a) {
  const n = parseInt(hex.slice(1), 16);
  return `rgba(${(n >> 16) & 255}, ${(n >> 8) & 255}, ${n & 255}, ${a})`;
}

function niceStep(span, px) {
  const raw = span / Math.max(1, px / 90);
  const p = Math.pow(10, Math.floor(Math.log10(raw)));
  for (const m of [1, 2, 5, 10]) if (m * p >= raw) return m * p;
  return 10 * p;
}

export class TimelineView {
  constructor(canvas, tip, onPick) {
    this.canvas = canvas; this.tip = tip; this.onPick = onPick;
    this.tl = null; this.palette = null; this.colours = {};
    this.cursor = null; this.view = null;          // null: the whole run
    this.rows = []; this.drag = null;
    canvas.addEventListener("wheel", (e) => this._wheel(e), {passive: false});
    canvas.addEventListener("mousedown", (e) => { this.drag = {x: e.clientX, view: this._range(), moved: false}; });
    window.addEventListener("mouseup", (e) => this._up(e));
    canvas.addEventListener("mousemove", (e) => this._move(e));
    canvas.addEventListener("mouseleave", () => this.tip.classList.add("hidden"));
    canvas.addEventListener("dblclick", () => { this.view = null; this.draw(); });
    window.addEventListener("resize", () => this.draw());
  }

  setPalette(p) { this.palette = p; }

  setData(tl) {
    this.tl = tl;
    this.colours = {};
    tl.tasks.forEach((n, i) => { this.colours[n] = this.palette.tasks[i % this.palette.tasks.length]; });
    this.draw();
  }

  setCursor(t) { this.cursor = t; this.draw(); }

  fit() { this.view = null; this.draw(); }

  _range() {
    const tl = this.tl;
    if (this.view) return this.view;
    const span = Math.max(tl.end - tl.start, 1e-3);
    return [tl.start - span * 0.01, tl.start + span * 1.01];
  }

  _x(t, r, w) { return LEFT + (t - r[0]) / (r[1] - r[0]) * (w - LEFT - 8); }
  _t(x, r, w) { return r[0] + (x - LEFT) / (w - LEFT - 8) * (r[1] - r[0]); }

  _wheel(e) {
    if (!this.tl) return;
    e.preventDefault();
    const w = this.canvas.clientWidth, r = this._range();
    const at = this._t(e.offsetX, r, w);
    const k = Math.exp(Math.sign(e.deltaY) * 0.18);
    const lo = at - (at - r[0]) * k, hi = at + (r[1] - at) * k;
    if (hi - lo < 0.02) return;
    this.view = [lo, hi];
    this.draw();
  }

  _up(e) {
    const d = this.drag;
    this.drag = null;
    if (!d || !this.tl) return;
    if (!d.moved && e.target === this.canvas) {
      const t = this._t(e.offsetX, this._range(), this.canvas.clientWidth);
      if (e.offsetX >= LEFT) this.onPick(Math.min(Math.max(t, this.tl.start), this.tl.end));
    }
  }

  _move(e) {
    if (!this.tl) return;
    const w = this.canvas.clientWidth;
    if (this.drag) {
      const dx = e.clientX - this.drag.x;
      if (Math.abs(dx) > 3) this.drag.moved = true;
      if (this.drag.moved) {
        const r = this.drag.view, dt = dx / (w - LEFT - 8) * (r[1] - r[0]);
        this.view = [r[0] - dt, r[1] - dt];
        this.draw();
      }
      return;
    }
    const r = this._range(), t = this._t(e.offsetX, r, w);
    const row = this.rows.find((x) => e.offsetY >= x.y && e.offsetY < x.y + LANE);
    if (!row || e.offsetX < LEFT) { this.tip.classList.add("hidden"); return; }
    let text = `${row.label}  t = ${t.toFixed(2)} s`;
    if (row.segs) {
      const s = row.segs.find((x) => x[0] <= t && t < x[1]);
      if (s) text += `\n${row.kind === "resource" ? "held by " : ""}${s[2]}${s[3] ? " " + s[3] : ""}  ` +
        `${s[0].toFixed(2)}–${s[1].toFixed(2)} s`;
      else if (row.kind === "resource") text += "\nfree";
    } else {
      const near = this.tl.marks.filter((m) => m[1] !== "percepts" && Math.abs(this._x(m[0], r, w) - e.offsetX) < 4);
      for (const m of near.slice(0, 4)) text += `\n${m[0].toFixed(2)} s ${m[1]}: ${m[2]}`;
    }
    this.tip.textContent = text;
    this.tip.style.whiteSpace = "pre";
    this.tip.style.left = `${e.clientX + 12}px`;
    this.tip.style.top = `${e.clientY + 12}px`;
    this.tip.classList.remove("hidden");
  }

  draw() {
    const c = this.canvas, tl = this.tl;
    if (!tl || !this.palette) return;
    const res = Object.keys(tl.resources), tasks = tl.tasks;
    const n = 1 + res.length + tasks.length;
    const h = TOP + n * (LANE + GAP) + AXIS + 4;
    const w = c.clientWidth || 800, dpr = window.devicePixelRatio || 1;
    if (c.width !== Math.round(w * dpr) || c.height !== Math.round(h * dpr)) {
      c.width = Math.round(w * dpr); c.height = Math.round(h * dpr); c.style.height = `${h}px`;
    }
    const g = c.getContext("2d");
    g.setTransform(dpr, 0, 0, dpr, 0, 0);
    g.clearRect(0, 0, w, h);
    const p = this.palette, r = this._range();
    const X = (t) => this._x(t, r, w);
    this.rows = [];
    let y = TOP;
    const label = (s, yy, colour) => {
      g.fillStyle = colour || p.ink; g.font = "12px system-ui, sans-serif"; g.textBaseline = "middle";
      g.textAlign = "right"; g.fillText(s.length > 22 ? s.slice(0, 21) + "…" : s, LEFT - 8, yy + LANE / 2);
    };
    const clipBar = () => { g.save(); g.beginPath(); g.rect(LEFT, 0, w - LEFT - 8, h); g.clip(); };
    const step = niceStep(r[1] - r[0], w - LEFT);
    const ticks = [];
    for (let t = Math.ceil(r[0] / step) * step; t <= r[1]; t += step) if (X(t) >= LEFT) ticks.push(t);
    const bottom = TOP + n * (LANE + GAP);
    g.strokeStyle = "#ececea"; g.lineWidth = 1; g.beginPath();
    for (const t of ticks) { g.moveTo(X(t), TOP); g.lineTo(X(t), bottom - GAP); }
    g.stroke();
    // events lane
    label("percepts / events", y);
    this.rows.push({y, label: "events", kind: "events"});
    clipBar();
    g.strokeStyle = p.percepts; g.lineWidth = 0.6; g.beginPath();
    for (const m of tl.marks) if (m[1] === "percepts") { const x = X(m[0]); g.moveTo(x, y + 7); g.lineTo(x, y + LANE - 7); }
    g.stroke();
    g.strokeStyle = p.alert; g.lineWidth = 1.4; g.beginPath();
    for (const m of tl.marks) if (m[1] === "rejected") { const x = X(m[0]); g.moveTo(x, y + 4); g.lineTo(x, y + LANE - 4); }
    g.stroke();
    g.restore();
    const evY = y;
    y += LANE + GAP;
    g.strokeStyle = "#ddd"; g.lineWidth = 1; g.beginPath(); g.moveTo(0, y - GAP / 2); g.lineTo(w, y - GAP / 2); g.stroke();
    // resource lanes
    for (const name of res) {
      label(name, y);
      const segs = tl.resources[name];
      this.rows.push({y, label: `resource ${name}`, kind: "resource", segs});
      clipBar();
      g.fillStyle = "#f7f7f5"; g.fillRect(LEFT, y + 2, w - LEFT - 8, LANE - 4);
      for (const s of segs) {
        const x0 = X(s[0]), x1 = X(s[1]);
        g.fillStyle = this.colours[s[2]] || p.free;
        g.fillRect(x0, y + 2, Math.max(1, x1 - x0), LANE - 4);
        if (x1 - x0 > 40) {
          g.fillStyle = "#fff"; g.font = "11px system-ui, sans-serif"; g.textAlign = "center";
          g.fillText(s[2], (x0 + x1) / 2, y + LANE / 2);
        }
      }
      g.restore();
      y += LANE + GAP;
    }
    if (res.length) { g.strokeStyle = "#ddd"; g.beginPath(); g.moveTo(0, y - GAP / 2); g.lineTo(w, y - GAP / 2); g.stroke(); }
    // task lanes
    const taskY = {};
    for (const name of tasks) {
      const col = this.colours[name];
      label(name, y, col);
      taskY[name] = y;
      const segs = tl.lanes[name] || [];
      this.rows.push({y, label: `task ${name}${tl.calls[name] && tl.calls[name] !== name ? ": " + tl.calls[name] : ""}`, kind: "task", segs});
      clipBar();
      for (const s of segs) {
        const x0 = X(s[0]), x1 = X(s[1]), ww = Math.max(1, x1 - x0);
        if (s[2] === "running") { g.fillStyle = col; g.fillRect(x0, y + 2, ww, LANE - 4); }
        else if (s[2] === "waiting") {
          g.fillStyle = pale(col, 0.22); g.fillRect(x0, y + 2, ww, LANE - 4);
          g.save(); g.beginPath(); g.rect(x0, y + 2, ww, LANE - 4); g.clip();
          g.strokeStyle = pale(col, 0.8); g.lineWidth = 1; g.beginPath();
          for (let hx = x0 - LANE; hx < x1; hx += 6) { g.moveTo(hx, y + LANE - 2); g.lineTo(hx + LANE - 4, y + 2); }
          g.stroke(); g.restore();
          if (s[3] && ww > 22) {
            g.fillStyle = p.ink; g.font = "bold 10px system-ui, sans-serif"; g.textAlign = "center";
            g.fillText(s[3], (x0 + x1) / 2, y + LANE / 2);
          }
        } else if (s[2] === "failed") { g.fillStyle = p.failed; g.fillRect(x0, y + 5, ww, LANE - 10); }
        else if (s[2] === "killed") {
          g.fillStyle = p.killed; g.fillRect(x0, y + 5, ww, LANE - 10);
        } else { g.fillStyle = p.idle; g.fillRect(x0, y + 5, ww, LANE - 10); }
      }
      g.strokeStyle = p.ink; g.lineWidth = 1; g.beginPath();
      for (const t of tl.rules[name] || []) { const x = X(t); g.moveTo(x, y); g.lineTo(x, y + 6); }
      g.stroke();
      g.restore();
      y += LANE + GAP;
    }
    // marks across the lanes
    clipBar();
    for (const m of tl.marks) {
      const x = X(m[0]);
      if (m[1] === "disturbance") {
        g.strokeStyle = p.alert; g.setLineDash([4, 3]); g.lineWidth = 1.2; g.beginPath();
        g.moveTo(x, TOP); g.lineTo(x, y - GAP); g.stroke(); g.setLineDash([]);
      } else if (m[1] === "failure" || m[1] === "safety" || m[1] === "killed") {
        const yy = (m[3] && taskY[m[3]] !== undefined ? taskY[m[3]] : evY) + LANE / 2;
        g.strokeStyle = m[1] === "killed" ? p.killed : p.safety; g.lineWidth = 2.2; g.beginPath();
        g.moveTo(x - 4, yy - 4); g.lineTo(x + 4, yy + 4); g.moveTo(x + 4, yy - 4); g.lineTo(x - 4, yy + 4); g.stroke();
      } else if (m[1] === "fault") {
        const yy = evY + LANE / 2;
        g.fillStyle = p.fault; g.beginPath(); g.moveTo(x - 4, yy - 4); g.lineTo(x + 4, yy - 4); g.lineTo(x, yy + 4); g.fill();
      }
    }
    // the cursor
    if (this.cursor !== null) {
      const x = X(this.cursor);
      g.strokeStyle = "rgba(20, 20, 20, .75)"; g.lineWidth = 1.5; g.beginPath(); g.moveTo(x, TOP - 2); g.lineTo(x, y - GAP); g.stroke();
    }
    g.restore();
    // the axis
    g.fillStyle = "#777"; g.font = "11px system-ui, sans-serif"; g.textAlign = "center"; g.textBaseline = "top";
    for (const t of ticks) g.fillText(`${+t.toFixed(6)} s`, X(t), y + 2);
  }
}
