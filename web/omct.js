// OMCT tab: the Objective Motion Cueing Test of set A and set B (POST /api/omct), as ten Bode
// pairs (gain above, phase below, log frequency) with the criterion bands shaded, and the K, P
// of tests 1-6 at 1 rad/s on (K, P) Sinacori charts.
//
// Self-contained: it adds its own tab strip after the fidelity charts (which stay visible, so a
// dragged point redraws the OMCT, debounced) and hides the time-history panels while it is shown.
// The host page calls `changed()` whenever set A, set B or the simulator may have changed;
// `getState()` returns {a, b, sim, names} (a and b as request references: an id or a full set).

import * as api from "./api.js";
import { COLORS, PLOT_CONFIG } from "./plots.js";
import { escapeHtml } from "./html.js";

const DEBOUNCE_MS = 250;
const BAND = "rgba(46, 160, 90, 0.16)";
const BAND_LINE = "rgba(46, 140, 80, 0.55)";
const LONE_HALF_WIDTH = 10 ** 0.04;   // a band at a lone frequency: a box of +-0.04 decade around it
const GAIN_FLOOR = 1e-3;   // log-scale gain plot: smaller gains (e.g. exactly 0) sit on the floor
// modified-Sinacori ellipses (domain 1.3): [a, b in deg] per boundary
const ELLIPSES = {
  translation: { high: [0.4, 35], medium: [0.6, 60] },
  rotation: { high: [0.6, 35], medium: [0.8, 60] },
};

export class OmctTab {
  constructor(getState, { after = document.querySelector(".grid-fid") } = {}) {
    this.getState = getState;
    this.result = null;       // last answer drawn
    this.key = null;          // request key of that answer
    this.timer = null;
    this.inFlight = null;
    this.visible = false;
    this.requests = 0;
    this.build(after);
  }

  build(after) {
    const strip = document.createElement("nav");
    strip.className = "tabstrip";
    strip.setAttribute("role", "tablist");
    strip.innerHTML = `<button type="button" role="tab" id="tab-time" class="on" aria-selected="true">Time histories</button>` +
      `<button type="button" role="tab" id="tab-omct" aria-selected="false">OMCT</button>`;
    const sec = document.createElement("section");
    sec.className = "card omct-card";
    sec.id = "omct-panel";
    sec.hidden = true;
    sec.innerHTML = `
      <h2>Objective Motion Cueing Test <span class="sub legend"><i class="l-a"></i>set A <i class="l-b"></i>set B
        · × non-linear point (a limit acted) · shaded: criterion band</span></h2>
      <div class="omct-controls">
        <label>Criteria <select id="omct-criteria" aria-label="OMCT criteria"><option value="">none</option></select></label>
        <label>Rotational tests <select id="omct-rot" aria-label="Rotational input">
          <option value="trim">specific force at trim</option>
          <option value="gravity">with the attitude's gravity</option></select></label>
        <label class="check"><input type="checkbox" id="omct-pure"> pure filter</label>
        <span class="omct-status mono" id="omct-status">–</span>
      </div>
      <div class="hint" id="omct-note">Ten tests at twelve frequencies (0.1–15.85 rad/s), each a run of the real drive.
        Gains: tests 1–6 ratios, 7–8 g/rad, 9–10 rad/g; phase in degrees (lead positive), unwrapped.</div>
      <div class="hint omct-warn" id="omct-crit-note" hidden></div>
      <div id="omct-bode" class="plot omct-bode"></div>
      <h2>K and P at 1 rad/s <span class="sub">(tests 1–6 on the modified-Sinacori chart)</span></h2>
      <div id="omct-kp" class="plot omct-kp"></div>`;
    after.after(strip);
    strip.after(sec);
    this.strip = strip;
    this.sec = sec;
    this.bodeEl = sec.querySelector("#omct-bode");
    this.kpEl = sec.querySelector("#omct-kp");
    strip.querySelector("#tab-time").addEventListener("click", () => this.show(false));
    strip.querySelector("#tab-omct").addEventListener("click", () => this.show(true));
    for (const id of ["omct-criteria", "omct-rot", "omct-pure"]) {
      sec.querySelector(`#${id}`).addEventListener("change", () => this.changed(0));
    }
    api.get("api/omct/criteria").then((d) => {
      this.criteria = d.shipped;
      sec.querySelector("#omct-criteria").insertAdjacentHTML("beforeend", d.shipped.map((c) =>
        `<option value="${escapeHtml(c.name)}">${escapeHtml(c.name)}${c.illustrative ? " (illustration, not ICAO)" : ""}</option>`).join(""));
    }).catch(() => {});
  }

