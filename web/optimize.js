// Optimise panel: weights, travel margin, seed, the options (method, the per-axis "no worse than
// set A" rule and its tolerance, least fidelity per axis, tilt / initial-position tuning),
// start / cancel, and a progress bar fed by the job's Server-Sent Events stream
// (GET /api/jobs/{id}/events).  When the job ends, the result card shows its status, E_MC
// against the start, the per-axis rule's state and reason, and the parameters left at a search
// bound.  A feasible result is saved by the server as a new parameter set; onDone(job, slot)
// makes it set A or B.  An infeasible or cancelled result is shown but not saved.

import * as api from "./api.js";
import { JobWatch, setProgress } from "./job_watch.js";
import { guard } from "./validate.js";
import { AXES, fmt } from "./units.js";
import { escapeHtml as esc } from "./html.js";

export const DEFAULT_WEIGHTS = { surge: 10, sway: 1, heave: 10, roll: 1, pitch: 5, yaw: 1 };
const STATUS_TEXT = { converged: "converged", max_iterations: "stopped at the iteration limit",
                      infeasible: "no feasible set found", cancelled: "cancelled" };
const OTOLITH_TEXT = { young_meiry: "Young–Meiry", telban_cardullo: "Telban–Cardullo" };


export class OptimizePanel {
  constructor({ weights, margin, seed, slot, start, cancel, progress, status, result, method, perAxis, perAxisTol,
                minFid, tuneTilt, tuneInit, objective = null, keepCues = null, cueFloor = null, otolith = null },
              { getRequest, onDone, onMargin, onWeights }) {
    Object.assign(this, { weightsEl: weights, marginEl: margin, seedEl: seed, slotEl: slot, startBtn: start,
                          cancelBtn: cancel, progressEl: progress, statusEl: status, resultEl: result,
                          methodEl: method, perAxisEl: perAxis, perAxisTolEl: perAxisTol, tuneTiltEl: tuneTilt,
                          tuneInitEl: tuneInit, objectiveEl: objective, keepCuesEl: keepCues, cueFloorEl: cueFloor, otolithEl: otolith,
                          getRequest, onDone });
    this.minFid = {};
    for (const axis of AXES) {
      const lab = document.createElement("label");
      lab.textContent = axis;
      const sel = document.createElement("select");
      sel.id = `minfid-${axis}`;
      sel.setAttribute("aria-label", `least fidelity ${axis}`);
      sel.innerHTML = `<option value="">any</option><option value="medium">≥ medium</option><option value="high">high</option>`;
      lab.append(sel);
      minFid.append(lab);
      this.minFid[axis] = sel;
    }
    perAxis.addEventListener("change", () => { perAxisTol.disabled = !perAxis.checked; });
    this.inputs = {};
    for (const axis of AXES) {
      const lab = document.createElement("label");
      lab.textContent = axis;
      const inp = document.createElement("input");
      inp.type = "number"; inp.min = "0"; inp.step = "any"; inp.value = String(DEFAULT_WEIGHTS[axis]);
      inp.id = `w-${axis}`;
      inp.setAttribute("aria-label", `weight ${axis}`);
      this.lastWeights = this.lastWeights ?? { ...DEFAULT_WEIGHTS };
      guard(inp, { min: 0, max: 1e6, name: `weight ${axis}` }, {
        kept: () => this.lastWeights[axis],
        onValid: (v) => { this.lastWeights[axis] = v; onWeights?.(this.weights()); },
      });
      lab.append(inp);
      weights.append(lab);
      this.inputs[axis] = inp;
    }
    margin.addEventListener("change", () => onMargin?.(this.margin()));
    this.lastSeed = 0;
    this.lastTol = Number(perAxisTol.value) || 0;
    guard(seed, { min: 0, max: 2147483647, integer: true, name: "seed" },
          { kept: () => this.lastSeed, onValid: (v) => { this.lastSeed = v; } });
    guard(perAxisTol, { min: 0, max: 100, name: "tolerance", unit: "%" },
          { kept: () => this.lastTol, onValid: (v) => { this.lastTol = v; } });
    this.lastFloor = Number(cueFloor?.value) || 50;
    // the otolith model matters only to the perceived objective (docs/perception.md): shown with it
    const showOtolith = () => { if (otolith) otolith.closest("label").hidden = this.objective() !== "perceived"; };
    objective?.addEventListener("change", showOtolith);
    showOtolith();
    if (cueFloor) {
      guard(cueFloor, { min: 1, max: 100, name: "cue floor", unit: "%" },
            { kept: () => this.lastFloor, onValid: (v) => { this.lastFloor = v; } });
      keepCues?.addEventListener("change", () => { cueFloor.disabled = !keepCues.checked; });
    }
    start.addEventListener("click", () => this.start());
    cancel.addEventListener("click", () => this.cancel());
    this.job = null;
    this.watch = new JobWatch({ onProgress: (p) => this._showProgress(p), onStatus: (t) => this._status(t),
                                onFinal: (job) => this._finish(job) });
  }

