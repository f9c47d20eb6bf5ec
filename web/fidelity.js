// Fidelity charts in (Omega, G) space (the paper's Figs. 2 and 7) with draggable set-A points.
//
// Regions come from GET /api/fidelity/regions?simulator=ID (the simulator's washout damping
// shapes them): for each of "translation" / "rotation", "high" is the high/medium boundary
// curve and "medium" the medium/low one.  The classes shown in the table come from the server's
// /api/drive answer; classify() here (same curves) only fills the gap while a drag is waiting.
//
// The charts survive any set:
// - fixed axis ranges (X_MAX, G_MAX) that cover the regions; a point beyond them is drawn at the
//   edge as an arrow marker, its label carrying its value (e.g. "surge Ω 3.40 →");
// - point labels are plotly annotations placed by labelLayout(): for each point the first
//   candidate offset whose box stays inside the plot area and overlaps no other label or marker,
//   with a leader line when it sits away from its point;
// - hit-testing only ever grabs set A: the nearest set-A point within HIT_PX, and never when a
//   set-B marker is nearer to the pointer; the point keeps its offset to the pointer (no jump).

import { TRANSLATIONAL, ROTATIONAL } from "./units.js";

export const X_MAX = 2.0;        // rad/s: points beyond are drawn here, as arrows
export const G_MAX = 1.05;       // likewise for G (above 1 only with allow_gain_above_one)
const X_MIN = -0.05;             // a little room around the edges so a marker there stays inside
const X_HI = X_MAX + 0.06;
const G_MIN = -0.03;
const G_HI = G_MAX + 0.04;
const HIT_PX = 14;
const MARKER_R = 7;
const COLORS = { a: "#1f5fbf", b: "#c8332b", high: "#d9efdc", medium: "#fbf0c9", low: "#f7dcda" };
const LABEL_FONT = 11;
const LABEL_H = 15;
const CHAR_W = 6.3;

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

/** Where a (G, Omega) point is drawn: clamped into the ranges, with the overflow directions. */
export function placed(gain, omega) {
  const over = { right: omega > X_MAX, top: gain > G_MAX, bottom: gain < 0 };
  return {
    x: Math.min(Math.max(omega, 0), X_MAX), y: Math.min(Math.max(gain, 0), G_MAX), over,
    out: over.right || over.top || over.bottom,
  };
}

function fmt2(v) { return Math.abs(v) >= 10 ? v.toFixed(1) : v.toFixed(2); }

/** Label text of a point; out-of-range points carry their value and an arrow. */
function labelText(axis, gain, omega, p) {
  if (!p.out) return axis;
  const parts = [];
  if (p.over.right) parts.push(`Ω ${fmt2(omega)} →`);
  if (p.over.top) parts.push(`G ${fmt2(gain)} ↑`);
  if (p.over.bottom) parts.push(`G ${fmt2(gain)} ↓`);
  return `${axis} ${parts.join(" ")}`;
}

const overlap = (a, b) => a.x0 < b.x1 && b.x0 < a.x1 && a.y0 < b.y1 && b.y0 < a.y1;

// candidate label offsets (px, text-box centre relative to the point), nearest first
const CANDIDATES = (() => {
  const out = [];
  for (const r of [16, 26, 40, 56]) {
    for (const [dx, dy] of [[1, -1], [1, 1], [-1, -1], [-1, 1], [0, -1], [0, 1], [1, 0], [-1, 0]]) {
      out.push([dx * (r + (dx ? 10 : 0)), dy * r * 0.8]);
    }
  }
  return out;
})();

/**
 * Label boxes for points in pixel space: [{px, py, w, h, ...}] -> [{dx, dy, box, leader}] with
 * every box inside [0, W] x [0, H], not over another label or any marker.
 */
