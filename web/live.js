// Live tab: the server's live session (GET /api/live, SSE /api/live/events, POST /api/live/...).
//
// Input and output are the server's (named by `serve --live-input/--live-output`); the page shows
// them and can engage, park (button or Escape, from anywhere on the page), switch the running drive
// between set A and set B in one click (bumpless on the server; the switch is marked on the traces),
// and record: the drive's input is stored as a trajectory, which then opens in the tuning view.
// The traces (desired black, produced blue while A flies, red while B flies) cover the last 30 s in
// the page's units and redraw at most REDRAW_HZ while the tab is shown; the SSE frames keep coming
// (about 30 Hz) whether it is shown or not, and a page that cannot keep up gets fewer, larger frames.

import * as api from "./api.js";
import { AXES, label, toDisplay } from "./units.js";
import { escapeHtml } from "./html.js";
import { COLORS, PLOT_CONFIG, axisRefs, gridLayout, line } from "./plots.js";

const WINDOW_S = 30;
const REDRAW_HZ = 5;
const TITLE = { surge: "A<sub>surge</sub>", sway: "A<sub>sway</sub>", heave: "A<sub>heave</sub> + g",
                roll: "A<sub>roll</sub>", pitch: "A<sub>pitch</sub>", yaw: "A<sub>yaw</sub>" };

export class LiveTab {
  /** getSets() -> {a, b, names: {a, b}} (request refs of the page's sets); onRecorded(meta) after a recording is
   *  stored; onState(state) on every state the server sends (the 3D view's caption follows it). */
  constructor({ getSets, getUnits, onRecorded, onState, omct }) {
    Object.assign(this, { getSets, getUnits, onRecorded, onState, omct });
    this.configured = false;
    this.visible = false;
    this.state = null;
    this.frames = 0;          // SSE frames received (tests)
    this.draws = 0;           // trace redraws (tests)
    this.events = [];
    this.switches = [];       // {t, slot, name}: marks on the traces
    this.buf = { t: [], slot: [] };
    for (const a of AXES) { this.buf[`d_${a}`] = []; this.buf[`p_${a}`] = []; }
    this.dirty = false;
    this.build();
  }

  build() {
    const strip = document.querySelector(".tabstrip");
    const omctSec = document.getElementById("omct-panel");
    const btn = document.createElement("button");
    btn.type = "button";
    btn.setAttribute("role", "tab");
    btn.id = "tab-live";
    btn.setAttribute("aria-selected", "false");
    btn.textContent = "Live";
    strip.append(btn);
    const sec = document.createElement("section");
    sec.className = "card live-card";
    sec.id = "live-panel";
    sec.hidden = true;
    sec.innerHTML = `
      <h2>Live <span class="sub" id="live-summary">–</span></h2>
      <div class="live-top">
        <div class="live-io">
          <div><b>Input</b> <span class="mono" id="live-in">–</span></div>
          <div><b>Output</b> <span class="mono" id="live-out">–</span></div>
          <div><b>Flying</b> <span id="live-set">–</span> <span class="muted" id="live-sim"></span></div>
          <div><b>Loop</b> <span class="mono" id="live-timing">–</span></div>
        </div>
        <div class="live-buttons">
          <button type="button" class="btn primary" id="live-engage">Engage (set A)</button>
          <button type="button" class="btn" id="live-switch" disabled>Fly set B</button>
          <button type="button" class="btn danger live-park" id="live-park" title="Park (Escape)">Park <kbd>Esc</kbd></button>
          <span class="live-rec">
            <input type="text" id="live-rec-name" placeholder="recording name" aria-label="Recording name" autocomplete="off">
            <button type="button" class="btn" id="live-record" aria-pressed="false" disabled>● Record</button>
          </span>
        </div>
      </div>
      <div class="messages" id="live-messages" aria-live="polite"></div>
      <div class="live-body">
        <div id="live-traces" class="plot live-traces"></div>
        <aside class="live-side">
          <h3>Travel <span class="sub">|position| / limit</span></h3>
          <div class="live-bars" id="live-travel"></div>
          <h3>Events <span class="sub">state, guard, limiter, switches</span></h3>
          <div class="live-limiter mono" id="live-limiter"></div>
          <ol class="live-events" id="live-events"></ol>
        </aside>
      </div>`;
    strip.after(sec);
    this.sec = sec;
    this.btn = btn;
    this.$ = (id) => sec.querySelector(`#${id}`);
    this.tracesEl = this.$("live-traces");
    btn.addEventListener("click", () => this.show(true));
    for (const id of ["tab-time", "tab-omct"]) strip.querySelector(`#${id}`).addEventListener("click", () => this.show(false));
    this.$("live-engage").addEventListener("click", () => this.engage());
    this.$("live-park").addEventListener("click", () => this.park());
    this.$("live-switch").addEventListener("click", () => this.switchSet());
    this.$("live-record").addEventListener("click", () => this.toggleRecord());
    document.addEventListener("keydown", (e) => {
      if (e.key === "Escape" && this.state?.running) { e.preventDefault(); this.park(); }
    });
    this.init();
  }