  /** The panels the OMCT tab replaces: every main section after the tab strip except its own. */
  otherPanels() {
    const out = [];
    for (let el = this.sec.nextElementSibling; el; el = el.nextElementSibling) out.push(el);
    return out;
  }

  show(on) {
    this.visible = on;
    this.strip.querySelector("#tab-time").classList.toggle("on", !on);
    this.strip.querySelector("#tab-omct").classList.toggle("on", on);
    this.strip.querySelector("#tab-time").setAttribute("aria-selected", String(!on));
    this.strip.querySelector("#tab-omct").setAttribute("aria-selected", String(on));
    this.sec.hidden = !on;
    for (const el of this.otherPanels()) el.classList.toggle("omct-hidden", on);
    if (on) {
      if (this.result) { Plotly.Plots.resize(this.bodeEl); Plotly.Plots.resize(this.kpEl); }
      this.changed(0);
    } else {
      window.dispatchEvent(new Event("resize"));   // the time plots were hidden: let plotly re-measure them
    }
  }

  body() {
    const s = this.getState();
    if (!s || !s.a) return null;
    const crit = this.sec.querySelector("#omct-criteria").value;
    return {
      params: s.a, compare: s.b ?? null, simulator: s.sim, criteria: crit || null,
      pure_filter: this.sec.querySelector("#omct-pure").checked,
      rotational_input: this.sec.querySelector("#omct-rot").value,
    };
  }

  /** Something the OMCT depends on may have changed: recompute (debounced) if the tab is shown. */
  changed(delay = DEBOUNCE_MS) {
    if (!this.visible) return;
    clearTimeout(this.timer);
    this.timer = setTimeout(() => this.run(), delay);
  }

  async run() {
    const body = this.body();
    if (!body) return;
    const key = JSON.stringify(body);
    if (key === this.key) return;
    if (this.inFlight) { this.inFlight.abort(); }
    const ctrl = new AbortController();
    this.inFlight = ctrl;
    const status = this.sec.querySelector("#omct-status");
    status.textContent = "computing…";
    const t0 = performance.now();
    let d;
    try {
      d = await api.request("api/omct", { method: "POST", json: body, signal: ctrl.signal });
    } catch (e) {
      if (e.name !== "AbortError") status.textContent = `OMCT failed: ${e.detail ?? e.message}`;
      return;
    } finally {
      if (this.inFlight === ctrl) this.inFlight = null;
    }
    this.requests += 1;
    this.key = key;
    this.result = d;
    const t1 = performance.now();
    await this.draw();
    const nl = (tests) => tests.reduce((n, t) => n + t.nonlinear.filter(Boolean).length, 0);
    status.textContent = `${(t1 - t0).toFixed(0)} ms · non-linear points: A ${nl(d.tests)}` +
      (d.compare ? `, B ${nl(d.compare.tests)}` : "");
    this.sec.dataset.drawn = String(this.requests);
  }

  names() {
    return this.getState()?.names ?? { a: "A", b: "B" };
  }

  async draw() {
    const d = this.result;
    if (!d) return;
    const figs = this.figures(d);
    const note = this.sec.querySelector("#omct-crit-note");
    note.hidden = !d.criteria;
    if (d.criteria) {
      note.textContent = `Criteria "${d.criteria.name}"${d.criteria.illustrative ? " — an invented illustration of the file format, not an ICAO or published boundary" : ""}. ` +
        "Phase bands are compared modulo 360°, so each is drawn shifted by whole turns to where the curve sits.";
    }
    await Plotly.react(this.bodeEl, figs.bode.data, figs.bode.layout, PLOT_CONFIG);
    await Plotly.react(this.kpEl, figs.kp.data, figs.kp.layout, PLOT_CONFIG);
  }

  /** Figures ({data, layout}) for the page and the HTML report; computes the OMCT if needed. */
  async reportFigures() {
    if (!this.result) {
      const body = this.body();
      if (!body) return null;
      try { this.result = await api.request("api/omct", { method: "POST", json: body }); } catch { return null; }
      this.key = JSON.stringify(body);
    }
    return { ...this.figures(this.result), result: this.result };
  }

  figures(d) {
    return { bode: bodeFigure(d, this.names()), kp: kpFigure(d, this.names()) };
  }
}

// ------------------------------------------------------------------------------ figures

const COLS = 5;

function refs(i) {
  return i === 1 ? { x: "x", y: "y", xl: "xaxis", yl: "yaxis" } : { x: `x${i}`, y: `y${i}`, xl: `xaxis${i}`, yl: `yaxis${i}` };
}

