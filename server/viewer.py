"""The 3D cab viewer: a viser scene beside the FastAPI app.

Scene: the simulator's translational travel envelope as 12 line segments (a box of ±position
limits), the cab as a frame ``/cab`` with a box child, and in viser's own panel a play/pause
button and a time slider.  ``load_scene`` runs the drive and keeps cab positions and attitudes
at :data:`FPS`; ``set_time`` moves the cab; the page polls ``state`` to keep its cursor in step.

Axes.  The core uses body axes x forward, y right, z down (NED-like) and Euler angles roll φ,
pitch θ, yaw ψ applied 3-2-1 (R = Rz(ψ)·Ry(θ)·Rx(φ)).  viser is z up.  We show the scene in
a frame rotated 180° about x: (x, y, z)_viser = (x, −y, −z)_core, so forward stays forward,
right becomes viser's −y (left is +y) and down becomes −z.  A rotation R becomes C·R·C with
C = diag(1, −1, −1); for a quaternion (w, x, y, z) that is (w, x, −y, −z).

viser runs in its own thread with its own event loop; GUI callbacks run on viser's threads, so
shared state is guarded by a lock and nothing here touches FastAPI objects.
"""

from __future__ import annotations

import logging
import threading
import time
from typing import Any

import numpy as np
import numpy.typing as npt

import motioncore as mc

__all__ = ["CabViewer", "euler321_to_wxyz", "core_to_viser_position", "core_to_viser_wxyz", "envelope_segments",
           "FPS"]

log = logging.getLogger("motiontune.viewer")

FloatArray = npt.NDArray[np.float64]
FPS = 30.0
CAB_DIMENSIONS_M = (1.2, 0.9, 0.7)


def euler321_to_wxyz(roll: FloatArray, pitch: FloatArray, yaw: FloatArray) -> FloatArray:
    """(N, 4) unit quaternions (w, x, y, z) of R = Rz(yaw)·Ry(pitch)·Rx(roll), angles in rad (N,)."""
    cr, sr = np.cos(roll / 2), np.sin(roll / 2)
    cp, sp = np.cos(pitch / 2), np.sin(pitch / 2)
    cy, sy = np.cos(yaw / 2), np.sin(yaw / 2)
    return np.column_stack([
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    ])


def core_to_viser_position(p: FloatArray) -> FloatArray:
    """(..., 3) core (x fwd, y right, z down) -> viser (x fwd, y left, z up)."""
    out: FloatArray = np.asarray(p, dtype=np.float64) * np.array([1.0, -1.0, -1.0])
    return out


def core_to_viser_wxyz(q: FloatArray) -> FloatArray:
    """(..., 4) quaternion in core axes -> the same rotation seen in viser axes (w, x, -y, -z)."""
    out: FloatArray = np.asarray(q, dtype=np.float64) * np.array([1.0, 1.0, -1.0, -1.0])
    return out


