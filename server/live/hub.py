"""The server's one live session, and what the dashboard sees of it (docs/live.md, "In the dashboard").

:class:`LiveHub` is made by the app's lifespan when ``serve`` was given ``--live-input``/``--live-output``
(:mod:`server.live.config`).  It opens the input and the output once, for the server's life, and runs
at most one :class:`~server.live.session.LiveSession` at a time on them (``engage`` / ``park``;
``switch`` moves the running drive to another parameter set, bumpless; ``record_start`` /
``record_stop`` store the rows the drive was fed as a trajectory).

A watcher thread (``motiontune-live-watch``, :data:`FRAME_HZ`) samples the running session through
its public attributes: the drive's last output record (desired, produced, position, limiter flags),
the safety machine, the guard's events, the loop's own timing arrays.  It keeps the last
:data:`HISTORY_S` seconds of samples in a ring and the state of the last tick; the page's SSE stream
(``GET /api/live/events``) reads from there at its own pace, so a slow or closed browser loses frames,
never the base: the live loop never waits for the watcher, nor the watcher for a browser.  The watcher
also moves the 3D cab to the live pose.  While no session runs it drains the input itself, so the page
shows packets/s before anything is engaged.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections import deque
from typing import Any

import numpy as np
import numpy.typing as npt

from motioncore.live import InputFeed, moog
from motioncore.params import ParameterSet, Simulator
from motioncore.units import AXES, G0

from .config import LiveConfig

__all__ = ["LiveHub", "FRAME_HZ", "HISTORY_S"]

log = logging.getLogger("motiontune.live")
FloatArray = npt.NDArray[np.float64]

FRAME_HZ = 30.0
"""Samples (and state frames) per second the watcher takes: what a page can draw."""
HISTORY_S = 30.0
"""Seconds of samples kept for a page that (re)connects: the Live tab's trace window."""
MAX_SESSION_S = 7200.0
"""Preallocated history of a session (timing, recording): two hours at the session's rate."""
_RING = int(FRAME_HZ * HISTORY_S) + 60