export function labelLayout(points, W, H, fixed = []) {
  const markers = points.map((p) => ({ x0: p.px - MARKER_R, x1: p.px + MARKER_R, y0: p.py - MARKER_R, y1: p.py + MARKER_R }));
  const taken = [...fixed];
  return points.map((p, i) => {
    let best = null;
    for (const [dx, dy] of CANDIDATES) {
      const cx = p.px + dx, cy = p.py + dy;
      const box = { x0: cx - p.w / 2, x1: cx + p.w / 2, y0: cy - p.h / 2, y1: cy + p.h / 2 };
      if (box.x0 < 1 || box.y0 < 1 || box.x1 > W - 1 || box.y1 > H - 1) continue;
      if (taken.some((b) => overlap(b, box)) || markers.some((m) => overlap(m, box))) continue;
      best = { dx, dy, box };
      break;
    }
    if (!best) {
      // nothing free: the nearest in-area spot (clamped), so it never clips
      const cx = Math.min(Math.max(p.px + 18, p.w / 2 + 1), W - p.w / 2 - 1);
      const cy = Math.min(Math.max(p.py - 16, p.h / 2 + 1), H - p.h / 2 - 1);
      best = { dx: cx - p.px, dy: cy - p.py, box: { x0: cx - p.w / 2, x1: cx + p.w / 2, y0: cy - p.h / 2, y1: cy + p.h / 2 } };
    }
    best.leader = Math.hypot(best.dx, best.dy) > 24;
    taken.push(best.box);
    return best;
  });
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
        y: [...my, G_HI, G_HI, ...[...hy].reverse()] },
      { ...base, name: "high", fill: "toself", fillcolor: COLORS.high,
        x: [...hx, hx[hx.length - 1], X_MIN, X_MIN], y: [...hy, G_HI, G_HI, hy[0]] },
      { ...base, name: "high/medium boundary", x: hx, y: hy, line: { color: "#3d8a4f", width: 1.5 } },
      { ...base, name: "medium/low boundary", x: mx, y: my, line: { color: "#b48a1c", width: 1.5 } },
    ];
  }

  _points(set) {
    return this.axes.map((a) => {
      const g = set.axes[a].gain, w = set.axes[a].washout;
      const p = placed(g, w);
      return { axis: a, gain: g, omega: w, ...p, text: labelText(a, g, w, p) };
    });
  }

  _symbol(p, isA) {
    if (!p.out) return isA ? "circle" : "circle-open";
    const s = p.over.right ? "triangle-right" : p.over.top ? "triangle-up" : "triangle-down";
    return isA ? s : `${s}-open`;
  }

  _pointsTrace(set, which) {
    const pts = this._points(set);
    const isA = which === "a";
    return {
      type: "scatter", mode: "markers", name: isA ? "set A" : "set B", showlegend: false,
      x: pts.map((p) => p.x), y: pts.map((p) => p.y), cliponaxis: false,
      marker: isA
        ? { size: 13, color: COLORS.a, line: { color: "#ffffff", width: 1.5 }, symbol: pts.map((p) => this._symbol(p, true)) }
        : { size: 12, color: COLORS.b, line: { color: COLORS.b, width: 2 }, symbol: pts.map((p) => this._symbol(p, false)) },
      customdata: pts.map((p) => [p.axis, p.omega, p.gain]),
      hovertemplate: `%{customdata[0]} (${isA ? "A" : "B"})<br>Ω = %{customdata[1]:.3f} rad/s<br>G = %{customdata[2]:.3f}<extra></extra>`,
    };
  }

  /** Plot-area size in px: from plotly once drawn, else estimated from the element. */
  _area() {
    const s = this.el._fullLayout?._size;
    if (s) return { w: s.w, h: s.h };
    const m = this._margin();
    return { w: Math.max(50, this.el.clientWidth - m.l - m.r), h: Math.max(50, this.el.clientHeight - m.t - m.b) };
  }

  _margin() { return { l: 48, r: 14, t: 10, b: 42 }; }

  _toPx(x, y, area) {
    return { px: ((x - X_MIN) / (X_HI - X_MIN)) * area.w, py: (1 - (y - G_MIN) / (G_HI - G_MIN)) * area.h };
  }

  /** The label annotations of both sets (A first: it is the one being edited). */
  _labels() {
    const area = this._area();
    const items = [];
    for (const [set, which] of [[this.a, "a"], [this.b, "b"]]) {
      if (!set) continue;
      for (const p of this._points(set)) {
        const { px, py } = this._toPx(p.x, p.y, area);
        const text = which === "b" ? `${p.text} (B)` : p.text;
        items.push({ ...p, which, text, px, py, w: text.length * CHAR_W + 6, h: LABEL_H });
      }
    }
    // the region names ("high", "medium", "low") are obstacles too
    const fixed = this._regionNames().map(([x, y, text]) => {
      const { px, py } = this._toPx(x, y, area);
      return { x0: px, x1: px + text.length * CHAR_W + 4, y0: py - LABEL_H / 2, y1: py + LABEL_H / 2 };
    });
    const lay = labelLayout(items, area.w, area.h, fixed);
    this.labelBoxes = lay.map((l, i) => ({ ...l.box, which: items[i].which, axis: items[i].axis }));
    return items.map((it, i) => {
      const l = lay[i];
      const isA = it.which === "a";
      // a label next to its point is a shifted text (no arrow to lay out: cheaper to redraw
      // during a drag); one set away gets a leader line from the point
      const place = l.leader
        ? { showarrow: true, arrowhead: 0, arrowwidth: 1, arrowcolor: isA ? "#5d7fb5" : "#c07a74",
            ax: l.dx, ay: l.dy, standoff: MARKER_R - 1 }
        : { showarrow: false, xshift: l.dx, yshift: -l.dy };
      return {
        x: it.x, y: it.y, xref: "x", yref: "y", text: it.text, ...place, xanchor: "center", yanchor: "middle",
        font: { size: LABEL_FONT, color: isA ? "#173f7d" : "#9c3b34" },
        bgcolor: "rgba(255,255,255,0.72)", borderpad: 1, captureevents: false,
        name: `label-${it.which}-${it.axis}`,
      };
    });
  }

  /** [x, y, text] of the region names, along the bottom of the chart. */
  _regionNames() {
    const hiEnd = this.regions[this.kind].high.omega.at(-1);
    const mdEnd = this.regions[this.kind].medium.omega.at(-1);
    return [[0.0, 0.02, "high"], [hiEnd + 0.02, 0.02, "medium"], [mdEnd + 0.1, 0.02, "low"]];
  }

  _layout() {
    const ann = ([x, y, text]) => ({ x, y, text, showarrow: false, font: { size: 11, color: "#55606e" }, xanchor: "left",
                                     name: "region" });
    return {
      margin: this._margin(),
      paper_bgcolor: "#ffffff", plot_bgcolor: COLORS.low,
      dragmode: false, hovermode: "closest", showlegend: false,
      xaxis: { range: [X_MIN, X_HI], fixedrange: true, title: { text: "washout frequency Ω [rad/s]", standoff: 6 },
               gridcolor: "rgba(0,0,0,0.08)", zeroline: false, ticks: "outside", tick0: 0, dtick: 0.25,
               tickangle: 0, tickformat: ".2f", automargin: false },
      yaxis: { range: [G_MIN, G_HI], fixedrange: true, title: { text: "attenuation gain G", standoff: 4 },
               gridcolor: "rgba(0,0,0,0.08)", zeroline: false, ticks: "outside", tick0: 0, dtick: 0.2,
               tickangle: 0, automargin: false },
      annotations: [...this._regionNames().map(ann), ...this._labels()],
      shapes: [{ type: "line", x0: X_MIN, x1: X_HI, y0: 1, y1: 1, line: { color: "#666", width: 1, dash: "dot" } }],
      font: { size: 11, color: "#233042" },
    };
  }

  _axesOf(set) {
    return Object.fromEntries(this.axes.map((a) => [a, { gain: set.axes[a].gain, washout: set.axes[a].washout }]));
  }

  render() {
    if (!this.regions || !this.a) return Promise.resolve();
    this.shownA = this._axesOf(this.a);
    const data = [...this._regionTraces()];
    if (this.b) data.push(this._pointsTrace(this.b, "b"));
    data.push(this._pointsTrace(this.a, "a"));
    this.aIndex = data.length - 1;
    this.bIndex = this.b ? data.length - 2 : -1;
    const first = !this.ready;
    const p = Plotly.react(this.el, data, this._layout(), { displayModeBar: false, responsive: true });
    this.ready = true;
    // the first layout used an estimated plot size: lay the labels out again on the real one
    return first ? p.then(() => Plotly.relayout(this.el, { annotations: this._layout().annotations })) : p;
  }

  /** Move set A's points (and their labels) without a full redraw. */
  moveA(set) {
    const shown = this.shownA;
    this.a = set;
    if (!this.ready) return this.render();
    // a release where the drag's last move is drawn already: nothing to redraw
    if (shown && this.axes.every((a) => shown[a].gain === set.axes[a].gain && shown[a].washout === set.axes[a].washout)) {
      return Promise.resolve();
    }
    this.shownA = this._axesOf(set);
    const tr = this._pointsTrace(set, "a");
    return Plotly.update(this.el, { x: [tr.x], y: [tr.y], "marker.symbol": [tr.marker.symbol], customdata: [tr.customdata] },
                         { annotations: this._layout().annotations }, [this.aIndex]);
  }

  _frame() {
    const fl = this.el._fullLayout;
    if (!fl || !fl._size) return null;
    const rect = this.el.getBoundingClientRect();
    return { rect, s: fl._size };
  }

  _toData(clientX, clientY) {
    const f = this._frame();
    const px = clientX - f.rect.left - f.s.l, py = clientY - f.rect.top - f.s.t;
    return { x: X_MIN + (px / f.s.w) * (X_HI - X_MIN), y: G_MIN + (1 - py / f.s.h) * (G_HI - G_MIN) };
  }

  _screen(set, axis, f) {
    const p = placed(set.axes[axis].gain, set.axes[axis].washout);
    const q = this._toPx(p.x, p.y, f.s);
    return { x: f.rect.left + f.s.l + q.px, y: f.rect.top + f.s.t + q.py };
  }

  /** Index of the set-A point under the pointer, or -1 (never a set-B point). */
  _hit(e) {
    const f = this._frame();
    if (!f || !this.a) return -1;
    let best = -1, bestD = HIT_PX;
    this.axes.forEach((ax, i) => {
      const s = this._screen(this.a, ax, f);
      const d = Math.hypot(e.clientX - s.x, e.clientY - s.y);
      if (d < bestD) { bestD = d; best = i; }
    });
    if (best < 0 || !this.b) return best;
    // a set-B marker nearer to the pointer than the A point wins: nothing is grabbed
    const nearB = Math.min(...this.axes.map((ax) => {
      const s = this._screen(this.b, ax, f);
      return Math.hypot(e.clientX - s.x, e.clientY - s.y);
    }));
    return nearB < bestD && bestD > 4 ? -1 : best;
  }

  _down(e) {
    if (e.button !== 0) return;
    const i = this._hit(e);
    if (i < 0) return;
    e.preventDefault();
    e.stopPropagation();
    const f = this._frame();
    const s = this._screen(this.a, this.axes[i], f);
    this.drag = { axis: this.axes[i], id: e.pointerId, dx: s.x - e.clientX, dy: s.y - e.clientY };
    try { this.el.setPointerCapture(e.pointerId); } catch { /* synthetic pointers */ }
    this.el.classList.add("dragging");
    if (window.Plotly?.Fx) Plotly.Fx.unhover(this.el);
  }

  _value(e) {
    const d = this._toData(e.clientX + this.drag.dx, e.clientY + this.drag.dy);
    const omega = Math.min(Math.max(d.x, 0), X_MAX);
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
    this.onDrag(this.drag.axis, v.gain, v.omega, "move", e.timeStamp);
  }

  _up(e) {
    if (!this.drag) return;
    e.preventDefault();
    e.stopPropagation();
    const v = this._value(e);
    const axis = this.drag.axis;
    this.drag = null;
    this.el.classList.remove("dragging");
    this.onDrag(axis, v.gain, v.omega, "end", e.timeStamp);
  }
}

