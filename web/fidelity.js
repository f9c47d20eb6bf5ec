// Fidelity charts in (Omega, G) space (the paper's Figs. 2 and 7) with draggable set-A points.
//
// Regions come from GET /api/fidelity/regions: for each of "translation" / "rotation",
// "high" is the high/medium boundary curve and "medium" the medium/low one.  A point is
// "high" when it lies above/left of the high curve, "medium" when above/left of the medium
// curve only, "low" otherwise.  Dragging uses pointer events and our own pixel<->data
// mapping (fixed axis ranges), with Plotly.restyle for the live point position.

import { TRANSLATIONAL, ROTATIONAL } from "./units.js";

const Y_TOP = 1.04;
const HIT_PX = 14;
const COLORS = { a: "#1f5fbf", b: "#c8332b", high: "#d9efdc", medium: "#fbf0c9", low: "#f7dcda" };
const TEXTPOS = { a: ["top right", "bottom right", "top left"], b: ["bottom left", "top left", "bottom right"] };

function interp(xs, ys, x) {
  if (x <= xs[0]) return ys[0];
  for (let i = 1; i < xs.length; i++) {
    if (x <= xs[i]) {
      const t = (x - xs[i - 1]) / (xs[i] - xs[i - 1] || 1);
      return ys[i - 1] + t * (ys[i] - ys[i - 1]);
    }
  }
  return Infinity; // beyond the curve's end: no gain <= 1 is inside
}

/** "high" | "medium" | "low" for a (G, Omega) point, from the region curves. */
export function classify(regions, kind, gain, omega) {
  if (!regions || !regions[kind]) return null;
  for (const level of ["high", "medium"]) {
    const c = regions[kind][level];
    const wmax = Array.isArray(c.omega_max) ? c.omega_max[0] : c.omega_max;
    if (omega <= (wmax ?? c.omega[c.omega.length - 1]) && gain >= interp(c.omega, c.gain, omega) - 1e-12) return level;
  }
  return "low";
}

export function kindOf(axis) {
  return TRANSLATIONAL.includes(axis) ? "translation" : "rotation";
}

class FidelityChart {
  constructor(el, kind, onDrag) {
    this.el = el;
    this.kind = kind;
    this.axes = kind === "translation" ? TRANSLATIONAL : ROTATIONAL;
    this.onDrag = onDrag;
    this.regions = null;
    this.a = null;
    this.b = null;
    this.xmax = 1.5;
    this.drag = null;
    this.ready = false;
    el.addEventListener("pointerdown", (e) => this._down(e), true);
    el.addEventListener("pointermove", (e) => this._move(e), true);
    el.addEventListener("pointerup", (e) => this._up(e), true);
    el.addEventListener("pointercancel", (e) => this._up(e), true);
  }

  _regionTraces() {
    const r = this.regions[this.kind];
    const hi = r.high, md = r.medium;
    const hx = hi.omega, hy = hi.gain.map((g) => Math.min(g, 1));
    const mx = md.omega, my = md.gain.map((g) => Math.min(g, 1));
    const base = { type: "scatter", mode: "lines", hoverinfo: "skip", line: { width: 0 }, showlegend: false };
    return [
      { ...base, name: "medium", fill: "toself", fillcolor: COLORS.medium,
        x: [...mx, mx[mx.length - 1], hx[hx.length - 1], ...[...hx].reverse()],
        y: [...my, Y_TOP, Y_TOP, ...[...hy].reverse()] },
      { ...base, name: "high", fill: "toself", fillcolor: COLORS.high,
        x: [...hx, hx[hx.length - 1], 0], y: [...hy, Y_TOP, Y_TOP] },
      { ...base, name: "high/medium boundary", x: hx, y: hy, line: { color: "#3d8a4f", width: 1.5 } },
      { ...base, name: "medium/low boundary", x: mx, y: my, line: { color: "#b48a1c", width: 1.5 } },
    ];
  }

  _pointsTrace(set, which) {
    const xs = this.axes.map((a) => set.axes[a].washout);
    const ys = this.axes.map((a) => set.axes[a].gain);
    const isA = which === "a";
    return {
      type: "scatter", mode: "markers+text", name: isA ? "set A" : "set B", showlegend: false,
      x: xs, y: ys, text: this.axes, textposition: TEXTPOS[which], cliponaxis: false,
      textfont: { size: isA ? 11 : 10, color: isA ? "#173f7d" : "#a5463f" },
      marker: isA
        ? { size: 13, color: COLORS.a, line: { color: "#ffffff", width: 1.5 } }
        : { size: 12, color: "rgba(0,0,0,0)", line: { color: COLORS.b, width: 2 } },
      customdata: this.axes,
      hovertemplate: `%{customdata} (${isA ? "A" : "B"})<br>Ω = %{x:.3f} rad/s<br>G = %{y:.3f}<extra></extra>`,
    };
  }

  _xmaxFor() {
    let m = 1.5;
    for (const s of [this.a, this.b]) {
      if (!s) continue;
      for (const a of this.axes) m = Math.max(m, s.axes[a].washout * 1.1);
    }
    return Math.ceil(m * 4) / 4;
  }