/** The polygon of a band over consecutive band points (a narrow box around a lone point). */
function bandShape(run, lo, hi) {
  if (run.length === 1) {
    const w = run[0].frequency_rad_s;
    return { x: [w / LONE_HALF_WIDTH, w, w * LONE_HALF_WIDTH, w * LONE_HALF_WIDTH, w, w / LONE_HALF_WIDTH],
             y: [lo[0], lo[0], lo[0], hi[0], hi[0], hi[0]] };
  }
  const f = run.map((p) => p.frequency_rad_s);
  return { x: [...f, ...f.slice().reverse()], y: [...lo, ...hi.slice().reverse()] };
}

function bandTrace(shape, r, name, extra = {}) {
  return {
    type: "scatter", mode: "lines", ...shape, fill: "toself", fillcolor: BAND, line: { color: BAND_LINE, width: 0.8 },
    hoverinfo: "skip", xaxis: r.x, yaxis: r.y, name, meta: "criterion-band", ...extra,
  };
}

function gainBandTraces(points, r) {
  const pts = points.filter((p) => p.gain);
  if (!pts.length) return [];
  return [bandTrace(bandShape(pts, pts.map((p) => Math.max(p.gain.lower, GAIN_FLOOR)), pts.map((p) => p.gain.upper)),
                    r, "criterion")];
}

// Phase bands are compared modulo 360 deg (motioncore.omct._in_band: in band when some phase + 360 n
// lies in [lower, upper]), while the curves are unwrapped and may sit whole turns away from the
// band's literal values. So each band point is drawn shifted by 360 n to the copy nearest to where a
// curve (A, and B where it needs another turn) sits at that frequency: an in-band point then lies
// inside its shaded band and an out-of-band point outside every band drawn at its frequency.
// Consecutive band points with the same shift form one polygon; a lone point is a narrow box.

/** The n of the band copy [lo + 360 n, hi + 360 n] nearest to phase ph (containing it when in band). */
export function phaseShift(lo, hi, ph) {
  const n0 = Math.ceil((ph - hi) / 360);   // smallest n with hi + 360 n >= ph
  const dist = (n) => Math.max(0, lo + 360 * n - ph, ph - hi - 360 * n);
  return dist(n0 - 1) < dist(n0) ? n0 - 1 : n0;
}

function phaseAt(curve, w) {
  const k = curve.frequencies_rad_s.findIndex((f) => Math.abs(f / w - 1) < 0.01);
  return k < 0 ? null : curve.phase_deg[k];
}

function phaseBandTraces(points, r, curves) {
  const pts = points.filter((p) => p.phase_deg);
  // shift(s) needed per band point: one per curve sitting on a different turn
  const shifts = pts.map((p) => {
    const need = new Set();
    for (const c of curves) {
      const ph = phaseAt(c, p.frequency_rad_s);
      if (ph !== null) need.add(phaseShift(p.phase_deg.lower, p.phase_deg.upper, ph));
    }
    return need.size ? need : new Set([0]);
  });
  const all = [...new Set(shifts.flatMap((s) => [...s]))].sort((a, b) => a - b);
  const out = [];
  for (const n of all) {
    let run = [];
    const flush = () => {
      if (!run.length) return;
      const lo = run.map((p) => p.phase_deg.lower + 360 * n), hi = run.map((p) => p.phase_deg.upper + 360 * n);
      out.push(bandTrace(bandShape(run, lo, hi), r, n ? `criterion (phase ${n > 0 ? "+" : ""}${360 * n}°)` : "criterion"));
      run = [];
    };
    pts.forEach((p, i) => { if (shifts[i].has(n)) run.push(p); else flush(); });
    flush();
  }
  return out;
}

function setTraces(t, color, hollow, r, rp, label, tag) {
  const sym = (k, base) => (t.nonlinear[k] ? "x" : base);
  const g = t.gain.map((v) => Math.max(v, GAIN_FLOOR));
  const hov = (what) => t.frequencies_rad_s.map((w, k) =>
    `${label} · test ${t.number} ${t.name}<br>ω ${w.toFixed(3)} rad/s · ${what}` +
    (t.nonlinear[k] ? `<br>non-linear: ${t.nonlinear_reasons[k].join(", ")}` : "") +
    (t.in_band && t.in_band[k] !== null ? `<br>${t.in_band[k] ? "in band" : "OUT of band"}` : ""));
  const common = { type: "scatter", mode: "lines+markers", x: t.frequencies_rad_s, hoverinfo: "text", name: label, meta: `set-${tag}` };
  const marker = (base) => ({
    color, size: t.nonlinear.map((n) => (n ? 9 : 5)), symbol: t.nonlinear.map((_, k) => sym(k, base)),
    line: { color, width: 1.2 },
  });
  return [
    { ...common, y: g, xaxis: r.x, yaxis: r.y, line: { color, width: 1.5, dash: hollow ? "dot" : "solid" },
      marker: marker(hollow ? "circle-open" : "circle"),
      hovertext: hov("gain").map((h, k) => `${h}<br>gain ${t.gain[k].toPrecision(4)} ${t.gain_unit}`) },
    { ...common, y: t.phase_deg, xaxis: rp.x, yaxis: rp.y, line: { color, width: 1.5, dash: hollow ? "dot" : "solid" },
      marker: marker(hollow ? "circle-open" : "circle"),
      hovertext: hov("phase").map((h, k) => `${h}<br>phase ${t.phase_deg[k].toFixed(1)}°`) },
  ];
}