class LiveHub:
    def __init__(self, cfg: LiveConfig, services: Any, viewer: Any = None) -> None:
        from motioncore.live import AxisMap
        from motioncore.live.axismap import MBE_IDENTITY

        from .config import INPUT_SCHEMES, OUTPUT_SCHEMES
        from .io import MoogOutput, ReplayInput, TemplateOutput, UdpInput, parse_url

        self.cfg = cfg
        self.services = services
        self.viewer = viewer
        self.sim: Simulator = services.simulator(cfg.simulator)
        self.limits = self.sim.position_limits()
        ie = parse_url(cfg.input, INPUT_SCHEMES, "--live-input")
        oe = parse_url(cfg.output, OUTPUT_SCHEMES, "--live-output")
        self.input_kind, self.output_kind = ie.scheme, oe.scheme
        default_map = MBE_IDENTITY if oe.scheme != "template" else "x,y,z,roll,pitch,yaw"
        amap = AxisMap(cfg.axis_map or default_map)
        try:
            self.inp: Any = ReplayInput(ie.path) if ie.scheme == "replay" else UdpInput(ie.scheme, ie.host, ie.port)
        except OSError as e:
            raise RuntimeError(f"--live-input {cfg.input}: cannot listen: {e.strerror}") from None
        if oe.scheme == "template":
            self.out: Any = TemplateOutput(oe, cfg.template or "", self.limits, amap)
        else:
            self.out = MoogOutput(oe.scheme, oe.host, oe.port, cfg.rate_hz, amap)
        mm, deg = (float(v) for v in cfg.ramp_speed.split(","))
        self.speeds = np.array([mm / 1000.0] * 3 + [math.radians(deg)] * 3)
        self.t0 = time.monotonic()
        self._lock = threading.RLock()
        self.session: Any = None
        self._engaging = False
        self.slot: str | None = None          # "a" | "b": the set the drive flies (as the page named it)
        self.set_name: str | None = None
        self.sessions = 0
        self._idle_feed = InputFeed()
        # samples: time (s since the hub started), desired, produced (heave as A+g), position, limiter flags
        self._t = np.zeros(_RING)
        self._des = np.zeros((_RING, 6))
        self._prod = np.zeros((_RING, 6))
        self._pos = np.zeros((_RING, 6))
        self._flags = np.zeros((_RING, 6), dtype=np.uint8)
        self.seq = 0                          # samples taken so far (the ring holds the last _RING)
        self.events: deque[dict[str, Any]] = deque(maxlen=500)
        self.n_events = 0                     # events so far (ids 1..n_events)
        self.state: dict[str, Any] = {}
        self.recording: dict[str, Any] | None = None
        self.last_record: dict[str, Any] | None = None
        self.cab_updates = 0
        self._pk_hist: deque[tuple[float, int]] = deque(maxlen=64)
        self._pk_last = -1
        self._pk_change = math.nan
        self._seen_tr = self._seen_guard = self._seen_sw = 0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.frames = 0

    # ---- life ----------------------------------------------------------------------------------
    def start(self) -> None:
        self._thread = threading.Thread(target=self._watch, name="motiontune-live-watch", daemon=True)
        self._thread.start()
        threading.Thread(target=self._warm, name="motiontune-live-warm", daemon=True).start()

    def _warm(self) -> None:
        """Compile (or load) the streaming drive now, so that the first Engage does not wait for it."""
        try:
            from motioncore.drive import DriveStream

            DriveStream(ParameterSet.uniform(0.5, 0.5), self.sim).step(np.array([0.0, 0.0, -G0, 0.0, 0.0, 0.0]))
        except Exception as e:  # noqa: BLE001
            log.warning("live: warm-up of the streaming drive failed: %s", e)

    def stop(self) -> None:
        s = self.session
        if s is not None and self.alive():
            s.park()
            s.join(10.0)
        self._stop.set()
        if self._thread is not None:
            self._thread.join(2.0)
        self.inp.close()
        self.out.close()

    def alive(self) -> bool:
        s = self.session
        return s is not None and not s.join(0)

    # ---- control (route threads) ----------------------------------------------------------------
    def engage(self, params: ParameterSet, slot: str) -> dict[str, Any]:
        from .session import LiveSession, SessionConfig

        with self._lock:
            if self.alive() or self._engaging:
                raise RuntimeError("a live session is running: park it first")
            self._engaging = True
        try:
            # built outside the lock (a first build may compile the drive): the watcher and the page go on
            cfg = SessionConfig(rate_hz=self.cfg.rate_hz, loss_timeout_s=self.cfg.loss_timeout_ms / 1000.0,
                                record="(dashboard)", speeds=self.speeds.copy(),
                                max_ticks=int(min(4_000_000, MAX_SESSION_S * self.cfg.rate_hz)))
            s = LiveSession(params, self.sim, self.inp, self.out, cfg, log=self._log)
        finally:
            with self._lock:
                self._engaging = False
        with self._lock:
            self._seen_tr = self._seen_guard = self._seen_sw = 0
            self.session, self.slot, self.set_name = s, slot, params.name
            self.sessions += 1
            self.recording = None
            self._event("engage", f"engage requested with set {slot.upper()} {params.name!r}", slot=slot)
            s.start()
        return self.snapshot(fresh=True)

    def park(self) -> dict[str, Any]:
        if self.recording is not None:
            try:
                self.record_stop()     # the rows fed until now; the washout to neutral is not the flight
            except RuntimeError:
                pass
        with self._lock:
            s = self.session
            if s is not None and self.alive():
                s.park()
                self._event("park", "park requested")
        return self.snapshot(fresh=True)

    def switch(self, params: ParameterSet, slot: str) -> dict[str, Any]:
        with self._lock:
            if not self.alive():
                raise RuntimeError("no live session is running: engage first")
            self.session.switch_params(params)
            self.slot, self.set_name = slot, params.name
            self._event("switch-request", f"switch to set {slot.upper()} {params.name!r}", slot=slot)
        return self.snapshot(fresh=True)

    def record_start(self, name: str) -> dict[str, Any]:
        with self._lock:
            s = self.session
            if not self.alive() or s.safety.state not in ("engaging", "running"):
                raise RuntimeError("recording needs an engaged session: engage first")
            if self.recording is not None:
                raise RuntimeError(f"already recording {self.recording['name']!r}")
            self.recording = {"name": name, "k0": int(s.n_rec), "t": self._now(), "misses0": int(s.misses),
                              "wall0": time.monotonic()}
            self._event("record", f"recording {name!r}")
        return self.snapshot(fresh=True)

    def record_stop(self) -> dict[str, Any]:
        """Store the rows fed to the drive since ``record_start`` as a trajectory; its metadata."""
        import motioncore as mc

        with self._lock:
            rec, s = self.recording, self.session
            if rec is None or s is None:
                raise RuntimeError("not recording")
            self.recording = None
            k0, k1 = rec["k0"], int(s.n_rec)
            rows = np.array(s.rec_in[k0:k1], dtype=np.float64)
            missed = int(s.misses) - rec["misses0"]
            wall = time.monotonic() - rec["wall0"]
        if rows.shape[0] < 2:
            self.last_record = {"name": rec["name"], "stored": False, "why": "fewer than 2 rows were fed to the drive"}
            self._event("record-end", f"recording {rec['name']!r} not stored: too short")
            return self.last_record
        t = np.arange(rows.shape[0], dtype=np.float64) * s.dt
        traj = mc.Trajectory(t, rows, name=rec["name"])
        meta = self.services.store.add_trajectory(traj, f"live {self.input_kind} {self.cfg.input}")
        out: dict[str, Any] = dict(meta.to_dict())
        # one row per command sent: a slot the loop missed (a late machine) sent none and fed none
        out.update(stored=True, adapter=self.input_kind, source=self.cfg.input, rows=int(rows.shape[0]),
                   missed_slots=missed, wall_s=round(wall, 3))
        self.last_record = out
        self._event("record-end", f"recorded {rec['name']!r}: {meta.duration_s:.1f} s, stored as {meta.id}",
                    trajectory=meta.id)
        return out

    # ---- what the page sees ------------------------------------------------------------------
    def _now(self) -> float:
        return round(time.monotonic() - self.t0, 4)

    def _log(self, msg: str) -> None:
        log.info("live: %s", msg)

    def _event(self, kind: str, text: str, t: float | None = None, **more: Any) -> None:
        self.n_events += 1
        self.events.append({"id": self.n_events, "t": self._now() if t is None else round(t, 4), "kind": kind,
                            "text": text, **more})

    def events_after(self, eid: int) -> list[dict[str, Any]]:
        return [e for e in list(self.events) if e["id"] > eid]

    def samples_after(self, seq: int, most: int = _RING - 30) -> tuple[int, dict[str, Any] | None]:
        """The samples after number ``seq`` (at most ``most``: a client that fell behind skips the oldest)."""
        with self._lock:
            n = self.seq
            start = max(seq, n - most, 0)
            if start >= n:
                return n, None
            idx = np.arange(start, n) % _RING
            out = {"t": np.round(self._t[idx], 4).tolist(),
                   **{f"d_{a}": np.round(self._des[idx, i], 5).tolist() for i, a in enumerate(AXES)},
                   **{f"p_{a}": np.round(self._prod[idx, i], 5).tolist() for i, a in enumerate(AXES)},
                   **{f"x_{a}": np.round(self._pos[idx, i], 6).tolist() for i, a in enumerate(AXES)},
                   "flags": [int(v) for v in np.bitwise_or.reduce(self._flags[idx], axis=1)]}
        return n, out

    def snapshot(self, fresh: bool = False) -> dict[str, Any]:
        """The state of the watcher's last tick (``fresh``: of now)."""
        with self._lock:
            return self._state(time.monotonic()) if fresh or not self.state else dict(self.state)

    def config_public(self) -> dict[str, Any]:
        return {**self.cfg.public(), "input_kind": self.input_kind, "output_kind": self.output_kind,
                "simulator_name": self.sim.name, "frame_hz": FRAME_HZ, "history_s": HISTORY_S,
                "limits": dict(zip(AXES, (float(v) for v in self.limits), strict=True))}

    def _base_state(self) -> str:
        st = getattr(self.out, "state", None)
        if self.output_kind == "template":
            return "engaged" if getattr(self.out, "engaged", False) else "ready (no status from a template output)"
        if st is None:
            return "unknown (no status message yet)"
        return moog.MBE_STATES.get(int(st), f"state {st}")

    def _timing(self, s: Any) -> dict[str, Any]:
        n = int(s.n_ticks)
        w = max(2, int(self.cfg.rate_hz))                     # the last second of ticks
        sends = np.array(s.sends[max(0, n - w):n])
        comp = np.array(s.compute[max(0, n - w):n]) * 1e3
        jit = np.abs(np.diff(sends) - s.dt) * 1e3 if sends.size > 2 else np.zeros(0)
        nl = int(s.n_lat)
        lat = np.array(s.latency[max(0, nl - 60):nl]) * 1e3  # the last 60 packets served (1 s at 60 Hz)

        def pct(a: FloatArray) -> dict[str, float | None]:
            if a.size == 0:
                return {"p50": None, "p99": None}
            return {"p50": round(float(np.percentile(a, 50)), 3), "p99": round(float(np.percentile(a, 99)), 3)}

        return {"latency_ms": pct(lat), "jitter_ms": pct(jit), "compute_ms": pct(comp), "ticks": n,
                "deadline_misses": int(s.misses)}

    def _state(self, now: float) -> dict[str, Any]:
        s = self.session
        alive = self.alive()
        rate = 0.0
        if len(self._pk_hist) >= 2:
            (ta, pa), (tb, pb) = self._pk_hist[0], self._pk_hist[-1]
            rate = (pb - pa) / (tb - ta) if tb > ta else 0.0
        age = None if math.isnan(self._pk_change) else round(now - self._pk_change, 3)
        st: dict[str, Any] = {
            "t": round(now - self.t0, 4), "running": alive, "sessions": self.sessions,
            "input": {"adapter": self.input_kind, "address": self.cfg.input, "packets": int(self.inp.packets),
                      "packets_per_s": round(rate, 1), "last_packet_age_s": age,
                      "refused": sum(self.inp.refused.values())},
            "output": {"kind": self.output_kind, "address": self.cfg.output, "base_state": self._base_state(),
                       "packets": int(self.out.packets)},
            "simulator": self.sim.name, "rate_hz": self.cfg.rate_hz, "slot": self.slot, "set": self.set_name,
            "recording": None if self.recording is None else
            {"name": self.recording["name"], "since_s": round(now - self.t0 - self.recording["t"], 2)},
            "last_record": self.last_record, "cab_updates": self.cab_updates, "samples": self.seq,
            "events": self.n_events,
        }
        if s is not None:
            snap = s.snapshot()
            st.update(state=snap["state"], phase=snap["phase"], phase_left_s=snap["phase_left_s"],
                      mode=snap["mode"], pose=snap["pose"],
                      guard_events=snap["guard_events"], switching=bool(s.stream.switching),
                      travel={a: round(abs(float(s.cmd[i])) / float(self.limits[i]), 4) for i, a in enumerate(AXES)},
                      timing=self._timing(s), error=repr(s.error) if s.error else None)
        else:
            st.update(state="idle", phase=None, phase_left_s=None, mode=None, pose=None, guard_events=0, switching=False,
                      travel=None, timing=None, error=None)
        return st

    # ---- the watcher ---------------------------------------------------------------------------
    def _watch(self) -> None:
        period = 1.0 / FRAME_HZ
        t_next = time.monotonic()
        was_alive = False
        while not self._stop.is_set():
            t_next += period
            delay = t_next - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            else:
                t_next = time.monotonic()      # late: no catching up in a burst
            try:
                was_alive = self._tick(was_alive)
            except Exception:  # noqa: BLE001 - keep watching
                log.exception("live watcher")
                time.sleep(0.5)

    def _tick(self, was_alive: bool) -> bool:
        now = time.monotonic()
        with self._lock:
            s = self.session
            alive = self.alive()
            if not alive:
                self.inp.poll(self._idle_feed, now)    # nobody else reads the socket: count what arrives
                self.out.poll()
            pk = int(self.inp.packets)
            if pk != self._pk_last:
                self._pk_change, self._pk_last = now, pk
            self._pk_hist.append((now, pk))
            while self._pk_hist and now - self._pk_hist[0][0] > 1.0 and len(self._pk_hist) > 2:
                self._pk_hist.popleft()
            if s is not None:
                self._collect(s, now, alive)
            ended = was_alive and not alive
            if ended:
                self._event("ended", f"session ended: {s.safety.state}")
            self.state = self._state(now)
            self.frames += 1
            pose = np.array(s.cmd) if (s is not None and alive) else None
        if ended and self.recording is not None:    # the session parked by itself (input lost, a fault)
            try:
                self.record_stop()
            except Exception as e:  # noqa: BLE001 - said on the page
                self._event("record-end", f"recording not stored: {e}")
        if pose is not None and self.viewer is not None:
            try:
                self.viewer.show_pose(pose)
                self.cab_updates += 1
            except Exception as e:  # noqa: BLE001 - the cab is a view
                log.debug("live cab: %s", e)
        return alive

    def _collect(self, s: Any, now: float, alive: bool) -> None:
        # the safety machine's transitions, the guard's events and the parameter switches, as they happen
        tr = s.safety.transitions
        while self._seen_tr < len(tr):
            x = tr[self._seen_tr]
            self._event("state", f"{x['from']} → {x['to']}: {x['reason']}", to=x["to"])
            self._seen_tr += 1
        ge = s.guard.events
        while self._seen_guard < len(ge):
            g = ge[self._seen_guard].as_dict()
            self._event("guard", f"envelope guard: {g['axis']} {g['kind']} {float(g['value']):.4g} beyond "
                                 f"{float(g['limit']):.4g} (SI)", detail=g)
            self._seen_guard += 1
        sw = s.switches
        while self._seen_sw < len(sw):
            x = sw[self._seen_sw]
            self._event("switch", f"switched to {x['name']!r}", t=s.t_start + x["t"] - self.t0, name=x["name"],
                        slot=self.slot)
            self._seen_sw += 1
        if not alive or s.mode.value not in ("drive", "rest"):
            return
        o = s.stream.out
        i = self.seq % _RING
        self._t[i] = now - self.t0
        self._des[i] = o["desired"]
        self._prod[i] = o["produced"]
        self._des[i, 2] += G0
        self._prod[i, 2] += G0
        self._pos[i] = o["position"]
        self._flags[i] = o["flags"]          # (not o.flags: a record's .flags is numpy's own)
        self.seq += 1