def envelope_segments(limits_m: FloatArray) -> FloatArray:
    """(12, 2, 3) edges of the box ±limits (x, y, z), symmetric so the same in both frames."""
    lx, ly, lz = (float(v) for v in limits_m[:3])
    corners = np.array([[sx * lx, sy * ly, sz * lz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    edges = []
    for i in range(8):
        for j in range(i + 1, 8):
            if int(np.sum(corners[i] != corners[j])) == 1:
                edges.append((corners[i], corners[j]))
    return np.array(edges)


class CabViewer:
    def __init__(self, services: Any, host: str = "127.0.0.1", port: int = 0, public_host: str = "127.0.0.1") -> None:
        self.services = services
        self.host = host
        self.requested_port = port
        self.public_host = public_host
        self.server: Any = None
        self.port: int | None = None
        self._lock = threading.RLock()
        self._t = 0.0
        self._playing = False
        self._duration = 0.0
        self._frames_t: FloatArray = np.zeros(1)
        self._frames_pos: FloatArray = np.zeros((1, 3))
        self._frames_wxyz: FloatArray = np.array([[1.0, 0.0, 0.0, 0.0]])
        self._loaded = False
        self._scene_info: dict[str, Any] = {}
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._last_slider = 0.0

    @property
    def url(self) -> str | None:
        return f"http://{self.public_host}:{self.port}/" if self.port else None

    # lifecycle -------------------------------------------------------------------------
    def start(self) -> None:
        import viser

        srv = viser.ViserServer(host=self.host, port=self.requested_port, verbose=False)
        self.server = srv
        self.port = int(srv.get_port())
        srv.scene.set_up_direction("+z")
        # compact, collapsible controls: the dashboard embeds this page in a small card
        srv.gui.configure_theme(control_layout="collapsible", control_width="small", show_share_button=False)
        self._envelope(mc.load_simulator("vms").position_limits())
        self._cab = srv.scene.add_frame("/cab", show_axes=True, axes_length=0.6, axes_radius=0.02)
        srv.scene.add_box("/cab/body", color=(70, 130, 200), dimensions=CAB_DIMENSIONS_M, opacity=0.85)
        self._play = srv.gui.add_button("Play", icon=None)
        self._slider = srv.gui.add_slider("time [s]", min=0.0, max=1.0, step=0.01, initial_value=0.0)
        self._play.on_click(self._on_play)
        self._slider.on_update(self._on_slider)
        self._thread = threading.Thread(target=self._run, name="motiontune-viewer-play", daemon=True)
        self._thread.start()
        log.info("3D viewer on %s", self.url)

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=1.0)
        if self.server is not None:
            try:
                self.server.stop()
            except Exception:  # noqa: BLE001
                pass

    # scene -----------------------------------------------------------------------------
    def _envelope(self, limits: FloatArray) -> None:
        seg = envelope_segments(limits)
        self.server.scene.add_line_segments("/envelope", points=seg, colors=(220, 220, 220), thickness=0.02)

    def load_scene(self, traj: mc.Trajectory, params: mc.ParameterSet, sim: mc.Simulator,
                   info: dict[str, Any] | None = None) -> dict[str, Any]:
        """Run the drive and show it: frames at :data:`FPS`, envelope of ``sim``; the cab goes to t = 0."""
        res = mc.drive(traj, params, sim)
        t0 = float(res.time[0])
        tt = res.time - t0
        duration = float(tt[-1])
        ft = np.arange(0.0, duration + 1e-9, 1.0 / FPS)
        pos = np.column_stack([np.interp(ft, tt, res.position[:, i]) for i in range(3)])
        ang = np.column_stack([np.interp(ft, tt, res.position[:, i]) for i in range(3, 6)])
        wxyz = core_to_viser_wxyz(euler321_to_wxyz(ang[:, 0], ang[:, 1], ang[:, 2]))
        with self._lock:
            self._frames_t, self._frames_pos, self._frames_wxyz = ft, core_to_viser_position(pos), wxyz
            self._duration = duration
            self._loaded = True
            self._playing = False
            self._t = 0.0
            self._scene_info = dict(info or {})
        with self.server.atomic():
            self._envelope(sim.position_limits())
            self._slider.max = max(duration, 0.01)
            self._play.label = "Play"
        self._show(0.0, update_slider=True)
        return self.state()

    def _show(self, t: float, update_slider: bool) -> None:
        with self._lock:
            i = int(np.clip(round(t * FPS), 0, self._frames_t.size - 1))
            p, q = self._frames_pos[i], self._frames_wxyz[i]
        with self.server.atomic():
            self._cab.position = np.asarray(p, dtype=np.float64)
            self._cab.wxyz = np.asarray(q, dtype=np.float64)
            if update_slider:
                self._slider.value = round(float(t), 2)  # type: ignore[misc]

    def set_time(self, t: float) -> dict[str, Any]:
        with self._lock:
            t = float(min(max(0.0, t), self._duration))
            self._t = t
        self._show(t, update_slider=True)
        return self.state()

    def set_playing(self, playing: bool) -> dict[str, Any]:
        with self._lock:
            if playing and self._t >= self._duration:
                self._t = 0.0
            self._playing = bool(playing) and self._loaded
        self._play.label = "Pause" if self._playing else "Play"
        return self.state()

    def state(self) -> dict[str, Any]:
        with self._lock:
            return {"t": round(self._t, 4), "playing": self._playing, "duration": self._duration,
                    "loaded": self._loaded, **self._scene_info}

    # GUI callbacks (viser threads) -------------------------------------------------------
    def _on_play(self, event: Any) -> None:
        with self._lock:
            playing = self._playing
        self.set_playing(not playing)

    def _on_slider(self, event: Any) -> None:
        if getattr(event, "client", None) is None:
            return  # our own update
        with self._lock:
            self._t = float(min(max(0.0, float(self._slider.value)), self._duration))
            t = self._t
        self._show(t, update_slider=False)

    def _run(self) -> None:
        last = time.monotonic()
        while not self._stop.is_set():
            time.sleep(1.0 / FPS)
            now = time.monotonic()
            dt, last = now - last, now
            with self._lock:
                if not self._playing:
                    continue
                self._t = min(self._t + dt, self._duration)
                t = self._t
                if t >= self._duration:
                    self._playing = False
            slider = now - self._last_slider >= 0.1 or not self._playing
            if slider:
                self._last_slider = now
            try:
                self._show(t, update_slider=slider)
                if not self._playing:
                    self._play.label = "Play"
            except Exception:  # noqa: BLE001 - keep the playback thread alive
                log.exception("viewer frame update failed")
                time.sleep(0.5)