export function bodeFigure(d, names = { a: "A", b: "B" }) {
  const layout = {
    margin: { l: 46, r: 8, t: 24, b: 34 }, paper_bgcolor: "#ffffff", plot_bgcolor: "#ffffff",
    showlegend: false, hovermode: "closest", font: { size: 10.5, color: "#233042" }, annotations: [],
  };
  const data = [];
  const gapX = 0.045, w = (1 - gapX * (COLS - 1)) / COLS;
  // two groups of rows (tests 1-5, 6-10), each a gain row (taller) above a phase row
  const gh = 0.265, ph = 0.165, gap = 0.014, groupGap = 0.1;
  const bands = d.criteria?.bands ?? {};
  d.tests.forEach((t, idx) => {
    const col = idx % COLS, grp = Math.floor(idx / COLS);
    const top = 1 - grp * (gh + gap + ph + groupGap);
    const x0 = col * (w + gapX), x1 = x0 + w;
    const ig = 2 * idx + 1, ip = 2 * idx + 2;
    const r = refs(ig), rp = refs(ip);
    const xa = { type: "log", domain: [x0, x1], gridcolor: "#eef1f5", ticks: "outside", ticklen: 2,
                 range: [-1.05, 1.25], tickvals: [0.1, 1, 10], ticktext: ["0.1", "1", "10"] };
    layout[r.xl] = { ...xa, anchor: r.y, showticklabels: false };
    layout[rp.xl] = { ...xa, anchor: rp.y, matches: r.x, title: { text: "ω [rad/s]", standoff: 2, font: { size: 10 } } };
    layout[r.yl] = { type: "log", domain: [top - gh, top], anchor: r.x, gridcolor: "#eef1f5", ticks: "outside",
                     ticklen: 2, exponentformat: "power", title: { text: t.gain_unit, standoff: 2, font: { size: 9.5 } } };
    layout[rp.yl] = { domain: [top - gh - gap - ph, top - gh - gap], anchor: rp.x, gridcolor: "#eef1f5",
                      ticks: "outside", ticklen: 2, zerolinecolor: "#c9d1db", title: { text: "deg", standoff: 2, font: { size: 9.5 } } };
    const pts = bands[String(t.number)] ?? [];
    const tb = d.compare?.tests?.[idx];
    data.push(...gainBandTraces(pts, r), ...phaseBandTraces(pts, rp, tb ? [t, tb] : [t]));
    data.push(...setTraces(t, COLORS.a, false, r, rp, names.a, "a"));
    if (tb) data.push(...setTraces(tb, COLORS.b, true, r, rp, names.b, "b"));
    const inb = (tt) => (tt.in_band ? tt.in_band.filter((v) => v !== null) : []);
    const ia = inb(t), ib = tb ? inb(tb) : [];
    const score = ia.length ? ` · in band A ${ia.filter(Boolean).length}/${ia.length}` +
      (tb ? `, B ${ib.filter(Boolean).length}/${ib.length}` : "") : "";
    layout.annotations.push({
      text: `<b>${t.number}</b> ${escapeHtml(t.name)}<span style="font-size:9.5px">${score}</span>`,
      xref: `${r.x} domain`, yref: `${r.y} domain`, x: 0, y: 1.01, xanchor: "left", yanchor: "bottom",
      showarrow: false, font: { size: 11 },
    });
  });
  return { data, layout };
}

function arc(a, b) {
  const P = [], K = [];
  for (let i = 0; i <= 60; i += 1) {
    const p = (b * i) / 60;
    P.push(p);
    K.push(1 - a * Math.sqrt(Math.max(0, 1 - (p / b) ** 2)));
  }
  return { P, K };
}

const P_MIN = -20, P_MAX = 100, K_MAX = 1.15;

