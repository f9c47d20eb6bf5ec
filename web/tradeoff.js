// Trade-off panel: what a travel margin costs.  Runs a `tradeoff` job (POST /api/jobs, kind
// "tradeoff": the optimum of set A at a sweep of travel margins on the current trajectory,
// motioncore/tradeoff.py) with a progress bar fed by the job's SSE stream, and plots E_MC (left
// axis) and the perceived-motion error (right axis) against the margin, with the paper's ~85 %
// operational margin marked.  While the sweep runs, each margin's raw optimum appears as it is
// finished (progress.done); at the end the monotone envelope is drawn.  Clicking a point loads
// that point's parameter set as set B (onPick(point, result)); the overlays, metrics and 3D cab
// then follow as for any B.  Infeasible points are drawn hollow and cannot be loaded.

import * as api from "./api.js";
import { JobWatch, setProgress } from "./job_watch.js";
import { COLORS, PLOT_CONFIG } from "./plots.js";
import { fmt } from "./units.js";
import { escapeHtml as esc } from "./html.js";

export const PAPER_MARGIN = 0.85;
const PERC_COLOR = "#7a4fb3";

/** Margins as the API takes them, from the text box: "0.6:1.0:0.05" or "0.6, 0.8, 1". */
export function parseMarginsText(text) {
  const s = String(text ?? "").trim();
  if (!s) return null;
  if (s.includes(":")) {
    const p = s.split(":").map(Number);
    if (p.length !== 3 || p.some((v) => !Number.isFinite(v)) || !(p[2] > 0) || p[1] < p[0]) return null;
    return s;
  }
  const vals = s.split(",").map((v) => v.trim()).filter(Boolean).map(Number);
  if (!vals.length || vals.some((v) => !Number.isFinite(v) || v <= 0 || v > 1)) return null;
  return vals;
}

export class TradeoffPanel {
  constructor({ margins, start, cancel, progress, status, card, plot, summary }, { getRequest, onPick }) {
    Object.assign(this, { marginsEl: margins, startBtn: start, cancelBtn: cancel, progressEl: progress,
                          statusEl: status, card, plotEl: plot, summaryEl: summary, getRequest, onPick });
    this.job = null;
    this.watch = new JobWatch({ onProgress: (p) => this._showProgress(p), onStatus: (t) => this._status(t),
                                onFinal: (job) => this._finish(job) });
    this.result = null;     // the finished job's result (the CLI's JSON)
    this.picked = null;     // margin of the point loaded as B
    this.live = [];         // raw optima of finished margins while the job runs
    this.bound = false;
    start.addEventListener("click", () => this.start());
    cancel.addEventListener("click", () => this.cancel());
  }

  _progress(fraction, cls = "") { setProgress(this.progressEl, fraction, cls); }

  _status(text) { this.statusEl.textContent = text; }

  _showProgress(p) {
    if (!p) return;
    this._progress(p.fraction);
    if (p.final) return;
    const k = Math.min((p.point ?? 0) + 1, p.points ?? 1);
    const parts = [`margin ${k} of ${p.points ?? "–"}` + (p.margin !== undefined ? ` (${fmt(p.margin, 3)})` : "")];
    if (p.best_emc !== undefined && p.best_emc !== null && Number.isFinite(p.best_emc)) parts.push(`best E_MC ${fmt(p.best_emc, 4)}`);
    parts.push(`evaluations ${p.evaluations ?? "–"}`);
    this._status(`running · ${parts.join(" · ")}`);
    if (Array.isArray(p.done) && p.done.length !== this.live.length) {
      this.live = p.done;
      this.draw();
    }
  }

