// Leg-stroke panel (hexapod simulators only): the six actuator lengths over the run and the
// settling tail, one subplot per leg (leg1 | leg2 / leg3 | leg4 / leg5 | leg6), set A solid and
// set B dashed, with the stroke limits (dashed), the margin (dotted: margin x the stroke on each
// side of that leg's neutral length) and the neutral length (thin grey).  The tail after the run
// is shaded like the cab travel plot (travel.js).  For a per-axis simulator (drive.legs null)
// the card is hidden.  Lengths come in m from the server (drive.legs, docs/api.md) and are shown
// in the page's length unit.  Below the plot a readout gives the smallest leg-stroke margin of set
// A (the nearest any leg comes to a length limit: length and % of the full stroke, which leg, when)
// and its value at the cursor (drive.legs.min_margin / tail_min_margin); red within 5 %.

import { toDisplay } from "./units.js";
import { COLORS, GRID_ORDER, TimeGrid, axisRefs, gridLayout, line, tailBands } from "./plots.js";

export const LEGS = ["leg1", "leg2", "leg3", "leg4", "leg5", "leg6"];
const NEUTRAL = "#b7c0cc";

/** Subplot slot of each leg in the 3 x 2 grid (reusing the grid of the travel plots). */
const slot = (k) => GRID_ORDER[k];

const len = (v, units) => toDisplay(v, "surge", "position", units);

const NEAR_PCT = 5;   // red within 5 % of the stroke, as in the 3D view

/** The smallest margin over run + tail and the series for the cursor readout, or null. */
function marginSeries(drive) {
  const mm = drive?.legs?.min_margin;
  if (!mm || !mm.m?.length) return null;
  const tm = drive.legs.tail_min_margin;
  const withTail = tm && drive.tail?.time?.length === tm.m.length;
  const t = withTail ? drive.time.concat(drive.tail.time) : drive.time;
  const cat = (k) => (withTail ? mm[k].concat(tm[k]) : mm[k]);
  const m = cat("m");
  let j = 0;
  for (let i = 1; i < m.length; i++) if (m[i] < m[j]) j = i;
  return { t, m, pct: cat("pct"), leg: cat("leg"), min: j, tRun: drive.time[drive.time.length - 1] };
}

export class LegPlots extends TimeGrid {
  constructor(el, card, onTime, readout = null) {
    super(el, onTime);
    this.card = card;
    this.readout = readout;
    this.shown = false;
    this.margin = null;
    this.units = null;
  }

  /** The readout line: smallest margin over the run and the tail, and the margin at the cursor. */
  showMargin() {
    const r = this.readout;
    const s = this.margin;
    if (!r) return;
    if (!s) { r.textContent = ""; r.hidden = true; return; }
    const u = this.units;
    const one = (i) => `${len(s.m[i], u).toFixed(3)} ${u.length} (${s.pct[i].toFixed(1)} % of the stroke), leg${s.leg[i]}`;
    let k = 0;   // the sample at (or just before) the cursor
    const tc = this.cursor ?? 0;
    while (k + 1 < s.t.length && s.t[k + 1] <= tc) k++;
    const j = s.min;
    r.hidden = false;
    r.dataset.minM = String(s.m[j]);
    r.dataset.minLeg = String(s.leg[j]);
    r.innerHTML = "";
    const a = document.createElement("span");
    a.className = s.pct[j] < NEAR_PCT ? "near" : "";
    a.textContent = `Smallest leg margin (set A): ${one(j)} at ${s.t[j].toFixed(2)} s${s.t[j] > s.tRun ? " (settling tail)" : ""}`;
    const b = document.createElement("span");
    b.className = s.pct[k] < NEAR_PCT ? "near" : "";
    b.textContent = ` · at the cursor: ${one(k)}`;
    r.append(a, b);
  }

  /** Draws drive.legs, or hides the card when the simulator has no hexapod geometry. */
  render(drive, units, margin = 1) {
    const legs = drive?.legs ?? null;
    if (!legs || !legs.length) {
      this.card.hidden = true;
      if (this.shown) { Plotly.purge(this.el); this.bound = false; }
      this.shown = false;
      this.tail = null;
      this.margin = null;
      this.showMargin();
      return Promise.resolve();
    }
    this.margin = marginSeries(drive);
    this.units = units;
    this.showMargin();
    const wasHidden = this.card.hidden;
    this.card.hidden = false;
    this.shown = true;
    const t = drive.time;
    const tail = legs.tail && drive.tail?.time?.length ? drive.tail : null;
    const tRun = t[t.length - 1];
    const tEnd = tail ? tail.time[tail.time.length - 1] : tRun;
    const tt = tail ? t.concat(tail.time) : t;
    const lim = legs.limits;
    const cl = drive.compare?.legs ?? null;
    const unit = units.length;
    const data = [];
    LEGS.forEach((leg, k) => {
      const refs = axisRefs(slot(k));
      const l0 = lim.neutral[k];
      for (const v of [lim.min, lim.max]) {
        data.push(line([0, tEnd], len([v, v], units), COLORS.limit, { refs, dash: "dash", width: 1.2, hover: false,
                                                                      name: "stroke limit" }));
      }
      if (margin < 1) {
        for (const v of [l0 - margin * (l0 - lim.min), l0 + margin * (lim.max - l0)]) {
          data.push(line([0, tEnd], len([v, v], units), COLORS.limit, { refs, dash: "dot", width: 1, hover: false,
                                                                        name: "margin" }));
        }
      }
      data.push(line([0, tEnd], len([l0, l0], units), NEUTRAL, { refs, width: 1, hover: false, name: "neutral" }));
      const a = tail ? legs.length[leg].concat(legs.tail[leg]) : legs.length[leg];
      data.push(line(tt, len(a, units), COLORS.a, { name: `set A ${leg}`, refs, width: 1.5 }));
      if (cl?.length) {
        const withTail = tail && cl.tail;
        const b = withTail ? cl.length[leg].concat(cl.tail[leg]) : cl.length[leg];
        data.push(line(withTail ? tt : t, len(b, units), COLORS.b, { name: `set B ${leg}`, refs, width: 1.5, dash: "dash" }));
      }
    });
    const byAxis = Object.fromEntries(GRID_ORDER.map((a, k) => [a, LEGS[k]]));
    const layout = gridLayout((axis) => `${byAxis[axis]} length  [${unit}]`, { tmax: tEnd, cursor: this.cursor });
    // the same y range on every leg: the full stroke with a little room, or more if a leg goes past it
    const all = [legs.length, legs.tail, cl?.length, cl?.tail].filter(Boolean).flatMap((g) => LEGS.map((leg) => g[leg]));
    const lo = Math.min(lim.min, ...all.map((v) => Math.min(...v)));
    const hi = Math.max(lim.max, ...all.map((v) => Math.max(...v)));
    const pad = 0.06 * (hi - lo);
    GRID_ORDER.forEach((axis) => { layout[axisRefs(axis).yl].range = len([lo - pad, hi + pad], units); });
    if (tail) tailBands(layout, tRun, tEnd, tail.duration_s);
    this.tail = tail ? { start: tRun, end: tEnd } : null;
    const p = this.draw(data, layout);
    // the card was hidden while plotly measured it: let it size itself to the card now shown
    return wasHidden ? p.then(() => Plotly.Plots.resize(this.el)) : p;
  }

  setCursor(t) {
    this.cursor = t;
    if (this.shown) this.showMargin();
    return this.shown ? super.setCursor(t) : Promise.resolve();
  }
}