  _layout() {
    const ann = (x, y, text) => ({ x, y, text, showarrow: false, font: { size: 11, color: "#55606e" }, xanchor: "left" });
    const hiEnd = this.regions[this.kind].high.omega.at(-1);
    return {
      margin: { l: 46, r: 14, t: 8, b: 40 },
      paper_bgcolor: "#ffffff", plot_bgcolor: COLORS.low,
      dragmode: false, hovermode: "closest", showlegend: false,
      xaxis: { range: [0, this.xmax], fixedrange: true, title: { text: "washout frequency Ω [rad/s]", standoff: 6 },
               gridcolor: "rgba(0,0,0,0.08)", zeroline: false, ticks: "outside", dtick: 0.25 },
      yaxis: { range: [0, Y_TOP], fixedrange: true, title: { text: "attenuation gain G", standoff: 4 },
               gridcolor: "rgba(0,0,0,0.08)", zeroline: false, ticks: "outside", dtick: 0.2 },
      annotations: [
        ann(0.03, 0.96, "high"),
        ann(Math.min(hiEnd + 0.03, this.xmax * 0.7), 0.96, "medium"),
        ann(this.xmax * 0.72, 0.3, "low"),
      ],
      shapes: [{ type: "line", x0: 0, x1: this.xmax, y0: 1, y1: 1, line: { color: "#666", width: 1, dash: "dot" } }],
      font: { size: 11, color: "#233042" },
    };
  }

  render() {
    if (!this.regions || !this.a) return Promise.resolve();
    this.xmax = this._xmaxFor();
    const data = [...this._regionTraces()];
    if (this.b) data.push(this._pointsTrace(this.b, "b"));
    data.push(this._pointsTrace(this.a, "a"));
    this.aIndex = data.length - 1;
    const p = Plotly.react(this.el, data, this._layout(), { displayModeBar: false, responsive: true });
    this.ready = true;
    return p;
  }

  /** Move set A's points without a full redraw (during a drag or a table edit). */
  moveA(set) {
    this.a = set;
    if (!this.ready) return this.render();
    const xs = this.axes.map((a) => set.axes[a].washout);
    const ys = this.axes.map((a) => set.axes[a].gain);
    if (xs.some((x) => x * 1.1 > this.xmax)) return this.render();
    return Plotly.restyle(this.el, { x: [xs], y: [ys] }, [this.aIndex]);
  }

  _frame() {
    const fl = this.el._fullLayout;
    if (!fl || !fl._size) return null;
    const rect = this.el.getBoundingClientRect();
    return { rect, s: fl._size };
  }

  _toData(e) {
    const f = this._frame();
    const px = e.clientX - f.rect.left - f.s.l, py = e.clientY - f.rect.top - f.s.t;
    return { x: (px / f.s.w) * this.xmax, y: (1 - py / f.s.h) * Y_TOP };
  }

  _hit(e) {
    const f = this._frame();
    if (!f || !this.a) return -1;
    let best = -1, bestD = HIT_PX;
    this.axes.forEach((ax, i) => {
      const px = f.rect.left + f.s.l + (this.a.axes[ax].washout / this.xmax) * f.s.w;
      const py = f.rect.top + f.s.t + (1 - this.a.axes[ax].gain / Y_TOP) * f.s.h;
      const d = Math.hypot(e.clientX - px, e.clientY - py);
      if (d < bestD) { bestD = d; best = i; }
    });
    return best;
  }

  _down(e) {
    if (e.button !== 0) return;
    const i = this._hit(e);
    if (i < 0) return;
    e.preventDefault();
    e.stopPropagation();
    this.drag = { axis: this.axes[i], id: e.pointerId };
    try { this.el.setPointerCapture(e.pointerId); } catch { /* synthetic pointers */ }
    this.el.classList.add("dragging");
    if (window.Plotly?.Fx) Plotly.Fx.unhover(this.el);
  }

  _value(e) {
    const d = this._toData(e);
    const omega = Math.min(Math.max(d.x, 0), this.xmax);
    const gain = Math.min(Math.max(d.y, 0.01), 1);
    return { gain: Math.round(gain * 1000) / 1000, omega: Math.round(omega * 1000) / 1000 };
  }

  _move(e) {
    if (!this.drag) {
      this.el.classList.toggle("grab", this._hit(e) >= 0);
      return;
    }
    e.preventDefault();
    e.stopPropagation();
    const v = this._value(e);
    this.onDrag(this.drag.axis, v.gain, v.omega, "move");
  }

  _up(e) {
    if (!this.drag) return;
    e.preventDefault();
    e.stopPropagation();
    const v = this._value(e);
    const axis = this.drag.axis;
    this.drag = null;
    this.el.classList.remove("dragging");
    this.onDrag(axis, v.gain, v.omega, "end");
  }
}

export class FidelityCharts {
  /** onDrag(axis, gain, omega, phase) with phase "move" during the drag and "end" on release. */
  constructor(elTranslation, elRotation, onDrag) {
    this.charts = [new FidelityChart(elTranslation, "translation", onDrag),
                   new FidelityChart(elRotation, "rotation", onDrag)];
    this.regions = null;
  }

  setRegions(regions) {
    this.regions = regions;
    for (const c of this.charts) c.regions = regions;
  }

  render(setA, setB) {
    return Promise.all(this.charts.map((c) => { c.a = setA; c.b = setB; return c.render(); }));
  }

  /** Move set A's points; with `axis`, only on the chart that shows it. */
  moveA(setA, axis = null) {
    return Promise.all(this.charts.map((c) => {
      if (axis && !c.axes.includes(axis)) { c.a = setA; return null; }
      return c.moveA(setA);
    }));
  }

  classify(axis, gain, omega) {
    return classify(this.regions, kindOf(axis), gain, omega);
  }
}
