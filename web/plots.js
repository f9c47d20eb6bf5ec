// Shared plotly helpers: the 3 x 2 grid of time plots (translational axes on the left,
// rotational on the right) with one shared, linked time axis and a time cursor per subplot.

import { AXES } from "./units.js";

export const COLORS = { desired: "#111111", a: "#1f5fbf", b: "#c8332b", limit: "#6b7785" };
export const PLOT_CONFIG = { displayModeBar: false, responsive: true };

/** Grid position of each axis: surge/sway/heave left column, roll/pitch/yaw right column. */
export const GRID_ORDER = ["surge", "roll", "sway", "pitch", "heave", "yaw"];

export function axisRefs(axis) {
  const i = GRID_ORDER.indexOf(axis) + 1;
  return i === 1 ? { x: "x", y: "y", xl: "xaxis", yl: "yaxis" }
                 : { x: `x${i}`, y: `y${i}`, xl: `xaxis${i}`, yl: `yaxis${i}` };
}

/** Layout for the 3 x 2 grid; titles(axis) gives each subplot's heading. */
export function gridLayout(titles, { tmax = 1, cursor = null, xtitle = "time [s]" } = {}) {
  const layout = {
    margin: { l: 56, r: 12, t: 22, b: 38 },
    paper_bgcolor: "#ffffff", plot_bgcolor: "#ffffff",
    showlegend: false, hovermode: "closest",
    font: { size: 11, color: "#233042" },
    annotations: [], shapes: [],
  };
  const gapY = 0.09, h = (1 - 2 * gapY) / 3;
  GRID_ORDER.forEach((axis, k) => {
    const row = Math.floor(k / 2), col = k % 2;
    const r = axisRefs(axis);
    const y1 = 1 - row * (h + gapY), y0 = y1 - h;
    const x0 = col === 0 ? 0 : 0.54, x1 = col === 0 ? 0.46 : 1;
    layout[r.xl] = {
      domain: [x0, x1], anchor: r.y, range: [0, tmax], gridcolor: "#eef1f5", zeroline: false,
      ticks: "outside", ticklen: 3, showticklabels: true,
      title: row === 2 ? { text: xtitle, standoff: 4 } : undefined,
    };
    if (axis !== "surge") layout[r.xl].matches = "x";
    layout[r.yl] = { domain: [y0, y1], anchor: r.x, gridcolor: "#eef1f5", zerolinecolor: "#c9d1db",
                     ticks: "outside", ticklen: 3, automargin: false };
    layout.annotations.push({
      text: titles(axis), xref: `${r.x} domain`, yref: `${r.y} domain`, x: 0, y: 1.02,
      xanchor: "left", yanchor: "bottom", showarrow: false, font: { size: 11.5, color: "#233042" },
    });
    layout.shapes.push({
      type: "line", xref: r.x, yref: `${r.y} domain`, x0: cursor ?? 0, x1: cursor ?? 0, y0: 0, y1: 1,
      line: { color: "#e08a00", width: 1.5 }, visible: cursor !== null,
    });
  });
  return layout;
}

export const TAIL_FILL = "rgba(120, 134, 156, 0.13)";

/** The settling tail after the run on a six-subplot time grid: one shaded band per subplot (after
 *  the six cursor lines, shapes[0..5], which moveCursor moves) and a label in the top row's title
 *  line, over the band (the plot area holds the limit lines). */
export function tailBands(layout, tRun, tEnd, durationS) {
  GRID_ORDER.forEach((axis, k) => {
    const r = axisRefs(axis);
    layout.shapes.push({ type: "rect", xref: r.x, yref: `${r.y} domain`, x0: tRun, x1: tEnd, y0: 0, y1: 1,
                         fillcolor: TAIL_FILL, line: { width: 0 }, layer: "below", name: "settling tail" });
    if (k < 2) {
      layout.annotations.push({ text: `settling tail (rest, ${Math.round(durationS)} s)`, xref: r.x,
                                yref: `${r.y} domain`, x: tEnd, y: 1.02, xanchor: "right",
                                yanchor: "bottom", showarrow: false, font: { size: 10.5, color: "#4b5870" },
                                bgcolor: TAIL_FILL, borderpad: 1, name: "settling tail" });
    }
  });
}

/** Move the vertical time cursor on every subplot of a grid figure. */
export function moveCursor(el, t) {
  if (!el._fullLayout) return Promise.resolve();
  const upd = {};
  GRID_ORDER.forEach((_, k) => {
    upd[`shapes[${k}].x0`] = t;
    upd[`shapes[${k}].x1`] = t;
    upd[`shapes[${k}].visible`] = true;
  });
  return Plotly.relayout(el, upd);
}

export function line(x, y, color, { dash = "solid", width = 1.4, name = "", refs, hover = true } = {}) {
  return {
    type: "scatter", mode: "lines", x, y, name, xaxis: refs.x, yaxis: refs.y,
    line: { color, width, dash }, hoverinfo: hover ? "x+y+name" : "skip",
  };
}

export { AXES };

// A six-panel time-history figure with a time cursor; a click on a plot reports its time.
// Subclasses build the traces and layout in render() and hand them to draw().
export class TimeGrid {
  constructor(el, onTime) {
    this.el = el;
    this.onTime = onTime;
    this.cursor = null;
    this.bound = false;
  }

  draw(data, layout) {
    const p = Plotly.react(this.el, data, layout, PLOT_CONFIG);
    if (!this.bound) {
      this.bound = true;
      p.then(() => this.el.on("plotly_click", (ev) => {
        if (ev?.points?.length) this.onTime(ev.points[0].x);
      }));
    }
    return p;
  }

  setCursor(t) {
    this.cursor = t;
    return moveCursor(this.el, t);
  }
}