  async start() {
    const req = this.getRequest();
    if (!req) return;
    const margins = parseMarginsText(this.marginsEl.value);
    if (margins === null) {
      this._progress(1, "failed");
      this._status("margins: expected start:stop:step (e.g. 0.6:1.0:0.05) or a comma list of fractions in (0, 1]");
      return;
    }
    const body = { kind: "tradeoff", ...req, margins };
    this.startBtn.disabled = true;
    this._progress(0);
    this._status("submitting…");
    this.live = [];
    this.result = null;
    this.picked = null;
    try {
      const job = await api.post("api/jobs", body);
      this.job = job;
      this.cancelBtn.disabled = false;
      this.card.hidden = false;
      this.draw();
      this._status(`job ${job.id} ${job.status}`);
      this.watch.follow(job.id);
    } catch (e) {
      this.startBtn.disabled = false;
      this._progress(1, "failed");
      this._status(`could not start: ${e.detail ?? e.message}`);
    }
  }


  _finish(job) {
    if (!this.job || this.job.id !== job.id || this.job.finished) return;
    this.job.finished = true;
    this.watch.stop();
    this.startBtn.disabled = false;
    this.cancelBtn.disabled = true;
    const r = job.result ?? null;
    if (r && Array.isArray(r.points)) this.result = r;
    const n = r?.points?.length ?? 0;
    if (job.status === "done") {
      const feas = (r?.points ?? []).filter((p) => p.feasible).length;
      this._progress(1, "done");
      this._status(`done · ${n} margins, ${feas} feasible · ${fmt(r?.wall_s, 3)} s · click a point to load it as set B`);
    } else {
      this._progress(1, job.status === "cancelled" ? "cancelled" : "failed");
      this._status(`${job.status}${job.error ? `: ${job.error}` : ""}${n ? ` · ${n} margins kept` : ""}`);
    }
    this.draw();
  }

  async cancel() {
    if (!this.job) return;
    try {
      await api.del(`api/jobs/${encodeURIComponent(this.job.id)}`);
      this._status("cancelling…");
    } catch (e) {
      this._status(`cancel failed: ${e.detail ?? e.message}`);
    }
    this.watch.ensure();
  }

  /** Mark the point loaded as B (or none). */
  setPicked(margin) {
    this.picked = margin;
    this.draw();
  }