  async init() {
    let info;
    try { info = await api.get("api/live"); } catch (e) { this.message("error", `live: ${e.detail ?? e.message}`); return; }
    this.configured = !!info.configured;
    if (!this.configured) {
      this.$("live-summary").textContent = "no live session on this server (start it with serve --live-input URL --live-output URL)";
      for (const id of ["live-engage", "live-park"]) this.$(id).disabled = true;
      return;
    }
    this.config = info.config;
    this.apply(info.state);
    this.connect();
  }

  connect() {
    const src = new EventSource(api.url("api/live/events"), { withCredentials: true });
    this.source = src;
    src.addEventListener("frame", (ev) => this.onFrame(JSON.parse(ev.data)));
    src.onerror = () => { this.$("live-summary").textContent = "live stream interrupted: reconnecting…"; };
  }

  onFrame(f) {
    this.frames += 1;
    if (f.samples) this.append(f.samples);
    for (const e of f.events ?? []) this.onEvent(e);
    this.apply(f.state);
    if (this.visible) this.drawSoon();
  }

  append(s) {
    const slot = this.state?.slot ?? "a";
    const b = this.buf;
    for (let i = 0; i < s.t.length; i++) {
      b.t.push(s.t[i]);
      b.slot.push(slot);
      for (const a of AXES) { b[`d_${a}`].push(s[`d_${a}`][i]); b[`p_${a}`].push(s[`p_${a}`][i]); }
    }
    this.flags = s.flags[s.flags.length - 1] ?? 0;
    const tEnd = b.t[b.t.length - 1];
    let k = 0;
    while (k < b.t.length && b.t[k] < tEnd - WINDOW_S) k++;
    if (k > 0) for (const key of Object.keys(b)) b[key].splice(0, k);
    this.dirty = true;
  }

  onEvent(e) {
    this.events.push(e);
    if (this.events.length > 200) this.events.shift();
    if (e.kind === "switch") this.switches.push({ t: e.t, slot: e.slot, name: e.name });
    const ol = this.$("live-events");
    const li = document.createElement("li");
    li.className = `ev-${e.kind}`;
    li.innerHTML = `<span class="mono">${Number(e.t).toFixed(2)} s</span> ${escapeHtml(e.text)}`;
    ol.prepend(li);
    while (ol.children.length > 14) ol.lastElementChild.remove();
    if (e.kind === "record-end" && e.trajectory) this.onRecorded?.(e);
  }

