// 3D cab viewer (viser, relayed by the motiontune server at /viewer/, embedded in an
// iframe) plus the page's transport: play/pause and a time slider kept in step with the time
// cursor on the plots.
//
// The server owns the playback clock: play/pause is POST /api/viewer/play {playing}, a slider
// move is POST /api/viewer/time {t} (at most one in flight, latest wins), and while playing
// the page polls GET /api/viewer/state (~8 Hz) to move the slider and the plot cursors.  This is
// the one play / scrub control: viser's own panel has none (server/viewer.py minimises it).

import * as api from "./api.js";

const FAST_MS = 120;
const SLOW_MS = 1000;

export class Viewer {
  constructor({ frame, status, play, slider, label }, onTime) {
    Object.assign(this, { frame, statusEl: status, playBtn: play, slider, label, onTime });
    this.duration = 0;
    this.t = 0;
    this.playing = false;
    this.available = false;
    this.sending = false;
    this.pendingT = null;
    this.pollTimer = null;
    this.polling = false;
    this.scenes = 0;          // scenes loaded so far (tests wait on it)
    this.wantPlay = false;    // play was pressed while a scene was loading
    play.addEventListener("click", () => this.setPlaying(!this.playing));
    slider.addEventListener("input", () => this.seek(Number(slider.value), true));
  }

  async init() {
    try {
      const v = await api.get("api/viewer");
      if (v.enabled === false || (!v.url && !v.port)) throw new Error("not running on this server");
      const src = v.url || `${location.protocol}//${location.hostname}:${v.port}/`;
      this.frame.src = src;
      this.available = true;
      this.statusEl.textContent = v.direct_url ? "viser · relayed by this server" : `viser · port ${v.port ?? new URL(src).port}`;
      this._schedule(SLOW_MS);
    } catch (e) {
      this.statusEl.textContent = `3D viewer unavailable (${e.detail ?? e.message})`;
    }
  }

  /** Load (or reload) the scene for a trajectory and parameter set; keeps the current time. */
  async loadScene(trajectory, params, simulator, duration) {
    this._setDuration(duration);
    if (!this.available) return;
    const resume = this.playing || this.wantPlay;
    this.loading = (this.loading ?? 0) + 1;
    try {
      const st = await api.post("api/viewer/scene", { trajectory, params, simulator });
      if (typeof st?.duration === "number" && st.duration > 0) this._setDuration(st.duration);
      // a new scene starts paused at t = 0 on the server: put it back where the page is
      await api.post("api/viewer/time", { t: this.t });
      this.scenes += 1;
      if (resume || this.wantPlay) await this.setPlaying(true);
    } catch (e) {
      this.statusEl.textContent = `scene not loaded: ${e.detail ?? e.message}`;
    } finally {
      this.loading -= 1;
      this.wantPlay = false;
    }
  }

  _setDuration(d) {
    this.duration = d;
    this.slider.max = String(d);
    this.slider.step = "any";
    if (this.t > d) this.seek(d, false);
  }

  _show(t) {
    this.t = Math.max(0, Math.min(t, this.duration || t));
    this.slider.value = String(this.t);
    this.label.textContent = `${this.t.toFixed(2)} s`;
    this.onTime(this.t);
  }

  /** Move to time t; `fromUser` also moves the cab in the viewer. */
  seek(t, fromUser = true) {
    this._show(t);
    if (fromUser) this._send(this.t);
  }

  _send(t) {
    if (!this.available) return;
    if (this.sending) { this.pendingT = t; return; }
    this.sending = true;
    api.post("api/viewer/time", { t }).catch(() => {}).finally(() => {
      this.sending = false;
      if (this.pendingT !== null) { const n = this.pendingT; this.pendingT = null; this._send(n); }
    });
  }

  _setPlayingUi(playing) {
    this.playing = playing;
    this.playBtn.textContent = playing ? "❚❚" : "▶";
    this.playBtn.setAttribute("aria-label", playing ? "Pause" : "Play");
    this.playBtn.classList.toggle("on", playing);
  }

  async setPlaying(playing) {
    if (!this.available) return;
    if (this.loading) { this.wantPlay = playing; this._setPlayingUi(playing); return; }
    try {
      const st = await api.post("api/viewer/play", { playing });
      this._apply(st);
    } catch (e) {
      this.statusEl.textContent = `play failed: ${e.detail ?? e.message}`;
    }
    this._schedule(this.playing ? FAST_MS : SLOW_MS);
  }

  _apply(st) {
    if (!st || this.loading) return;
    if (typeof st.duration === "number" && st.duration > 0 && Math.abs(st.duration - this.duration) > 1e-6) {
      this._setDuration(st.duration);
    }
    this._setPlayingUi(!!st.playing);
    if (typeof st.t === "number" && !this.sending && this.pendingT === null && Math.abs(st.t - this.t) > 1e-3) {
      this._show(st.t);
    }
  }

  _schedule(ms) {
    clearTimeout(this.pollTimer);
    this.pollTimer = setTimeout(() => this._poll(), ms);
  }

  async _poll() {
    if (this.polling) return;
    this.polling = true;
    try {
      if (!document.hidden) this._apply(await api.get("api/viewer/state"));
    } catch { /* viewer state is best effort */ }
    this.polling = false;
    this._schedule(this.playing ? FAST_MS : SLOW_MS);
  }
}
