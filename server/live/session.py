"""A live session: the real-time loop in its own thread, preallocated buffers, its own timing figures.

:class:`LiveSession` owns one input, one output, the streaming drive (``motioncore.drive.DriveStream``),
the envelope guard and the safety machine.  ``start()`` runs the loop in a dedicated thread (never on
an event loop); ``park()`` asks for a controlled park; ``switch_params()`` changes the parameter set
bumplessly at the next tick; ``snapshot()`` is a JSON-able state for a dashboard; ``summary()`` the
figures at the end.  A server can own one session the same way the CLI does.
"""

from __future__ import annotations

import gc
import json
import math
import os
import queue
import sys
import threading
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from motioncore.live import REST, EnvelopeGuard, InputFeed, Mode, Safety
from motioncore.live.safety import DEFAULT_SPEEDS
from motioncore.params import ParameterSet, Simulator
from motioncore.units import AXES

from .io import Input, Output

FloatArray = npt.NDArray[np.float64]


@dataclass
class SessionConfig:
    rate_hz: float
    loss_timeout_s: float = 0.2
    duration_s: float | None = None
    record: str | None = None
    speeds: FloatArray = field(default_factory=lambda: DEFAULT_SPEEDS.copy())
    guard_slack: float = 1.05
    max_ticks: int = 4_000_000        # preallocated history (timing, recording): 66 min at 1 kHz
    # real time (docs/live.md, "Real time"): the loop sleeps until spin_s before each deadline, then spins
    # on the clock; realtime: ask for SCHED_FIFO (priority rt_priority) for the loop's thread, quietly
    # falling back to the normal scheduler; cpu: pin the loop's thread to that CPU (None: not pinned)
    spin_s: float | None = None       # None: min(0.3 ms, a quarter period)
    realtime: bool = True
    rt_priority: int = 10
    cpu: int | None = None


def _pct(a: FloatArray) -> dict[str, float | None]:
    if a.size == 0:
        return {"p50": None, "p99": None}
    return {"p50": round(float(np.percentile(a, 50)), 4), "p99": round(float(np.percentile(a, 99)), 4)}


