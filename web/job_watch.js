// Follows one running job to its end: its Server-Sent Events stream (GET /api/jobs/{id}/events),
// and, when the stream drops before the end (it also closes after the final event), a poll of
// GET /api/jobs/{id} until the job is final.  Used by the optimise and trade-off panels.
//
//   const w = new JobWatch({ onProgress(p), onStatus(text), onFinal(job) });
//   w.follow(id)   // replaces any job followed before
//   w.ensure()     // after a cancel request: make sure the end is seen even with no stream open
//
// onFinal gets the job (status done | failed | cancelled | interrupted) once; a failed poll
// reports {id, status: "failed", error}.

import * as api from "./api.js";

export const FINAL = new Set(["done", "failed", "cancelled", "interrupted"]);

/** A job's progress bar (`.progress` with a `.bar` inside): fraction in [0, 1], cls e.g. "failed". */
export function setProgress(el, fraction, cls = "") {
  const pct = Math.max(0, Math.min(1, fraction ?? 0)) * 100;
  el.querySelector(".bar").style.width = `${pct}%`;
  el.setAttribute("aria-valuenow", pct.toFixed(0));
  el.className = `progress ${cls}`;
}

export class JobWatch {
  constructor({ onProgress = () => {}, onStatus = () => {}, onFinal }) {
    Object.assign(this, { onProgress, onStatus, onFinal });
    this.id = null;
    this.source = null;
  }

  follow(id) {
    this.stop();
    this.id = id;
    const src = new EventSource(api.url(`api/jobs/${encodeURIComponent(id)}/events`), { withCredentials: true });
    this.source = src;
    src.addEventListener("progress", (ev) => {
      try { this.onProgress(JSON.parse(ev.data)); } catch { /* ignore malformed */ }
    });
    src.addEventListener("status", (ev) => {
      let job = null;
      try { job = JSON.parse(ev.data); } catch { /* fall through to a poll */ }
      if (job && job.progress) this.onProgress(job.progress);
      if (job && FINAL.has(job.status)) this._end(id, job);
      else if (job && job.status) this.onStatus(`job ${id} ${job.status}`);
    });
    src.onerror = () => {
      if (this.source !== src) return;
      this.stop();
      this._poll(id);
    };
  }

  ensure() {
    if (this.id !== null && !this.source) this._poll(this.id);
  }

  stop() {
    if (this.source) { this.source.close(); this.source = null; }
  }

  async _poll(id) {
    for (;;) {
      let job;
      try { job = await api.get(`api/jobs/${encodeURIComponent(id)}`); } catch (e) {
        this._end(id, { id, status: "failed", error: e.detail ?? e.message });
        return;
      }
      if (this.id !== id) return;
      if (job.progress) this.onProgress(job.progress);
      if (FINAL.has(job.status)) { this._end(id, job); return; }
      await new Promise((r) => setTimeout(r, 400));
    }
  }

  _end(id, job) {
    if (this.id !== id) return;
    this.stop();
    this.onFinal(job);
  }
}
