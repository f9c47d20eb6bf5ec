// The one client of POST /api/drive.
//
// request(body, {urgent}) asks for the drive of one state (body = the /api/drive request:
// trajectory, params, compare, simulator, weights, margin, max_points).  Rules:
// - at most one request is in flight; a state asked for meanwhile waits in a one-place queue
//   where the newest replaces the older (a drag sends its latest position, not every one);
// - `urgent` (a release, a committed edit) also aborts a request in flight for another state:
//   its answer would only be drawn to be replaced;
// - a state already in flight or already handed on is not sent again;
// - answers are handed on in order and never an older one after a newer one; an aborted
//   request's answer is dropped even if it arrived;
// - set B (`compare`) does not change while set A is dragged: its answer is cached per context
//   (everything in the body but `params`) and the request then goes without it; the handed-on
//   answer carries it again under `compare`.
//
// onResult(drive, info) gets every answer handed on, info = {key, seq, body, requestMs};
// onError(error, info) every failure that is not an abort; onSettled(key) when the state asked
// for last turns out to be the one already handed on (nothing new will come for it).

import * as api from "./api.js";

const postDrive = (body, signal) => api.request("api/drive", { method: "POST", json: body, signal });

export class DriveClient {
  constructor({ onResult, onError = () => {}, onSettled = () => {}, post = postDrive }) {
    Object.assign(this, { onResult, onError, onSettled, post });
    this.seq = 0;
    this.inFlight = null;     // {seq, key, ctrl}
    this.pending = null;      // {body, key}
    this.deliveredSeq = 0;
    this.deliveredKey = null; // key of the last answer handed on
    this.wantedKey = null;    // key of the last state asked for
    this.cache = null;        // {key, compare}: set B's answer for a context
    this.sent = 0;            // requests sent / aborted (tests, bench)
    this.aborted = 0;
  }

  static key(body) { return JSON.stringify(body); }

  /** A newer answer than the one handed on last is on its way (or queued). */
  get busy() { return this.inFlight !== null || this.pending !== null; }

  /** Ask for the drive of `body`; returns {key, status}: "sent" | "queued" | "in-flight" | "shown". */
  request(body, { urgent = false } = {}) {
    const key = DriveClient.key(body);
    this.wantedKey = key;
    if (this.inFlight) {
      if (this.inFlight.key === key) { this.pending = null; return { key, status: "in-flight" }; }
      this.pending = { body, key };
      if (urgent) { this.aborted += 1; this.inFlight.ctrl.abort(); }
      return { key, status: "queued" };
    }
    this.pending = null;
    if (key === this.deliveredKey) return { key, status: "shown" };
    this._send(body, key);
    return { key, status: "sent" };
  }

  _compareKey(body) {
    return body.compare ? JSON.stringify({ ...body, params: null }) : null;
  }

  async _send(body, key) {
    const seq = ++this.seq;
    const ctrl = new AbortController();
    this.inFlight = { seq, key, ctrl };
    this.sent += 1;
    const ckey = this._compareKey(body);
    const reuse = ckey !== null && this.cache?.key === ckey;
    const t0 = performance.now();
    let d = null, err = null;
    try {
      d = await this.post(reuse ? { ...body, compare: null } : body, ctrl.signal);
    } catch (e) {
      err = e;
    }
    const requestMs = performance.now() - t0;
    const superseded = ctrl.signal.aborted || err?.name === "AbortError";
    if (!err && !superseded) {
      if (reuse) d.compare = this.cache.compare;
      else this.cache = ckey !== null && d.compare ? { key: ckey, compare: d.compare } : null;
      if (!body.compare) d.compare = null;
    }
    // the slot is free: the newest state goes out before this answer is drawn, unless it is the
    // state that will be on screen once this answer is handed on (or not)
    const delivers = !err && !superseded && seq >= this.deliveredSeq;   // never an older answer after a newer one
    const shown = delivers ? key : this.deliveredKey;
    this.inFlight = null;
    const next = this.pending;
    this.pending = null;
    if (next && next.key !== shown) this._send(next.body, next.key);
    const info = { key, seq, body, requestMs };
    if (delivers) {
      this.deliveredSeq = seq;
      this.deliveredKey = key;
      this.onResult(d, info);
    } else if (err && !superseded) {
      this.onError(err, info);
    }
    // the state asked for last is the one on screen and nothing more is coming (e.g. a
    // change made and undone while its drive was in flight, the request aborted)
    if (!this.busy && this.wantedKey === this.deliveredKey && !delivers) this.onSettled(this.deliveredKey);
  }
}