export class FidelityCharts {
  /** onDrag(axis, gain, omega, phase, eventTime) with phase "move" during the drag and "end" on
   *  release; eventTime is the pointer event's timeStamp (performance.now() clock). */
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
    this.wantA = setA;
    return Promise.all(this.charts.map((c) => { c.a = setA; c.b = setB; c.wantMove = false; return c.render(); }));
  }

  /** Move set A's points; with `axis`, only on the chart that shows it.  Moves are drawn once
   *  per animation frame, the latest set winning (a drag's pointer moves come faster than a
   *  chart redraws); the promise resolves when the chart shows `setA`. */
  moveA(setA, axis = null) {
    for (const c of this.charts) {
      if (!axis || c.axes.includes(axis)) c.wantMove = true;
      else c.a = setA;
    }
    this.wantA = setA;
    if (!this.frame) {
      this.frame = new Promise((resolve) => requestAnimationFrame(() => {
        this.frame = null;
        const set = this.wantA;
        resolve(Promise.all(this.charts.map((c) => {
          if (!c.wantMove) { c.a = set; return null; }
          c.wantMove = false;
          return c.moveA(set);
        })));
      }));
    }
    return this.frame;
  }

  /** A set-A point is being dragged. */
  get dragging() { return this.charts.some((c) => c.drag !== null); }

  classify(axis, gain, omega) {
    return classify(this.regions, kindOf(axis), gain, omega);
  }
}