  apply(st) {
    if (!st) return;
    this.state = st;
    const inp = st.input, out = st.output;
    const age = inp.last_packet_age_s === null ? "never" : `${(inp.last_packet_age_s * 1000).toFixed(0)} ms ago`;
    this.$("live-in").textContent = `${inp.adapter} ${inp.address} · ${inp.packets_per_s.toFixed(0)} packets/s · last ${age}` +
      (inp.refused ? ` · ${inp.refused} refused` : "");
    this.$("live-out").textContent = `${out.kind} ${out.address} · base ${out.base_state}`;
    const names = this.getSets()?.names ?? {};
    this.$("live-set").innerHTML = st.running && st.slot
      ? `<span class="${st.slot}">set ${st.slot.toUpperCase()} · ${escapeHtml(st.set ?? "")}</span>${st.switching ? " (switching…)" : ""}`
      : "–";
    this.$("live-sim").textContent = `· ${st.simulator} at ${st.rate_hz} Hz`;
    const tm = st.timing;
    const ms = (v) => (v === null || v === undefined ? "–" : v.toFixed(2));
    this.$("live-timing").textContent = tm
      ? `latency p50 ${ms(tm.latency_ms.p50)} / p99 ${ms(tm.latency_ms.p99)} ms · jitter p99 ${ms(tm.jitter_ms.p99)} ms · ` +
        `compute p99 ${ms(tm.compute_ms.p99)} ms · ${tm.deadline_misses} missed`
      : "–";
    this.$("live-summary").textContent = st.running
      ? `${st.state}${st.phase ? ` (${st.phase}${st.phase_left_s != null ? `, ≤ ${Math.ceil(st.phase_left_s)} s left` : ""})` : ""}${st.recording ? ` · recording “${st.recording.name}” ${st.recording.since_s.toFixed(0)} s` : ""}`
      : `not engaged${st.state && st.state !== "idle" ? ` · last session ${st.state}` : ""}`;
    const running = !!st.running;
    this.onState?.(st);
    this.$("live-engage").disabled = running;
    this.$("live-engage").textContent = `Engage (set A${names.a ? ` · ${names.a}` : ""})`;
    const other = st.slot === "b" ? "a" : "b";
    this.$("live-switch").disabled = !running || (other === "b" && !this.getSets()?.b);
    this.$("live-switch").textContent = `Fly set ${other.toUpperCase()}${names[other] ? ` · ${names[other]}` : ""}`;
    this.$("live-switch").dataset.to = other;
    const rec = this.$("live-record");
    rec.disabled = !running && !st.recording;
    rec.classList.toggle("on", !!st.recording);
    rec.setAttribute("aria-pressed", String(!!st.recording));
    rec.textContent = st.recording ? "■ Stop recording" : "● Record";
    this.drawTravel(st);
    const lim = [];
    for (let i = 0; i < 6; i++) if (this.flags & (1 << i)) lim.push(AXES[i]);
    this.$("live-limiter").textContent = running ? (this.flags ? "limiter acting now" : "limiter idle") : "";
  }

  drawTravel(st) {
    const box = this.$("live-travel");
    if (!st.travel) { box.innerHTML = ""; return; }
    box.innerHTML = AXES.map((axis) => {
      const v = st.travel[axis] ?? 0;
      const near = v >= 0.95;
      const cls = `${st.slot === "b" ? "b" : ""}${near ? " near" : ""}`;
      return `<span>${axis}</span><div class="lb-track" data-axis="${axis}"><div class="lb-fill ${cls}" ` +
        `style="width:${Math.min(v, 1) * 100}%"></div></div><span class="lb-pct${near ? " near" : ""}">${(v * 100).toFixed(0)}%</span>`;
    }).join("");
  }

  drawSoon() {
    if (this.timer) return;
    const wait = Math.max(0, 1000 / REDRAW_HZ - (performance.now() - (this.lastDraw ?? 0)));
    this.timer = setTimeout(() => { this.timer = null; requestAnimationFrame(() => this.draw()); }, wait);
  }