export function kpFigure(d, names = { a: "A", b: "B" }) {
  const layout = {
    margin: { l: 50, r: 10, t: 26, b: 40 }, paper_bgcolor: "#ffffff", plot_bgcolor: "#ffffff",
    showlegend: false, hovermode: "closest", font: { size: 10.5, color: "#233042" }, annotations: [],
  };
  const data = [];
  ["translation", "rotation"].forEach((kind, i) => {
    const r = refs(i + 1);
    layout[r.xl] = { domain: i === 0 ? [0, 0.46] : [0.54, 1], anchor: r.y, range: [P_MIN - 3, P_MAX + 3], gridcolor: "#eef1f5",
                     title: { text: "P: phase lead at 1 rad/s [deg]", standoff: 4 }, zeroline: false };
    layout[r.yl] = { domain: [0, 1], anchor: r.x, range: [0, K_MAX + 0.03], gridcolor: "#eef1f5",
                     title: { text: "K: gain at 1 rad/s", standoff: 4 } };
    for (const [level, fill] of [["medium", "rgba(240, 200, 60, 0.16)"], ["high", "rgba(60, 170, 90, 0.18)"]]) {
      const [a, b] = ELLIPSES[kind][level];
      const { P, K } = arc(a, b);
      data.push({ type: "scatter", mode: "lines", x: [0, ...P, 0], y: [1, ...K, 1], fill: "toself", fillcolor: fill,
                  line: { color: "#8a96a5", width: 1 }, hoverinfo: "skip", xaxis: r.x, yaxis: r.y });
    }
    layout.annotations.push({ text: `<b>${kind}</b> (tests ${kind === "translation" ? "4–6" : "1–3"})`, xref: `${r.x} domain`,
                              yref: `${r.y} domain`, x: 0, y: 1.01, xanchor: "left", yanchor: "bottom", showarrow: false });
    layout.annotations.push({ text: "high", x: 4, y: 0.9, xref: r.x, yref: r.y, showarrow: false, font: { size: 9.5, color: "#2d6b3c" } });
    layout.annotations.push({ text: "medium", x: 40, y: 0.97, xref: r.x, yref: r.y, showarrow: false, font: { size: 9.5, color: "#7a6210" } });
    const sel = (tests) => tests.filter((t) => t.kp && (kind === "translation" ? t.number >= 4 : t.number <= 3));
    for (const [tests, color, hollow, label, tag] of [[d.tests, COLORS.a, false, names.a, "a"],
                                                     [d.compare?.tests ?? [], COLORS.b, true, names.b, "b"]]) {
      // points off the chart (P < P_MIN or > P_MAX, K > K_MAX) sit on its edge as an arrow, labelled
      // with their true value; tests at the same point share one label
      const groups = new Map();
      for (const t of sel(tests)) {
        const key = `${t.kp.K.toFixed(3)}|${t.kp.P.toFixed(1)}`;
        if (!groups.has(key)) groups.set(key, []);
        groups.get(key).push(t);
      }
      const pts = [...groups.values()].map((ts) => {
        const { K, P } = ts[0].kp;
        const x = Math.min(Math.max(P, P_MIN), P_MAX), y = Math.min(K, K_MAX);
        const off = x !== P || y !== K;
        const nm = ts.map((t) => t.name).join(", ");
        return { x, y, off, sym: off ? (P < P_MIN ? "triangle-left" : P > P_MAX ? "triangle-right" : "triangle-up") : "circle",
                 text: off ? `${nm} (P ${P.toFixed(0)}°, K ${K.toFixed(2)})` : nm,
                 hover: ts.map((t) => `${label} · ${t.name}: K ${t.kp.K.toFixed(3)}, P ${t.kp.P.toFixed(1)}° (${t.kp.fidelity})`).join("<br>") };
      });
      if (!pts.length) continue;
      data.push({
        type: "scatter", mode: "markers+text", x: pts.map((q) => q.x), y: pts.map((q) => q.y),
        text: pts.map((q) => q.text), textposition: pts.map((q) => (q.x > 70 ? (hollow ? "bottom left" : "top left") : (hollow ? "bottom right" : "top right"))),
        textfont: { size: 9.5, color },
        marker: { color, size: 9, symbol: pts.map((q) => (hollow && !q.off ? "circle-open" : hollow ? `${q.sym}-open` : q.sym)),
                  line: { color, width: 1.5 } },
        hovertext: pts.map((q) => q.hover), hoverinfo: "text", xaxis: r.x, yaxis: r.y, meta: `kp-${tag}`,
      });
    }
  });
  return { data, layout };
}