class LiveSession:
    def __init__(self, params: ParameterSet, sim: Simulator, inp: Input, out: Output, cfg: SessionConfig,
                 log: Any = None) -> None:
        from motioncore.drive import DriveStream

        self.cfg = cfg
        # the drive runs at the output rate: one drive step per command sent, and always with the
        # operational limiter (its position stage keeps the cab inside the travel limits within the
        # acceleration and jerk limits): a base flies what no optimisation has seen, so the optimiser's
        # mode (no position stage: the travel constraint holds the tuned run only) is not flown
        self.sim = replace(sim, rate_hz=float(cfg.rate_hz), limiter_mode="operational")
        self.params = params
        self.stream = DriveStream(params, self.sim)
        self.dt = float(self.stream.dt)
        self.inp, self.out = inp, out
        self.feed = InputFeed()
        eff = params.apply(self.sim)
        self.guard = EnvelopeGuard.for_simulator(eff, self.dt, cfg.guard_slack)
        # ramps brake and move within the drive's own braking (the braking fraction of each acceleration limit)
        brake = eff.braking_fraction * np.array([lim.acceleration for lim in eff.limits], dtype=np.float64)
        self.safety = Safety(np.asarray(self.stream.neutral, dtype=np.float64), cfg.speeds, period=self.dt,
                             accels=brake)
        # the loop never writes itself (a write to a slow pipe or disk would stall a tick): it queues,
        # and a logger thread calls ``log``
        self.log = log or (lambda msg: None)
        self._logq: queue.SimpleQueue[str | None] = queue.SimpleQueue()
        n = cfg.max_ticks
        self.compute = np.zeros(n)
        self.latency = np.zeros(n)
        self.sends = np.zeros(n)
        self.rec_in = np.zeros((n, 6)) if cfg.record else np.zeros((1, 6))
        self.n_ticks = self.n_lat = self.n_rec = 0
        self.misses = 0
        self.max_pause = 0.0
        self.max_pause_at = 0.0
        self.cmd = np.zeros(6)
        self.prev_cmd = np.zeros(6)
        self.vel = np.zeros(6)
        self.rest = REST.copy()
        self._stop = threading.Event()
        self._pending: ParameterSet | None = None
        self._thread: threading.Thread | None = None
        self.error: BaseException | None = None
        self.guard_tripped = False
        self.switches: list[dict[str, Any]] = []
        self.mode = Mode.IDLE
        self._last_rx: float | None = None
        self._unserved_rx: float | None = None
        self.t_start = 0.0
        self.cpu0 = self.cpu_s = self.wall_s = self.loop_cpu_s = 0.0
        self.spin_s = float(cfg.spin_s) if cfg.spin_s is not None else min(3e-4, 0.25 * self.dt)
        if not 0.0 <= self.spin_s < self.dt:
            raise ValueError(f"spin_s: must be 0 <= spin_s < the period ({self.dt * 1e3:g} ms), got {cfg.spin_s}")
        self.realtime: dict[str, Any] = {}

    # ---- control (any thread) ------------------------------------------------------------------
    def start(self) -> None:
        self._thread = threading.Thread(target=self._run, name="motiontune-live", daemon=True)
        self._thread.start()

    def park(self) -> None:
        self._stop.set()

    def switch_params(self, params: ParameterSet) -> None:
        self._pending = params

    def join(self, timeout: float | None = None) -> bool:
        """Wait for the loop to end; True once it has.  A caller on the same process should block here
        (or elsewhere) rather than poll with short timeouts: each wake-up takes the GIL from the loop."""
        assert self._thread is not None
        self._thread.join(timeout)
        return not self._thread.is_alive()

    def snapshot(self) -> dict[str, Any]:
        left = self.safety.phase_left(self.n_ticks * self.dt)
        return {"state": self.safety.state, "phase": self.safety.phase, "mode": self.mode.value,
                "phase_left_s": None if left is None else round(left, 1),
                "pose": dict(zip(AXES, (float(v) for v in self.cmd), strict=True)),
                "packets_in": self.inp.packets, "packets_out": self.out.packets, "deadline_misses": self.misses,
                "guard_events": self.guard.n_events}

    # ---- the loop --------------------------------------------------------------------------------
    def _realtime(self) -> dict[str, Any]:
        """Ask for what the machine permits, in the loop's own thread (each call acts on the calling thread
        on Linux): SCHED_FIFO, no timer slack, a CPU.  Every refusal is quiet and reported."""
        cfg = self.cfg
        rt: dict[str, Any] = {"policy": "SCHED_OTHER", "cpu": None, "timer_slack_ns": None,
                              "spin_us": round(self.spin_s * 1e6, 1), "gc": "frozen and disabled in the loop"}
        if cfg.realtime:
            try:
                os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(cfg.rt_priority))
                rt["policy"] = f"SCHED_FIFO {cfg.rt_priority}"
            except (AttributeError, OSError) as e:
                rt["policy"] = f"SCHED_OTHER (SCHED_FIFO refused: {getattr(e, 'strerror', None) or e})"
            try:   # prctl(PR_SET_TIMERSLACK, 1 ns): sleeps end when asked, not up to 50 us later
                import ctypes

                libc = ctypes.CDLL(None, use_errno=True)
                if libc.prctl(29, 1, 0, 0, 0) == 0:
                    rt["timer_slack_ns"] = int(libc.prctl(30, 0, 0, 0, 0))
            except (OSError, AttributeError):
                pass
        if cfg.cpu is not None:
            try:
                os.sched_setaffinity(0, {cfg.cpu})
                rt["cpu"] = cfg.cpu
            except (AttributeError, OSError, ValueError) as e:
                rt["cpu"] = f"not pinned ({getattr(e, 'strerror', None) or e})"
        return rt

    def _logger(self) -> None:
        while True:
            msg = self._logq.get()
            if msg is None:
                return
            self.log(msg)

    def _run(self) -> None:
        # touch every page of the history now: a first touch in the loop is a page fault (with
        # transparent huge pages, a 2 MB page zeroed or compacted) in the middle of a tick
        for a in (self.compute, self.latency, self.sends, self.rec_in):
            a.fill(0.0)
        logger = threading.Thread(target=self._logger, name="motiontune-live-log", daemon=True)
        logger.start()
        gc_was = gc.isenabled()
        gc.collect()
        gc.freeze()    # what exists now is never scanned again: a collection elsewhere in the process is short
        gc.disable()   # a collection is a pause of milliseconds; nothing in the loop makes cycles
        switch = sys.getswitchinterval()
        try:
            self.realtime = self._realtime()
            if self.cfg.realtime:
                # another thread running Python keeps the GIL up to the switch interval (5 ms by default)
                # once the loop asks for it: 0.5 ms while a session runs (restored after)
                sys.setswitchinterval(min(switch, 5e-4))
                self.realtime["gil_switch_interval_ms"] = round(sys.getswitchinterval() * 1e3, 3)
            self._loop()
        except BaseException as e:   # noqa: BLE001 - reported by the caller
            self.error = e
            self.safety.state = "fault"
            self.safety.transitions.append({"t": round(time.monotonic() - self.t_start, 4), "from": "?",
                                            "to": "fault", "reason": f"loop error: {e!r}"})
        finally:
            self._logq.put(None)
            logger.join(5.0)
            sys.setswitchinterval(switch)
            gc.unfreeze()
            if gc_was:
                gc.enable()

    def _loop(self) -> None:
        period = self.dt
        clock = time.monotonic
        sleep = time.sleep
        inp, out, feed, guard, safety, stream = self.inp, self.out, self.feed, self.guard, self.safety, self.stream
        cmd, prev, vel = self.cmd, self.prev_cmd, self.vel
        loss = self.cfg.loss_timeout_s
        cap = self.cfg.max_ticks
        record = self.cfg.record is not None
        self.t_start = t0 = clock()
        self.cpu0 = time.process_time()
        thr0 = time.thread_time()
        t_next = t0 + period
        n_tr = 0
        t_end = t0 + self.cfg.duration_s if self.cfg.duration_s is not None else math.inf
        last_send = math.nan
        spin = self.spin_s
        pos = stream.position
        while True:
            # sleep until a margin before the deadline (a wake-up is late by tens of microseconds, more
            # under load), then spin on the clock to the deadline itself
            wait = t_next - clock() - spin
            if wait > 0.0:
                sleep(wait)
            ts = clock()
            while ts < t_next:
                ts = clock()
            late = ts - t_next
            if late > period:                     # a whole slot passed: count it, keep the grid
                skipped = int(late / period)
                self.misses += skipped
                t_next += skipped * period
            rx = inp.poll(feed, ts)
            if rx is not None:
                self._last_rx = rx
                if self._unserved_rx is None:
                    self._unserved_rx = rx
            out.poll()
            ready, engaged, fault = out.status()
            fresh = self._last_rx is not None and (ts - self._last_rx) <= loss
            stop = self._stop.is_set() or ts >= t_end
            # the command clock: one period per command sent. The drive steps once per command; the ramps
            # advance on the same clock, so a tick the machine could not make late never makes a pose jump
            tg = self.n_ticks * period
            mode = safety.tick(tg, input_fresh=fresh, base_ready=ready, base_engaged=engaged,
                               base_fault=fault, stop=stop, guard_tripped=self.guard_tripped, pose=prev,
                               velocity=vel)
            self.mode = mode
            while n_tr < len(safety.transitions):
                tr = safety.transitions[n_tr]
                tr["t"] = round(ts - t0, 4)          # wall time since start; the machine runs on command time
                self._logq.put(f"state {tr['from']} -> {tr['to']} at {tr['t']:.2f} s: {tr['reason']}")
                n_tr += 1
            if mode is Mode.DONE:
                break
            word = "null"
            if mode is Mode.DRIVE or mode is Mode.REST:
                if self._pending is not None:
                    new, self._pending = self._pending, None
                    try:
                        stream.set_params(new)       # bumpless: states carry over, settings blend
                        self.params = new
                        self.switches.append({"t": round(ts - t0, 4), "k": self.n_rec, "name": new.name})
                        self._logq.put(f"parameter set switched to {new.name!r} at {ts - t0:.2f} s")
                    except ValueError as e:
                        self._logq.put(f"parameter switch refused: {e}")
                # the stream's first step starts at the steady state of its sample (tilt at its target):
                # a first step on rest input keeps the start at neutral at rest, continuous with the ramp
                u = feed.row if mode is Mode.DRIVE and stream.k > 0 else self.rest
                stream.step(u)
                cmd[:] = pos                          # stream.position: a view of its output, made once
                if record and self.n_rec < cap:
                    self.rec_in[self.n_rec] = u
                    self.n_rec += 1
            elif mode is Mode.RAMP:
                safety.ramp.at(tg, cmd)
            elif mode is Mode.ENGAGE:
                word = "engage"
                cmd[:] = 0.0
            elif mode is Mode.DISENGAGE:
                word = "disengage"
                cmd[:] = 0.0
            else:
                cmd[:] = 0.0
            if guard.check(cmd, ts - t0) and safety.state in ("running", "engaging"):
                if not self.guard_tripped:
                    self._logq.put(f"envelope guard: {guard.events[-1].as_dict() if guard.events else ''}; parking")
                self.guard_tripped = True
            out.send(word, cmd)
            t_send = clock()
            np.subtract(cmd, prev, out=vel)
            vel /= period
            prev[:] = cmd
            i = self.n_ticks
            if i < cap:
                self.compute[i] = t_send - ts
                self.sends[i] = t_send
                self.n_ticks = i + 1
            if self._unserved_rx is not None and (mode is Mode.DRIVE):
                if self.n_lat < cap:
                    self.latency[self.n_lat] = t_send - self._unserved_rx
                    self.n_lat += 1
                self._unserved_rx = None
            elif mode is not Mode.DRIVE:
                self._unserved_rx = None
            if not math.isnan(last_send):
                gap = t_send - last_send
                if gap > self.max_pause:
                    self.max_pause = gap
                    self.max_pause_at = t_send - t0
            last_send = t_send
            t_next += period
        self.cpu_s = time.process_time() - self.cpu0
        self.loop_cpu_s = time.thread_time() - thr0
        self.wall_s = clock() - t0

    # ---- results ---------------------------------------------------------------------------------
    def write_record(self) -> dict[str, Any] | None:
        if self.cfg.record is None:
            return None
        import motioncore as mc
        from motioncore.trajectory import write_trajectory

        n = self.n_rec
        path = Path(self.cfg.record)
        if n < 2:
            return {"path": str(path), "rows": n, "written": False,
                    "why": "fewer than 2 commands were sent while engaged"}
        t = np.arange(n, dtype=np.float64) * self.dt
        write_trajectory(mc.Trajectory(t, self.rec_in[:n].copy(), name=path.stem), path, units="si")
        out: dict[str, Any] = {"path": str(path), "rows": n, "rate_hz": self.cfg.rate_hz}
        # the simulator at the session's rate: `motiontune drive REC.csv --simulator REC.sim.json` reproduces
        simp = path.with_suffix(".sim.json")
        simp.write_text(json.dumps(self.sim.to_dict(), indent=1), encoding="utf-8")
        out["simulator"] = str(simp)
        return out

    def summary(self) -> dict[str, Any]:
        n = self.n_ticks
        sends = self.sends[:n]
        jit = np.abs(np.diff(sends) - self.dt) * 1e3 if n > 2 else np.zeros(0)
        refused = dict(self.inp.refused)
        return {
            "packets_in": self.inp.packets,
            "packets_accepted": self.feed.accepted,
            "packets_refused": refused,
            "packets_duplicate": self.inp.duplicates,
            "packets_out": self.out.packets,
            "deadline_misses": self.misses,
            "latency_ms": _pct(self.latency[: self.n_lat] * 1e3),
            "compute_ms": _pct(self.compute[:n] * 1e3),
            "period_jitter_ms": _pct(jit),
            "max_pause_ms": round(self.max_pause * 1e3, 3),
            "max_pause_at_s": round(self.max_pause_at, 3),
            "states": self.safety.transitions,
            "final_state": self.safety.state,
            "guard_events": [e.as_dict() for e in self.guard.events],
            "guard_event_count": self.guard.n_events,
            "rate_hz": self.cfg.rate_hz,
            "param_switches": self.switches,
            "cpu_pct": round(100.0 * self.cpu_s / self.wall_s, 1) if self.wall_s > 0 else None,
            "loop_cpu_pct": round(100.0 * self.loop_cpu_s / self.wall_s, 1) if self.wall_s > 0 else None,
            "realtime": self.realtime,
            "error": repr(self.error) if self.error else None,
        }