  weights() {
    return { ...this.lastWeights };
  }

  margin() { return Number(this.marginEl.value) || 1; }

  _progress(fraction, cls = "") { setProgress(this.progressEl, fraction, cls); }

  _status(text) { this.statusEl.textContent = text; }

  _showProgress(p) {
    if (!p) return;
    this._progress(p.fraction);
    const parts = [`iteration ${p.iteration ?? "–"}`, `evaluations ${p.evaluations ?? "–"}`];
    if (p.best_emc !== undefined && p.best_emc !== null) parts.push(`best E_MC ${fmt(p.best_emc, 4)}`);
    if (p.worst_constraint_text) parts.push(p.worst_constraint_text);
    else if (p.worst_constraint !== undefined && p.worst_constraint !== null) parts.push(`worst constraint ${fmt(p.worst_constraint, 3)}`);
    this._status(`running · ${parts.join(" · ")}`);
  }

  /** The options as the jobs API takes them (docs/api.md, "Jobs"). */
  options() {
    const tol = this.lastTol;
    const minFidelity = {};
    for (const axis of AXES) if (this.minFid[axis].value) minFidelity[axis] = this.minFid[axis].value;
    return {
      method: this.methodEl.value === "local" ? "local" : "global",
      per_axis: this.perAxisEl.checked,
      per_axis_tolerance: Number.isFinite(tol) && tol > 0 ? tol / 100 : 0,
      min_fidelity: Object.keys(minFidelity).length ? minFidelity : null,
      tune_tilt: this.tuneTiltEl.checked,
      tune_initial_position: this.tuneInitEl.checked,
      objective: this.objective(),
      ...(this.objective() === "perceived" && this.otolithEl ? { otolith_model: this.otolithEl.value } : {}),
      // keep every cue (docs/optimizer.md): per axis K = |H(j1)| >= floor x set A's
      keep_cues: this.keepCuesEl ? this.keepCuesEl.checked : true,
      cue_floor: this.lastFloor / 100,
    };
  }

  /** What is minimised: "emc" (the paper's E_MC) or "perceived" (docs/perception.md). */
  objective() { return this.objectiveEl?.value === "perceived" ? "perceived" : "emc"; }

  async start() {
    const req = this.getRequest();
    if (!req) return;
    const body = { kind: "optimize", ...req, weights: this.weights(), margin: this.margin(),
                   seed: this.lastSeed, ...this.options() };
    this.startBtn.disabled = true;
    this._progress(0);
    this._status("submitting…");
    this.resultEl.hidden = true;
    try {
      const job = await api.post("api/jobs", body);
      this.job = job;
      this.cancelBtn.disabled = false;
      this._status(`job ${job.id} ${job.status}`);
      this.watch.follow(job.id);
    } catch (e) {
      this.startBtn.disabled = false;
      this._progress(1, "failed");
      this._status(`could not start: ${e.detail ?? e.message}`);
    }
  }


  async _finish(job) {
    if (!this.job || this.job.id !== job.id || this.job.finished) return;
    this.job.finished = true;
    this.watch.stop();
    this.startBtn.disabled = false;
    this.cancelBtn.disabled = true;
    const r = job.result ?? null;
    const m = r?.metrics, s = r?.start_metrics;
    const emc = m ? ` · E_MC ${fmt(m.emc, 4)}` + (s ? ` (start ${fmt(s.emc, 4)})` : "") : "";
    if (job.status === "done" && r && r.parameter_set_id) {
      this._progress(1, "done");
      this._status(`done · ${STATUS_TEXT[r.status] ?? r.status}${emc}`);
      this._result(job);
      await this.onDone(job, this.slotEl.value);
    } else if (job.status === "done") {
      this._progress(1, "failed");
      this._status(`done · infeasible, not saved${emc}`);
      this._result(job);
    } else {
      this._progress(1, job.status === "cancelled" ? "cancelled" : "failed");
      this._status(`${job.status}${job.error ? `: ${job.error}` : ""}${job.status === "cancelled" && r ? ` · best so far${emc}, not saved` : ""}`);
      if (r) this._result(job);
    }
  }

