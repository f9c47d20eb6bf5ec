"""The 3D cab viewer: a viser scene beside the FastAPI app.

Scene: the simulator's translational travel envelope as 12 line segments (a box of ±position
limits; for a hexapod the reachable workspace and the six legs), the cab as a frame ``/cab`` with a box child; the page has the one play/pause and time
control (``set_playing`` / ``set_time``); viser's own panel is minimised.  ``load_scene`` runs the drive and keeps cab positions and attitudes
at :data:`FPS`; ``set_time`` moves the cab; the page polls ``state`` to keep its cursor in step.

Axes.  The core uses body axes x forward, y right, z down (NED-like) and Euler angles roll φ,
pitch θ, yaw ψ applied 3-2-1 (R = Rz(ψ)·Ry(θ)·Rx(φ)).  viser is z up.  We show the scene in
a frame rotated 180° about x: (x, y, z)_viser = (x, −y, −z)_core, so forward stays forward,
right becomes viser's −y (left is +y) and down becomes −z.  A rotation R becomes C·R·C with
C = diag(1, −1, −1); for a quaternion (w, x, y, z) that is (w, x, −y, −z).

viser runs in its own thread with its own event loop; GUI callbacks run on viser's threads, so
shared state is guarded by a lock and nothing here touches FastAPI objects.  Scene loads are
ticketed in arrival order (:meth:`CabViewer.request_scene`): one overtaken by a newer request is
dropped, and a load swaps the frames and redraws under the lock, so two quick simulator switches end on
the last one, never on a mix.  ``state()["scene"]`` says what is drawn (simulator, envelope kind and
segment count, legs shown).
"""

from __future__ import annotations

import contextlib
import io
import logging
import secrets
import threading
import time
from collections.abc import Iterator
from typing import Any

import numpy as np
import numpy.typing as npt

import motioncore as mc

from .hexapod_scene import envelope_segments_hexapod, leg_colours, leg_segments

__all__ = ["CabViewer", "euler321_to_wxyz", "core_to_viser_position", "core_to_viser_wxyz", "envelope_segments",
           "FPS"]

log = logging.getLogger("motiontune.viewer")

RELAY_HEADER = "X-Motiontune-Relay"
_serve_lock = threading.Lock()


