"""What the routes call: resolve references against the store, run the drive, shape results.

Numerics stay in :mod:`motioncore`; this module only looks things up, calls the core and turns
its typed results into JSON-ready dicts (SI, heave as A + g).  Everything here is synchronous
and may be CPU-bound: routes call it through ``run_in_threadpool``.
"""

from __future__ import annotations

import json
import threading
from collections import OrderedDict
from collections.abc import Mapping
from typing import Any, BinaryIO

import numpy as np
import numpy.typing as npt

import motioncore as mc
from motioncore import fidelity
from motioncore.metrics import LEGS
from motioncore.perception import PerceptionConfig

from .apierror import ApiInvalid, ApiNotFound
from .models import shown_figure
from .store import NotFound, Store

__all__ = ["TrajectoryCache", "Services", "decimate_minmax", "decimate_indices"]

FloatArray = npt.NDArray[np.float64]
ROUND_DECIMALS = 6
"""Series are rounded to 1e-6 SI units for the screen (metrics use full precision)."""


# --------------------------------------------------------------------------------------------
def decimate_indices(n: int, max_points: int) -> tuple[npt.NDArray[np.int64], int]:
    """Bucket layout for :func:`decimate_minmax`: (bucket start indices, bucket width)."""
    buckets = max(1, max_points // 2)
    width = int(np.ceil(n / buckets))
    starts = np.arange(0, n, width, dtype=np.int64)
    return starts, width


def decimate_minmax(time_s: FloatArray, series: Mapping[str, FloatArray],
                    max_points: int, follow: Mapping[str, str] | None = None) -> tuple[FloatArray, dict[str, FloatArray]]:
    """Min/max-preserving decimation of several series sharing one time axis.

    The samples are cut into ``max_points // 2`` equal buckets; each bucket yields two points,
    at the bucket's first and last sample times, holding that bucket's minimum and maximum of
    each series in the order they occur.  Every peak and trough therefore survives exactly (its
    time is moved by less than one bucket width).  Series shorter than ``max_points`` are
    returned unchanged.

    Parameters
    ----------
    time_s : (N,) s
    series : name -> (N,) values
    max_points : at most this many points per series in the result (>= 2)
    follow : name -> the name of a series (decimated before it, in ``series``' order) whose picked
        samples it takes instead of its own min / max (e.g. which leg has the smallest margin: the leg
        at the sample where the margin is smallest)
    """
    n = int(time_s.size)
    if n <= max_points:
        return time_s, dict(series)
    starts, width = decimate_indices(n, max_points)
    b = starts.size
    pad = b * width - n
    t_out = np.empty(2 * b)
    t_out[0::2] = time_s[starts]
    t_out[1::2] = time_s[np.minimum(starts + width - 1, n - 1)]
    out: dict[str, FloatArray] = {}
    picks: dict[str, tuple[npt.NDArray[np.intp], npt.NDArray[np.intp]]] = {}
    follow = follow or {}
    for k, v in series.items():
        vv = np.concatenate([v, np.full(pad, v[-1])]) if pad else v
        blk = vv.reshape(b, width)
        if k in follow:
            imin, imax = picks[follow[k]]
        else:
            imin = np.argmin(blk, axis=1)
            imax = np.argmax(blk, axis=1)
            picks[k] = (imin, imax)
        vmin = blk[np.arange(b), imin]
        vmax = blk[np.arange(b), imax]
        min_first = imin <= imax
        r = np.empty(2 * b)
        r[0::2] = np.where(min_first, vmin, vmax)
        r[1::2] = np.where(min_first, vmax, vmin)
        out[k] = r
    return t_out, out


def _series(a: FloatArray) -> FloatArray:
    """A contiguous float64 copy of a decimated series, for :func:`server.streaming.json_stream`."""
    return np.ascontiguousarray(a, dtype=np.float64)


def _axis_series(arr: FloatArray, heave_plus_g: bool = True) -> dict[str, FloatArray]:
    out = {a: arr[:, i] for i, a in enumerate(mc.AXES)}
    if heave_plus_g:
        out["heave"] = arr[:, 2] + mc.G0
    return out


# --------------------------------------------------------------------------------------------
class TrajectoryCache:
    """A small thread-safe LRU of parsed trajectories by id (the drag path reads it on every call).

    Bounded by bytes, not by count: 16 long logs would otherwise pin gigabytes.  A trajectory larger
    than the whole budget is served but not kept."""

    def __init__(self, store: Store, size: int = 16, max_bytes: int = 64 * 2**20) -> None:
        self._store = store
        self._size = size
        self._max_bytes = max_bytes
        self._lock = threading.Lock()
        self._items: OrderedDict[str, mc.Trajectory] = OrderedDict()

    @staticmethod
    def _nbytes(traj: mc.Trajectory) -> int:
        return int(traj.time.nbytes + traj.accel.nbytes)

    @property
    def nbytes(self) -> int:
        with self._lock:
            return sum(self._nbytes(t) for t in self._items.values())

    def get(self, tid: str, keep: bool = True) -> mc.Trajectory:
        """The parsed trajectory; ``keep=False`` (a one-off read, e.g. a full-resolution series)
        uses the cache but does not fill it."""
        with self._lock:
            if tid in self._items:
                self._items.move_to_end(tid)
                return self._items[tid]
        traj = self._store.load_trajectory(tid)  # NotFound: 404 "trajectory 'x' not found"
        if not keep or self._nbytes(traj) > self._max_bytes:
            return traj
        with self._lock:
            self._items[tid] = traj
            total = sum(self._nbytes(t) for t in self._items.values())
            while len(self._items) > self._size or total > self._max_bytes:
                _, old = self._items.popitem(last=False)
                total -= self._nbytes(old)
        return traj

    def forget(self, tid: str) -> None:
        with self._lock:
            self._items.pop(tid, None)


class Services:
    """Store lookups plus the drive, shared by the routes and the viewer."""

    def __init__(self, store: Store) -> None:
        self.store = store
        self.trajectories = TrajectoryCache(store)

    # references ------------------------------------------------------------------------
    def parameter_set(self, ref: Any, what: str = "params") -> mc.ParameterSet:
        """A parameter set from an id string, ``{"id": ...}`` or a full section 4 object."""
        if isinstance(ref, Mapping) and set(ref) == {"id"}:
            ref = ref["id"]
        if isinstance(ref, str):
            try:
                body = self.store.get_parameter_set(ref)["body"]
            except NotFound as e:
                raise e.at(what) from None
            return mc.ParameterSet.from_dict(body)
        if isinstance(ref, Mapping):
            try:
                return mc.ParameterSet.from_dict(ref)
            except ValueError as e:
                raise ApiInvalid(f"{what}: {e}") from None
        raise ApiInvalid(f"{what}: give a parameter-set id or a parameter-set object")

    def simulator(self, ref: Any) -> mc.Simulator:
        """A simulator from a stored id, a stored name, a shipped name, ``{"id": ...}`` or an object."""
        if ref is None:
            ref = "vms"
        if isinstance(ref, Mapping) and set(ref) == {"id"}:
            ref = ref["id"]
        if isinstance(ref, str):
            doc: dict[str, Any] | None
            try:
                doc = self.store.get_simulator(ref)
            except NotFound:
                doc = self.store.find_simulator_by_name(ref)
            if doc is not None:
                return mc.Simulator.from_dict(doc["body"])
            if ref in mc.shipped_simulators():
                return mc.load_simulator(ref)
            raise ApiNotFound(f"simulator {ref!r} not found")
        if isinstance(ref, Mapping):
            try:
                return mc.Simulator.from_dict(ref)
            except ValueError as e:
                raise ApiInvalid(f"simulator: {e}") from None
        raise ApiInvalid("simulator: give a simulator id or a simulator object")

    @staticmethod
    def weights(w: Mapping[str, float] | None) -> FloatArray:
        try:
            return mc.parse_weights(w)
        except ValueError as e:
            raise ApiInvalid(str(e)) from None

    # trajectories ----------------------------------------------------------------------
    def trajectory_series_arrays(self, tid: str, max_points: int) -> dict[str, Any]:
        """Metadata plus the desired channels as numpy arrays, min/max-decimated (for a streamed answer)."""
        meta = self.store.trajectory_meta(tid)
        traj = self.trajectories.get(tid, keep=False)  # a read is not the drag path: it does not pin memory
        t, s = decimate_minmax(traj.time, _axis_series(traj.accel, heave_plus_g=False), max_points)
        series: dict[str, Any] = {"time": t}
        for a in mc.AXES:
            series["heave_plus_g" if a == "heave" else a] = s[a] + mc.G0 if a == "heave" else s[a]
        out: dict[str, Any] = meta.to_dict()
        out["duration_s"], out["rate_hz"] = shown_figure(out["duration_s"]), shown_figure(out["rate_hz"])
        out["series"] = series
        out["units"] = {"time": "s", "translational": "m/s^2", "rotational": "rad/s^2",
                        "heave": "heave_plus_g is A_heave + g (0 at rest)"}
        return out


    # drive -----------------------------------------------------------------------------
    def drive(self, req: Mapping[str, Any]) -> dict[str, Any]:
        """The interactive drive: series decimated for the screen, metrics at full resolution.

        Series are numpy arrays (encode with :func:`server.streaming.json_stream`, which rounds to
        ``ROUND_DECIMALS`` a chunk at a time): no Python list of floats is built, whatever ``max_points``.

        The run's histories share ``time``; the settling tail after it (rest input, the
        simulator's ``settling_tail_s``) comes separately in ``tail``, decimated to the same
        density, so a plot can draw it after the run.
        """
        traj = self.trajectories.get(str(req["trajectory"]))
        params = self.parameter_set(req["params"])
        sim = self.simulator(req.get("simulator"))
        weights = self.weights(req.get("weights"))
        margin = float(req.get("margin") or 1.0)
        max_points = int(req.get("max_points") or 1500)
        res = self._drive(traj, params, sim, "params")
        perception = PerceptionConfig().with_otolith(str(req.get("otolith_model") or "young_meiry"))
        metrics = mc.evaluate(res, weights, margin, perception=perception)
        series: dict[str, FloatArray] = {}
        for k, arr in (("desired", res.desired), ("produced", res.produced)):
            for a, v in _axis_series(arr).items():
                series[f"{k}.{a}"] = v
        for i, a in enumerate(mc.AXES):
            series[f"position.{a}"] = res.position[:, i]
        series["tilt.pitch"] = res.tilt_pitch
        series["tilt.roll"] = res.tilt_roll
        tail: dict[str, FloatArray] = {f"position.{a}": res.tail_position[:, i] for i, a in enumerate(mc.AXES)}
        geo = res.simulator.hexapod
        if geo is not None:  # the six leg lengths, on the same time base and decimation as the pose
            for j, leg in enumerate(LEGS):
                series[f"leg.{leg}"] = res.leg_length[:, j]
                if res.tail_leg_length.shape[0] == res.tail_position.shape[0]:
                    tail[f"leg.{leg}"] = res.tail_leg_length[:, j]
            # the smallest leg-stroke margin per step: m and % keep their minima; the leg follows the m picks
            for part, lm in ((series, res.leg_margin()), (tail, res.leg_margin(tail=True))):
                if lm is not None and (part is series or res.tail_leg_length.shape[0] == res.tail_position.shape[0]):
                    part["margin.m"], part["margin.pct"] = lm.margin_m, lm.margin_pct
                    part["margin.leg"] = lm.leg.astype(np.float64)
        compare: dict[str, Any] | None = None
        cres = None
        if req.get("compare") is not None:
            cparams = self.parameter_set(req["compare"], "compare")
            cres = self._drive(traj, cparams, sim, "compare")
            cmetrics = mc.evaluate(cres, weights, margin, perception=perception)
            for a, v in _axis_series(cres.produced).items():
                series[f"cproduced.{a}"] = v
            for i, a in enumerate(mc.AXES):
                series[f"cposition.{a}"] = cres.position[:, i]
                if cres.tail_position.shape[0] == res.tail_position.shape[0]:
                    tail[f"cposition.{a}"] = cres.tail_position[:, i]
            if geo is not None:
                for j, leg in enumerate(LEGS):
                    series[f"cleg.{leg}"] = cres.leg_length[:, j]
                    if cres.tail_leg_length.shape[0] == res.tail_position.shape[0]:
                        tail[f"cleg.{leg}"] = cres.tail_leg_length[:, j]
            compare = {"params": cparams.to_dict(), "metrics": metrics_dict(cmetrics),
                       "fidelity": fidelity_classes(cparams, res.simulator)}
        margin_follow = {"margin.pct": "margin.m", "margin.leg": "margin.m"}
        t, dec = decimate_minmax(res.time, series, max_points, margin_follow)
        n, nt = int(res.time.size), int(res.tail_time.size)
        # the tail at the run's density: as many points per second of tail as per second of run
        tail_points = max(10, min(max_points, int(round(max_points * nt / max(n, 1)))))
        tt, tdec = (decimate_minmax(res.tail_time, tail, tail_points, margin_follow) if nt
                    else (res.tail_time, tail))

        def group(prefix: str, d: Mapping[str, FloatArray] = dec) -> dict[str, FloatArray]:
            return {a: _series(d[f"{prefix}.{a}"]) for a in mc.AXES}

        def legs(prefix: str, d: Mapping[str, FloatArray] = dec) -> dict[str, FloatArray] | None:
            if f"{prefix}.{LEGS[0]}" not in d:
                return None
            return {leg: _series(d[f"{prefix}.{leg}"]) for leg in LEGS}

        def margin_series(d: Mapping[str, FloatArray]) -> dict[str, Any] | None:
            if "margin.m" not in d:
                return None
            return {"m": _series(d["margin.m"]), "pct": _series(d["margin.pct"]),
                    "leg": [int(v) for v in d["margin.leg"]]}

        t_end = float(res.time[-1]) if n else 0.0
        out: dict[str, Any] = {
            "time": _series(t),
            "desired": group("desired"),
            "produced": group("produced"),
            "position": group("position"),
            "tilt": {"pitch": _series(dec["tilt.pitch"]), "roll": _series(dec["tilt.roll"])},
            "tail": {"start_s": t_end, "duration_s": float(res.simulator.settling_tail_s), "n": nt,
                     "time": _series(tt), "position": group("position", tdec),
                     "final_position": {a: float(v) for a, v in zip(mc.AXES, res.final_position, strict=True)}},
            "limits": {a: float(v) for a, v in zip(mc.AXES, res.simulator.position_limits(), strict=True)},
            "metrics": metrics_dict(metrics),
            "fidelity": fidelity_classes(params, res.simulator),
            "params": params.to_dict(),
            "simulator": sim.name,
            "n": n,
            "units": {"time": "s", "translational": "m/s^2", "rotational": "rad/s^2", "position": "m | rad",
                      "heave": "A_heave + g (0 at rest)", "tail.start_s": "s", "tail.duration_s": "s"},
            "legs": None,
            "compare": None,
        }
        if geo is not None:
            lo, hi = geo.leg_length_limits_m
            out["legs"] = {"length": legs("leg"), "tail": legs("leg", tdec),
                           "limits": {"min": float(lo), "max": float(hi),
                                      "neutral": [float(v) for v in geo.neutral_lengths],
                                      "velocity_m_s": float(geo.leg_velocity_m_s),
                                      "acceleration_m_s2": float(geo.leg_acceleration_m_s2)},
                           "min_margin": margin_series(dec), "tail_min_margin": margin_series(tdec),
                           "units": {"length": "m", "limits": "m, m/s, m/s^2",
                                     "min_margin": "m | % of the full stroke | leg 1..6"}}
        if compare is not None:
            compare["produced"] = group("cproduced")
            compare["position"] = group("cposition")
            ctail = None
            if cres is not None and nt and "cposition.surge" in tdec:
                ctail = {"position": group("cposition", tdec),
                         "final_position": {a: float(v) for a, v in zip(mc.AXES, cres.final_position, strict=True)}}
            compare["tail"] = ctail
            compare["legs"] = None if geo is None else {"length": legs("cleg"), "tail": legs("cleg", tdec)}
            out["compare"] = compare
        return out

    @staticmethod
    def _drive(traj: mc.Trajectory, params: mc.ParameterSet, sim: mc.Simulator, what: str) -> mc.DriveResult:
        try:
            return mc.drive(traj, params, sim)
        except ValueError as e:  # the set's tilt / initial position do not fit this simulator
            raise ApiInvalid(f"{what}: {e}") from None


def metrics_dict(m: mc.Metrics) -> dict[str, Any]:
    """The core's metrics JSON as it is (schema_version, units, travel, travel_tail, final_offset,
    violations, ...; docs/api.md 'Metrics'), with non-finite numbers as null."""
    return dict(_finite_json(m.to_dict()))


def _finite_json(x: Any) -> Any:
    if isinstance(x, dict):
        return {k: _finite_json(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_finite_json(v) for v in x]
    if isinstance(x, float) and not np.isfinite(x):
        return None
    return x


def fidelity_classes(params: mc.ParameterSet, sim: mc.Simulator) -> dict[str, str]:
    return {a: fidelity.classify(g, w, axis="translation" if i < 3 else "rotation", zeta=sim.damping)
            for i, (a, g, w) in enumerate(zip(mc.AXES, params.gains, params.washouts, strict=True))}


def parse_mapping(mapping: str | None) -> str | dict[str, Any] | None:
    """A preset name or a JSON mapping object from an upload field; never a file path."""
    if mapping is None or not mapping.strip():
        return None
    m = mapping.strip()
    try:
        from motioncore.importers import PRESETS
    except ImportError:  # pragma: no cover - importer not shipped
        raise ApiInvalid("column mappings are not available in this build") from None
    if m.lower() in PRESETS:
        return m.lower()
    from .errors import check_json_depth

    try:
        check_json_depth(m, what="mapping")
    except ApiInvalid as e:
        raise ApiInvalid(f"{e.detail} (fix: a mapping is a flat JSON object of column names)") from None
    try:
        obj = json.loads(m)
    except json.JSONDecodeError as e:
        raise ApiInvalid(f"mapping: not a preset ({', '.join(PRESETS)}) and not valid JSON ({e.msg})") from None
    if not isinstance(obj, dict):
        raise ApiInvalid("mapping: must be a preset name or a JSON object")
    return obj


def parse_upload(data: bytes | BinaryIO, name: str, mapping: str | dict[str, Any] | None, *,
                 max_accel_g: float | None = None, max_angular_accel_deg_s2: float | None = None) -> mc.Trajectory:
    """Parse an upload — bytes or the spooled file object — (canonical CSV, or a foreign log through
    ``mapping``), with the upload limits (size, rows) checked by the parser while it reads, and the
    physical bounds of the server's settings (None: the library's defaults, 100 g and 10,000 deg/s^2)."""
    from motioncore.trajectory import MAX_ACCEL_G, MAX_ANGULAR_ACCEL_DEG_S2, MAX_BYTES, MAX_ROWS

    bounds: dict[str, Any] = {
        "max_accel_g": MAX_ACCEL_G if max_accel_g is None else max_accel_g,
        "max_angular_accel_deg_s2": MAX_ANGULAR_ACCEL_DEG_S2 if max_angular_accel_deg_s2 is None else max_angular_accel_deg_s2}
    try:
        if mapping is not None:
            from motioncore.importers import import_log

            return import_log(data, mapping, name=name, max_bytes=MAX_BYTES, max_rows=MAX_ROWS, **bounds)
        return mc.parse_trajectory(data, name=name, max_bytes=MAX_BYTES, max_rows=MAX_ROWS, **bounds)
    except ValueError as e:  # TrajectoryError is one
        problem = str(e).splitlines()[0] if str(e) else "invalid trajectory"
    # raised outside the handler: ``raise ... from None`` inside it would still keep the parser's
    # error as ``__context__``, and with its traceback the frames holding the parsed arrays
    raise ApiInvalid(problem)