  /** The plot: E_MC and perceived error against the margin (%); the paper's 85 % marked. */
  draw() {
    if (!window.Plotly || this.card.hidden) return Promise.resolve();
    const pts = this.result?.points ?? [];
    const data = [];
    if (pts.length) {
      const x = pts.map((p) => p.margin * 100);
      const sym = pts.map((p) => (p.feasible ? "circle" : "circle-open"));
      data.push({ type: "scatter", mode: "lines+markers", name: "E_MC (left)", x, y: pts.map((p) => p.emc),
                  customdata: pts.map((_, i) => i), line: { color: COLORS.a, width: 2 },
                  marker: { size: pts.map((p) => (p.margin === this.picked ? 15 : 10)), symbol: sym, color: COLORS.a,
                            line: { width: pts.map((p) => (p.margin === this.picked ? 3 : 1)),
                                    color: pts.map((p) => (p.margin === this.picked ? COLORS.b : COLORS.a)) } },
                  hovertemplate: "margin %{x:.0f} %<br>E_MC %{y:.4f}<extra>click: load as B</extra>" });
      if (pts.some((p) => p.perceived !== null && p.perceived !== undefined)) {
        data.push({ type: "scatter", mode: "lines+markers", name: "perceived (right)", x, yaxis: "y2",
                    y: pts.map((p) => p.perceived), customdata: pts.map((_, i) => i),
                    line: { color: PERC_COLOR, width: 1.5, dash: "dot" }, marker: { size: 7, symbol: "diamond", color: PERC_COLOR },
                    hovertemplate: "margin %{x:.0f} %<br>perceived %{y:.4f}<extra>click: load as B</extra>" });
      }
    } else if (this.live.length) {
      const live = [...this.live].sort((a, b) => a.margin - b.margin);
      data.push({ type: "scatter", mode: "markers", name: "E_MC (running)", x: live.map((p) => p.margin * 100),
                  y: live.map((p) => p.emc), marker: { size: 9, color: COLORS.a,
                                                       symbol: live.map((p) => (p.feasible ? "circle" : "circle-open")) },
                  hovertemplate: "margin %{x:.0f} %<br>E_MC %{y:.4f}<extra>running</extra>" });
    }
    const sw = this.result?.rule_switch;
    const shapes = [{ type: "line", xref: "x", yref: "paper", x0: PAPER_MARGIN * 100, x1: PAPER_MARGIN * 100, y0: 0, y1: 1,
                      line: { color: "#e08a00", width: 1.5, dash: "dash" }, name: "paper-85" }];
    const annotations = [{ x: PAPER_MARGIN * 100, y: 1, xref: "x", yref: "paper", yanchor: "bottom", showarrow: false,
                           text: "paper: ~85 % of travel", font: { size: 11, color: "#a35f00" }, name: "paper-85" }];
    if (sw !== null && sw !== undefined) {
      annotations.push({ x: sw * 100, y: 0, xref: "x", yref: "paper", yanchor: "bottom", showarrow: false, xanchor: "left",
                         text: "per-axis rule on from here →", font: { size: 10, color: "#4b5870" }, name: "rule-switch" });
    }
    const xs = pts.length ? pts.map((p) => p.margin * 100) : this.live.map((p) => p.margin * 100);
    const lo = Math.min(PAPER_MARGIN * 100, ...xs, 100), hi = Math.max(100, ...xs);
    const layout = {
      margin: { l: 56, r: 56, t: 26, b: 40 }, font: { size: 12, color: "#233042" }, showlegend: true,
      legend: { orientation: "h", x: 0, y: -0.22, font: { size: 11 } }, hovermode: "closest",
      xaxis: { title: { text: "travel margin [% of the position limits]", standoff: 4 }, range: [lo - 3, hi + 3],
               gridcolor: "#eef1f5", zeroline: false },
      yaxis: { title: { text: "E_MC (optimum)", standoff: 4 }, gridcolor: "#eef1f5", zeroline: false },
      yaxis2: { title: { text: "perceived error", standoff: 4 }, overlaying: "y", side: "right", showgrid: false,
                zeroline: false, color: PERC_COLOR },
      shapes, annotations, paper_bgcolor: "#fff", plot_bgcolor: "#fff",
    };
    const p = Plotly.react(this.plotEl, data, layout, PLOT_CONFIG);
    if (!this.bound) {
      this.bound = true;
      p.then(() => this.plotEl.on("plotly_click", (ev) => {
        const i = ev?.points?.[0]?.customdata;
        if (i !== undefined && i !== null) this.pick(Number(i));
      }));
    }
    this._summary();
    return p;
  }

  /** Load point i of the result as set B (feasible points only). */
  pick(i) {
    const pt = this.result?.points?.[i];
    if (!pt) return false;
    if (!pt.feasible) {
      this._status(`margin ${fmt(pt.margin, 3)}: no feasible set found there; nothing loaded`);
      return false;
    }
    this.onPick(pt, this.result);
    this.setPicked(pt.margin);
    return true;
  }

  _summary() {
    const r = this.result;
    if (!this.summaryEl) return;
    if (!r) { this.summaryEl.innerHTML = ""; return; }
    const best = r.points.find((p) => p.margin === 1) ?? r.points[r.points.length - 1];
    const at85 = r.points.find((p) => Math.abs(p.margin - PAPER_MARGIN) < 1e-9);
    const cost = best && at85 && best.emc > 0 ? (100 * (at85.emc - best.emc)) / best.emc : null;
    this.summaryEl.innerHTML =
      `<span>${esc(r.provenance?.trajectory ?? "")} from ${esc(r.start?.name ?? "set A")}, ${esc(r.per_axis === "off" ? "per-axis rule off" : "per-axis rule where set A fits")}</span>` +
      (cost !== null ? ` · <b id="tradeoff-cost">85 % costs ${cost >= 0 ? "+" : ""}${cost.toFixed(1)} % E_MC</b> against ${fmt(best.margin * 100, 3)} %` : "") +
      (r.rule_switch !== null && r.rule_switch !== undefined ? ` · the per-axis rule turns on at ${fmt(r.rule_switch * 100, 3)} % (E_MC may step up there)` : "") +
      (this.picked !== null ? ` · <span class="b">set B = the ${fmt(this.picked * 100, 3)} % optimum</span>` : "");
  }
}