  /** The traces of the last 30 s: desired (black) and produced (blue while A flew, red while B flew),
   *  a dotted line and a label at every switch. */
  draw() {
    if (!this.visible || !this.dirty || typeof Plotly === "undefined") return;
    this.dirty = false;
    this.lastDraw = performance.now();
    const b = this.buf, units = this.getUnits();
    const tEnd = b.t.length ? b.t[b.t.length - 1] : WINDOW_S;
    const t0 = Math.max(0, tEnd - WINDOW_S);
    const data = [];
    for (const axis of AXES) {
      const refs = axisRefs(axis);
      data.push(line(b.t, toDisplay(b[`d_${axis}`], axis, "accel", units), COLORS.desired, { name: "desired", refs, width: 1.2 }));
      for (const slot of ["a", "b"]) {
        const y = b[`p_${axis}`].map((v, i) => (b.slot[i] === slot ? v : null));
        data.push(line(b.t, toDisplay(y, axis, "accel", units), slot === "a" ? COLORS.a : COLORS.b,
                       { name: `produced (set ${slot.toUpperCase()})`, refs, width: 1.5 }));
      }
    }
    const layout = gridLayout((a) => `${TITLE[a]}  [${label(a, "accel", units)}]`, { tmax: tEnd });
    for (const axis of AXES) layout[axisRefs(axis).xl].range = [t0, Math.max(tEnd, t0 + 1)];
    for (const sw of this.switches.filter((s) => s.t >= t0)) {
      for (const axis of AXES) {
        const r = axisRefs(axis);
        layout.shapes.push({ type: "line", xref: r.x, yref: `${r.y} domain`, x0: sw.t, x1: sw.t, y0: 0, y1: 1,
                             line: { color: "#7a4fd0", width: 1.5, dash: "dot" } });
      }
      const r = axisRefs("surge");
      layout.annotations.push({ text: `→ ${String(sw.slot ?? "").toUpperCase()}`, xref: r.x, yref: `${r.y} domain`, x: sw.t,
                                y: 1, xanchor: "left", yanchor: "top", showarrow: false,
                                font: { size: 11, color: "#7a4fd0" }, name: "switch" });
    }
    Plotly.react(this.tracesEl, data, layout, PLOT_CONFIG);
    this.draws += 1;
  }

  show(on) {
    if (on) this.omct?.show(false);
    this.visible = on;
    this.btn.classList.toggle("on", on);
    this.btn.setAttribute("aria-selected", String(on));
    const strip = this.btn.parentElement;
    for (const id of ["tab-time", "tab-omct"]) {
      const b = strip.querySelector(`#${id}`);
      if (on) { b.classList.remove("on"); b.setAttribute("aria-selected", "false"); }
    }
    this.sec.hidden = !on;
    // the Live tab keeps the 3D cab (it follows the live pose); the time-history panels wait
    for (let el = document.getElementById("omct-panel")?.nextElementSibling; el; el = el.nextElementSibling) {
      if (el.id !== "viewer-card") el.classList.toggle("live-hidden", on);
    }
    if (on) { this.dirty = true; this.drawSoon(); } else window.dispatchEvent(new Event("resize"));
  }

  message(kind, text) {
    const box = this.$("live-messages");
    box.innerHTML = "";
    if (!text) return;
    const d = document.createElement("div");
    d.className = `msg ${kind}`;
    d.textContent = text;
    box.append(d);
  }

  async post(path, body) {
    try {
      const r = await api.post(`api/live/${path}`, body);
      this.message("", "");
      return r;
    } catch (e) {
      this.message("error", `${path}: ${e.detail ?? e.message}`);
      return null;
    }
  }

  async engage() {
    const sets = this.getSets();
    if (!sets?.a) return;
    const st = await this.post("engage", { params: sets.a, slot: "a" });
    if (st) this.apply(st);
  }

  async park() {
    const st = await this.post("park");
    if (st) this.apply(st);
  }

  /** One click: the running drive moves to the other set (A ⇄ B), as the page holds it now. */
  async switchSet() {
    const to = this.$("live-switch").dataset.to ?? "b";
    const sets = this.getSets();
    if (!sets?.[to]) return;
    const st = await this.post("switch", { params: sets[to], slot: to });
    if (st) this.apply(st);
  }

  async toggleRecord() {
    if (this.state?.recording) {
      const r = await this.post("record", { on: false });
      if (r?.recorded && !r.recorded.stored) this.message("error", `not stored: ${r.recorded.why}`);
      if (r?.state) this.apply(r.state);
    } else {
      const name = this.$("live-rec-name").value.trim() || `live ${new Date().toISOString().slice(0, 19).replace("T", " ")}`;
      const st = await this.post("record", { on: true, name });
      if (st) this.apply(st);
    }
  }
}