@contextlib.contextmanager
def _relay_only(key: str) -> Iterator[None]:
    """While viser starts its websocket server, wrap the server's request hook: a websocket upgrade
    without ``RELAY_HEADER: key`` (anything but this server's /viewer relay, which checks the token,
    Host and Origin) is answered 403; plain GETs (viser's static client files) pass.  viser looks
    ``websockets.asyncio.server.serve`` up when it starts (ViserServer() returns once it is bound),
    so the wrapper is in place only for that call."""
    import http

    import websockets.asyncio.server as wss

    orig = wss.serve

    def serve(*args: Any, process_request: Any = None, **kwargs: Any) -> Any:
        def check(connection: Any, request: Any) -> Any:
            # get_all: a header given twice makes websockets' get() raise (a 500), so every value counts
            upgrades = request.headers.get_all("Upgrade")
            if len(upgrades) > 1:
                return connection.respond(http.HTTPStatus.BAD_REQUEST, "one Upgrade header, please\n")
            if upgrades and "websocket" in upgrades[0].lower():
                keys = request.headers.get_all(RELAY_HEADER)
                if len(keys) != 1 or not secrets.compare_digest(keys[0], key):
                    return connection.respond(http.HTTPStatus.FORBIDDEN,
                                              "the 3D viewer is reached through /viewer/ on the motiontune port\n")
                return None
            return process_request(connection, request) if process_request is not None else None

        return orig(*args, process_request=check, **kwargs)

    with _serve_lock:
        wss.serve = serve  # type: ignore[assignment,misc]
        try:
            yield
        finally:
            wss.serve = orig  # type: ignore[misc]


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
        self.relay_key = secrets.token_urlsafe(24)
        """Sent by the /viewer relay in :data:`RELAY_HEADER`; viser refuses a websocket without it."""
        self._lock = threading.RLock()
        self._t = 0.0
        self._playing = False
        self._duration = 0.0
        self._frames_t: FloatArray = np.zeros(1)
        self._frames_pos: FloatArray = np.zeros((1, 3))
        self._frames_wxyz: FloatArray = np.array([[1.0, 0.0, 0.0, 0.0]])
        self._loaded = False
        # hexapod legs per frame (viser axes) and their colours; None for a per-axis simulator
        self._frames_legs: FloatArray | None = None
        self._frames_leg_rgb: npt.NDArray[np.uint8] | None = None
        self._legs_drawn = False
        self._scene_info: dict[str, Any] = {}
        # scene requests in arrival order: a load that a newer request has overtaken is dropped, so the
        # scene always ends on the last one asked for, whatever order concurrent loads finish in
        self._requested = 0
        self._applied = 0
        self._drawn: dict[str, Any] = {"simulator": "vms", "envelope": "box", "envelope_segments": 12, "legs": False,
                                       "seq": 0}
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.live_poses = 0
        """Cab moves by :meth:`show_pose` (a live session) so far."""

    @property
    def url(self) -> str | None:
        return f"http://{self.public_host}:{self.port}/" if self.port else None

    # lifecycle -------------------------------------------------------------------------
    def start(self) -> None:
        import viser

        # viser's websocket takes only this server's relay; its banner (printed whatever ``verbose``)
        # would show its own port as the viewer's address: `serve` prints /viewer/ instead
        logging.getLogger("websockets.server").setLevel(logging.WARNING)  # nor its "listening on" line
        with _relay_only(self.relay_key), contextlib.redirect_stdout(io.StringIO()):
            srv = viser.ViserServer(host=self.host, port=self.requested_port, verbose=False)
        self.server = srv
        self.port = int(srv.get_port())
        srv.scene.set_up_direction("+z")
        # The dashboard has the one play / pause / scrub control; viser's own panel (it cannot be
        # removed in viser 1.1) is floated and minimised to a small chip in the corner.
        srv.gui.configure_theme(control_layout="floating", control_width="small", show_logo=False,
                                show_share_button=False)
        self._minimise_panel()
        self._limits: FloatArray = mc.load_simulator("vms").position_limits()
        srv.on_client_connect(self._on_connect)
        self._envelope(mc.load_simulator("vms").position_limits())
        self._cab = srv.scene.add_frame("/cab", show_axes=True, axes_length=0.6, axes_radius=0.02)
        srv.scene.add_box("/cab/body", color=(70, 130, 200), dimensions=CAB_DIMENSIONS_M, opacity=0.85)
        self._thread = threading.Thread(target=self._run, name="motiontune-viewer-play", daemon=True)
        self._thread.start()
        log.debug("viser on 127.0.0.1:%s (its websocket: the /viewer relay only)", self.port)

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=1.0)
        if self.server is not None:
            try:
                self.server.stop()
            except Exception:  # noqa: BLE001
                pass

    def _on_connect(self, client: Any) -> None:
        self._minimise_panel()
        self._aim(client)

    def _aim(self, client: Any) -> None:
        """Camera from front-left, above, far enough to see the whole envelope."""
        try:
            r = 2.3 * max(*(float(v) for v in self._limits[:3]), 1.5)  # the cab box is ~1.2 m
            client.camera.up_direction = (0.0, 0.0, 1.0)
            client.camera.position = (0.55 * r, -0.8 * r, 0.22 * r)
            client.camera.look_at = (0.0, 0.0, 0.0)
        except Exception as e:  # noqa: BLE001 - cosmetic only
            log.debug("viser camera not set: %s", e)

    def _minimise_panel(self) -> None:
        try:
            panel = self.server.gui.main_panel
            panel.float(x=8, y=8)
            panel.minimize()
        except Exception as e:  # noqa: BLE001 - cosmetic only
            log.debug("viser panel not minimised: %s", e)

    # scene -----------------------------------------------------------------------------
    def request_scene(self) -> int:
        """A ticket for a scene load, taken when the request arrives (before it waits for a thread)."""
        with self._lock:
            self._requested += 1
            return self._requested

    def _envelope(self, limits: FloatArray, hexapod_seg: FloatArray | None = None) -> int:
        """The travel envelope as orange lines: the box of ± position limits (12 edges), or for a
        hexapod ``hexapod_seg``, the reachable translational workspace at neutral attitude (radial
        bisection, in viser axes).  Returns the number of segments drawn."""
        seg = envelope_segments(limits)
        lx, ly, lz = (float(v) for v in limits[:3])
        if hexapod_seg is not None:
            seg = hexapod_seg
            lx, ly = (float(v) for v in np.max(np.abs(seg[..., :2]), axis=(0, 1)))
            lz = float(np.max(-seg[..., 2]))
        self.server.scene.add_line_segments("/envelope", points=seg, colors=(230, 120, 20),
                                            thickness=max(0.02, 0.006 * max(lx, ly, lz)))
        # the envelope's floor as a grid (viser is z up): where "down" ends
        self.server.scene.add_grid("/envelope_floor", width=2 * lx, height=2 * ly, cell_size=max(0.25, lx / 4),
                                   position=(0.0, 0.0, -lz), cell_color=(205, 210, 218),
                                   section_color=(170, 176, 188))
        return int(seg.shape[0])

    def load_scene(self, traj: mc.Trajectory, params: mc.ParameterSet, sim: mc.Simulator,
                   info: dict[str, Any] | None = None, ticket: int | None = None) -> dict[str, Any]:
        """Run the drive and show it: frames at :data:`FPS`, envelope of ``sim``; the cab goes to t = 0.

        ``ticket`` (:meth:`request_scene`, taken when the request arrived; a new one if None): a load
        overtaken by a newer request is not drawn (the state returned is the scene as it stands).
        """
        if ticket is None:
            ticket = self.request_scene()
        with self._lock:
            if ticket < self._requested:   # a newer scene was asked for: it will answer for this one
                return self.state()
        res = mc.drive(traj, params, sim)
        t0 = float(res.time[0])
        tt = res.time - t0
        duration = float(tt[-1])
        ft = np.arange(0.0, duration + 1e-9, 1.0 / FPS)
        pos = np.column_stack([np.interp(ft, tt, res.position[:, i]) for i in range(3)])
        ang = np.column_stack([np.interp(ft, tt, res.position[:, i]) for i in range(3, 6)])
        wxyz = core_to_viser_wxyz(euler321_to_wxyz(ang[:, 0], ang[:, 1], ang[:, 2]))
        legs = rgb = None
        if sim.hexapod is not None:
            # the legs at the frame times, from the interpolated pose (lengths and colours follow it)
            fpose = np.hstack([pos, ang])
            legs = core_to_viser_position(leg_segments(sim.hexapod, fpose))
            rgb = leg_colours(sim.hexapod, mc.hexapod.leg_lengths(sim.hexapod, fpose))
        env_seg = (core_to_viser_position(envelope_segments_hexapod(sim.hexapod))  # before the lock: the bisection
                   if sim.hexapod is not None else None)
        with self._lock:   # frames and drawing under one lock: two loads cannot interleave their writes
            if ticket <= self._applied or ticket < self._requested:
                return self.state()
            self._applied = ticket
            self._frames_legs, self._frames_leg_rgb = legs, rgb
            self._frames_t, self._frames_pos, self._frames_wxyz = ft, core_to_viser_position(pos), wxyz
            self._duration = duration
            self._loaded = True
            self._playing = False
            self._t = 0.0
            self._scene_info = dict(info or {})
            new_limits = sim.position_limits()
            reaim = not np.allclose(new_limits[:3], self._limits[:3])
            self._limits = new_limits
            self._draw_scene(sim, new_limits, env_seg, ticket)
            self._show_locked(0.0)
        if reaim:
            for client in self.server.get_clients().values():
                self._aim(client)
        return self.state()

    def _draw_scene(self, sim: mc.Simulator, new_limits: FloatArray, env_seg: FloatArray | None, ticket: int) -> None:
        with self.server.atomic():
            n_env = self._envelope(new_limits, env_seg)
            # a hexapod's cab is drawn as its moving platform (a thin slab over the platform joints, at the
            # centroid, which sits -c below the centre of rotation), so legs and envelope stay visible
            if sim.hexapod is not None:
                g = sim.hexapod
                span = float(np.max(np.abs(g.platform_joints_m[:, :2]))) * 2.0 + 0.1
                self.server.scene.add_box("/cab/body", color=(70, 130, 200), dimensions=(span, span, 0.05),
                                          opacity=0.55,
                                          position=tuple(core_to_viser_position(-g.centre_of_rotation_m)))
            else:
                self.server.scene.add_box("/cab/body", color=(70, 130, 200), dimensions=CAB_DIMENSIONS_M,
                                          opacity=0.85)
        self._drawn = {"simulator": sim.name, "envelope": "hexapod" if sim.hexapod is not None else "box",
                       "envelope_segments": n_env, "legs": self._legs_drawn, "seq": ticket}

    def _show(self, t: float) -> None:
        # under the lock: a frame of the previous scene (the playback thread) cannot land after a new load
        with self._lock:
            self._show_locked(t)

    def _show_locked(self, t: float) -> None:
        i = int(np.clip(round(t * FPS), 0, self._frames_t.size - 1))
        p, q = self._frames_pos[i], self._frames_wxyz[i]
        legs = None if self._frames_legs is None else self._frames_legs[i]
        rgb = None if self._frames_leg_rgb is None else self._frames_leg_rgb[i]
        with self.server.atomic():
            self._cab.position = np.asarray(p, dtype=np.float64)
            self._cab.wxyz = np.asarray(q, dtype=np.float64)
            if legs is not None and rgb is not None:
                # viser's line segments cannot be moved point by point: the node is re-sent (6 segments)
                self.server.scene.add_line_segments("/legs", points=legs,
                                                    colors=np.repeat(rgb[:, None, :], 2, axis=1), thickness=0.03)
                self._legs_drawn = True
            elif self._legs_drawn:
                self.server.scene.remove_by_name("/legs")
                self._legs_drawn = False

    def show_pose(self, pose: FloatArray) -> None:
        """The cab at one pose (x, y, z m, roll, pitch, yaw rad; a live session's command): playback pauses,
        the envelope stays the loaded scene's.  Called by the live watcher at its frame rate."""
        if self.server is None:
            return
        p = core_to_viser_position(np.asarray(pose[:3], dtype=np.float64))
        q = core_to_viser_wxyz(euler321_to_wxyz(np.array([pose[3]]), np.array([pose[4]]), np.array([pose[5]])))[0]
        with self._lock:
            self._playing = False
            with self.server.atomic():
                self._cab.position = p
                self._cab.wxyz = q
            self.live_poses += 1

    def set_time(self, t: float) -> dict[str, Any]:
        with self._lock:
            t = float(min(max(0.0, t), self._duration))
            self._t = t
        self._show(t)
        return self.state()

    def set_playing(self, playing: bool) -> dict[str, Any]:
        with self._lock:
            if playing and self._t >= self._duration:
                self._t = 0.0
            self._playing = bool(playing) and self._loaded
        return self.state()

    def state(self) -> dict[str, Any]:
        with self._lock:
            scene = dict(self._drawn, legs=self._legs_drawn)
            return {"t": round(self._t, 4), "playing": self._playing, "duration": self._duration,
                    "loaded": self._loaded, **self._scene_info, "scene": scene, "live_poses": self.live_poses}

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
            try:
                self._show(t)
            except Exception:  # noqa: BLE001 - keep the playback thread alive
                log.exception("viewer frame update failed")
                time.sleep(0.5)