  /** The result card: status, method, E_MC vs start, feasibility, the per-axis rule, bounds. */
  _result(job) {
    const r = job.result;
    const el = this.resultEl;
    if (!r) { el.hidden = true; return; }
    const m = r.metrics ?? {}, s = r.start_metrics ?? {};
    const rule = r.rules?.no_worse;
    const minFid = r.rules?.min_fidelity ?? {};
    const bounds = r.at_bounds ?? [];
    const boundLabels = r.labels?.at_bounds ?? bounds;   // user-facing words (motioncore.labels), names in the title
    const cuesLost = r.cues_lost ?? [];
    const cueRule = r.rules?.keep_cues;
    const floor = cueRule?.cue_floor ?? 0.5;
    const feas = r.feasible ? `<span class="better">feasible</span>`
                            : `<span class="worse">infeasible</span>`;
    const viol = (m.violations ?? []).slice(0, 4).map((v) => `<li>${esc(v)}</li>`).join("");
    const saved = r.parameter_set_id ? `saved as <b>${esc(r.parameter_set_id)}</b>` : "not saved";
    el.innerHTML =
      `<div class="res-head"><span class="res-status ${esc(r.status)}" data-status="${esc(r.status)}">${esc(STATUS_TEXT[r.status] ?? r.status)}</span>` +
      ` · ${esc(r.method ?? "global")} · ${feas} · ${saved}</div>` +
      (r.rules?.objective === "perceived" ? `<div class="res-objective">minimised: perceived error${r.rules?.perception ? ` (otolith ${esc(OTOLITH_TEXT[r.rules.perception] ?? r.rules.perception)})` : ""} ${fmt(m.perceived?.error, 4)} ` +
        `<span class="muted">(start ${fmt(s.perceived?.error, 4)})</span></div>` : "") +
      `<div>E<sub>MC</sub> ${fmt(m.emc, 4)} <span class="muted">(start ${fmt(s.emc, 4)})</span>` +
      ` · ${r.evaluations ?? "–"} evaluations · ${fmt(r.wall_s, 3)} s</div>` +
      (rule ? `<div class="res-rule" data-active="${rule.active ? "1" : "0"}">per-axis rule <b>${rule.active ? "on" : "off"}</b>` +
              (rule.active && rule.tolerance ? ` (+${fmt(rule.tolerance * 100, 3)} %)` : "") +
              `: <span class="muted">${esc(rule.reason)}</span></div>` : "") +
      (Object.keys(minFid).length ? `<div>least fidelity: ${esc(Object.entries(minFid).map(([a, l]) => `${a} ${l}`).join(", "))}</div>` : "") +
      `<div class="res-cues" data-lost="${cuesLost.length}">${cuesLost.length
        ? `<span class="flag">⚑</span> cue lost (K below ${fmt(floor * 100, 3)} % of the start set's${cueRule?.active ? "" : ", rule off"}): ` +
          cuesLost.map((a) => `<code class="chip" title="K ${fmt(r.cues?.[a]?.k, 3)}, start ${fmt(r.cues?.[a]?.k_start, 3)}">${esc(a)} ${fmt((r.cues?.[a]?.k_ratio ?? NaN) * 100, 3)} %</code>`).join(" ")
        : `every cue kept (K ≥ ${fmt(floor * 100, 3)} % of the start set's${cueRule?.active ? "" : "; rule off"})`}</div>` +
      `<div class="res-bounds">${bounds.length
        ? `<span class="flag">⚑</span> at a search bound: ${bounds.map((b, i) => `<code class="chip" title="${esc(b)}">${esc(boundLabels[i] ?? b)}</code>`).join(" ")}`
        : "no parameter at a search bound"}</div>` +
      (viol ? `<ul class="res-viol">${viol}</ul>` : "") +
      ((r.summary ?? r.message) && !["converged", "max_iterations"].includes(r.status) ? `<div class="muted res-msg">${esc(r.summary ?? r.message)}</div>` : "");
    el.hidden = false;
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
    this.watch.ensure();
  }
}
