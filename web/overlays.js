// Six acceleration overlays (desired black, set A blue, set B red dashed; heave as A+g),
// one figure with a linked time axis, plus a time cursor.  Click a plot to move the cursor.
//
// Redrawing is the interactive path's main cost, so render() takes the cheapest way that is
// still exact: when only set A's curves changed (same time base, desired and set-B curves, same
// units) and a full redraw would give every subplot the same y range (the A curve stays within
// the extent of the desired and set-B curves, or moves its edge by well under a pixel), the six
// A traces are moved with Plotly.animate (no transition, no full redraw: axes, grid, titles and
// the other twelve traces stay as they are); anything else is a full Plotly.react.
// `lastPath` says which was taken ("patch" | "full").

import { AXES, label, toDisplay } from "./units.js";
import { COLORS, TimeGrid, axisRefs, gridLayout, line } from "./plots.js";

const TITLE = { surge: "A<sub>surge</sub>", sway: "A<sub>sway</sub>", heave: "A<sub>heave</sub> + g",
                roll: "A<sub>roll</sub>", pitch: "A<sub>pitch</sub>", yaw: "A<sub>yaw</sub>" };

const NO_TRANSITION = { transition: { duration: 0 }, frame: { duration: 0, redraw: false }, mode: "immediate" };

function sameArray(x, y) {
  if (x === y) return true;
  if (!x || !y || x.length !== y.length) return false;
  for (let i = 0; i < x.length; i++) if (x[i] !== y[i]) return false;
  return true;
}

const sameAxes = (p, q) => AXES.every((a) => sameArray(p?.[a], q?.[a]));

/** [min, max] of the finite values, or null (then the figure is redrawn in full). */
function extent(y) {
  let lo = Infinity, hi = -Infinity;
  for (const v of y) {
    if (v === null || !Number.isFinite(v)) return null;
    if (v < lo) lo = v;
    if (v > hi) hi = v;
  }
  return y.length ? [lo, hi] : null;
}

const union = (p, q) => (p && q ? [Math.min(p[0], q[0]), Math.max(p[1], q[1])] : null);

const SAME_RANGE = 0.003;   // of a y range's span: a full redraw would differ by well under a pixel

export class Overlays extends TimeGrid {
  /** Plot width of one subplot in CSS px: the most points a curve needs (min/max pairs keep every peak). */
  pixelWidth() {
    const xa = this.el._fullLayout?.xaxis;
    if (xa?._length) return Math.ceil(xa._length);
    return Math.ceil(Math.max(100, this.el.clientWidth * 0.46 - 60));
  }

  render(drive, units) {
    const a = AXES.map((axis) => toDisplay(drive.produced[axis], axis, "accel", units));
    const aExt = a.map(extent);
    if (this._canPatch(drive, units, aExt)) {
      this.lastPath = "patch";
      this.shown = { ...this.shown, drive, aExt };
      return Plotly.animate(this.el, { data: a.map((y) => ({ y })), traces: this.aTraces, layout: {} }, NO_TRANSITION);
    }
    this.lastPath = "full";
    const t = drive.time;
    const data = [];
    const aTraces = [], othersExt = [];
    AXES.forEach((axis, k) => {
      const refs = axisRefs(axis);
      const desired = toDisplay(drive.desired[axis], axis, "accel", units);
      data.push(line(t, desired, COLORS.desired, { name: "desired", refs, width: 1.3 }));
      aTraces.push(data.length);
      data.push(line(t, a[k], COLORS.a, { name: "set A", refs, width: 1.5 }));
      let ext = extent(desired);
      if (drive.compare) {
        const b = toDisplay(drive.compare.produced[axis], axis, "accel", units);
        data.push(line(t, b, COLORS.b, { name: "set B", refs, width: 1.5, dash: "dash" }));
        ext = union(ext, extent(b));
      }
      othersExt.push(ext);
    });
    const layout = gridLayout((ax) => `${TITLE[ax]}  [${label(ax, "accel", units)}]`,
                              { tmax: t[t.length - 1], cursor: this.cursor });
    this.aTraces = aTraces;
    this.shown = { drive, units: { ...units }, aExt, othersExt };
    return this.draw(data, layout);
  }

  /** Only set A changed since the last draw, and a full redraw would fit the same y ranges (to
   *  SAME_RANGE of their span: a fraction of a pixel), so moving the six A traces is exact. */
  _canPatch(drive, units, aExt) {
    const sh = this.shown, prev = sh?.drive;
    const fl = this.el._fullLayout;
    if (!prev || !fl || !this.aTraces) return false;
    if (sh.units.length !== units.length || sh.units.angle !== units.angle) return false;
    if (!sameArray(prev.time, drive.time) || !sameAxes(prev.desired, drive.desired)) return false;
    if (!!prev.compare !== !!drive.compare) return false;
    if (drive.compare && prev.compare !== drive.compare && !sameAxes(prev.compare.produced, drive.compare.produced)) return false;
    return AXES.every((axis, k) => {
      const r = fl[axisRefs(axis).yl]?.range;
      const now = union(sh.othersExt[k], sh.aExt[k]), next = union(sh.othersExt[k], aExt[k]);
      if (!r || !now || !next) return false;
      const lo = Math.min(r[0], r[1]), hi = Math.max(r[0], r[1]), tol = SAME_RANGE * (hi - lo);
      return next[0] >= lo && next[1] <= hi &&
             Math.abs(next[0] - now[0]) <= tol && Math.abs(next[1] - now[1]) <= tol;
    });
  }
}
