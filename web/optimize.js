// Optimise panel: weights, travel margin, seed, start / cancel, and a progress bar fed by the
// job's Server-Sent Events stream (GET /api/jobs/{id}/events).  The server saves the result as
// a new parameter set and returns its id; onDone(job, slot) makes it set A or B.

import * as api from "./api.js";
import { AXES, fmt } from "./units.js";

export const DEFAULT_WEIGHTS = { surge: 10, sway: 1, heave: 10, roll: 1, pitch: 5, yaw: 1 };
const FINAL = new Set(["done", "failed", "cancelled", "interrupted"]);

export class OptimizePanel {
  constructor({ weights, margin, seed, slot, start, cancel, progress, status }, { getRequest, onDone, onMargin, onWeights }) {
    Object.assign(this, { weightsEl: weights, marginEl: margin, seedEl: seed, slotEl: slot, startBtn: start,
                          cancelBtn: cancel, progressEl: progress, statusEl: status, getRequest, onDone });
    this.inputs = {};
    for (const axis of AXES) {
      const lab = document.createElement("label");
      lab.textContent = axis;
      const inp = document.createElement("input");
      inp.type = "number"; inp.min = "0"; inp.step = "any"; inp.value = String(DEFAULT_WEIGHTS[axis]);
      inp.id = `w-${axis}`;
      inp.setAttribute("aria-label", `weight ${axis}`);
      inp.addEventListener("change", () => onWeights?.(this.weights()));
      lab.append(inp);
      weights.append(lab);
      this.inputs[axis] = inp;
    }
    margin.addEventListener("change", () => onMargin?.(this.margin()));
    start.addEventListener("click", () => this.start());
    cancel.addEventListener("click", () => this.cancel());
    this.job = null;
    this.source = null;
  }

  weights() {
    const w = {};
    for (const axis of AXES) {
      const v = Number(this.inputs[axis].value);
      w[axis] = Number.isFinite(v) && v >= 0 ? v : DEFAULT_WEIGHTS[axis];
    }
    return w;
  }

  margin() { return Number(this.marginEl.value) || 1; }

  _progress(fraction, cls = "") {
    const pct = Math.max(0, Math.min(1, fraction ?? 0)) * 100;
    this.progressEl.querySelector(".bar").style.width = `${pct}%`;
    this.progressEl.setAttribute("aria-valuenow", pct.toFixed(0));
    this.progressEl.className = `progress ${cls}`;
  }

  _status(text) { this.statusEl.textContent = text; }

  _showProgress(p) {
    if (!p) return;
    this._progress(p.fraction);
    const parts = [`iteration ${p.iteration ?? "–"}`, `evaluations ${p.evaluations ?? "–"}`];
    if (p.best_emc !== undefined && p.best_emc !== null) parts.push(`best E_MC ${fmt(p.best_emc, 4)}`);
    if (p.worst_constraint !== undefined && p.worst_constraint !== null) parts.push(`worst constraint ${fmt(p.worst_constraint, 3)}`);
    this._status(`running · ${parts.join(" · ")}`);
  }

  async start() {
    const req = this.getRequest();
    if (!req) return;
    const body = { kind: "optimize", ...req, weights: this.weights(), margin: this.margin(),
                   seed: Math.trunc(Number(this.seedEl.value) || 0) };
    this.startBtn.disabled = true;
    this._progress(0);
    this._status("submitting…");
    try {
      const job = await api.post("api/jobs", body);
      this.job = job;
      this.cancelBtn.disabled = false;
      this._status(`job ${job.id} ${job.status}`);
      this._listen(job.id);
    } catch (e) {
      this.startBtn.disabled = false;
      this._progress(1, "failed");
      this._status(`could not start: ${e.detail ?? e.message}`);
    }
  }

  _listen(id) {
    this._close();
    const src = new EventSource(api.url(`api/jobs/${encodeURIComponent(id)}/events`), { withCredentials: true });
    this.source = src;
    src.addEventListener("progress", (ev) => {
      try { this._showProgress(JSON.parse(ev.data)); } catch { /* ignore malformed */ }
    });
    src.addEventListener("status", (ev) => {
      let job = null;
      try { job = JSON.parse(ev.data); } catch { /* fall through to a poll */ }
      if (job && job.progress) this._showProgress(job.progress);
      if (job && FINAL.has(job.status)) this._finish(job);
      else if (job && job.status) this._status(`job ${id} ${job.status}`);
    });
    src.onerror = () => {
      // The stream closes after the final event; make sure we saw the end by polling once.
      if (!this.source) return;
      this._close();
      this._poll(id);
    };
  }

  async _poll(id) {
    for (;;) {
      let job;
      try { job = await api.get(`api/jobs/${encodeURIComponent(id)}`); } catch (e) {
        this._finish({ id, status: "failed", error: e.detail ?? e.message });
        return;
      }
      if (this.job?.id !== id) return;
      if (job.progress) this._showProgress(job.progress);
      if (FINAL.has(job.status)) { this._finish(job); return; }
      await new Promise((r) => setTimeout(r, 400));
    }
  }

  _close() {
    if (this.source) { this.source.close(); this.source = null; }
  }

  async _finish(job) {
    if (!this.job || this.job.id !== job.id || this.job.finished) return;
    this.job.finished = true;
    this._close();
    this.startBtn.disabled = false;
    this.cancelBtn.disabled = true;
    if (job.status === "done") {
      this._progress(1, "done");
      const r = job.result ?? {};
      const m = r.metrics, s = r.start_metrics;
      let text = "done";
      if (m) text += ` · E_MC ${fmt(m.emc, 4)}` + (s ? ` (start ${fmt(s.emc, 4)})` : "") + (m.feasible === false ? " · infeasible" : "");
      this._status(text);
      await this.onDone(job, this.slotEl.value);
    } else {
      this._progress(1, job.status === "cancelled" ? "cancelled" : "failed");
      this._status(`${job.status}${job.error ? `: ${job.error}` : ""}`);
    }
  }

  async cancel() {
    if (!this.job) return;
    try {
      await api.del(`api/jobs/${encodeURIComponent(this.job.id)}`);
      this._status("cancelling…");
    } catch (e) {
      this._status(`cancel failed: ${e.detail ?? e.message}`);
    }
    // the stream's final "status" event (or the poll) reports the cancellation
    if (!this.source) this._poll(this.job.id);
  }
}
