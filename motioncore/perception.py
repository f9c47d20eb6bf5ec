"""What the pilot senses: otolith and semicircular-canal models, perception thresholds, and the
perceived-motion error (domain §7).

Models (continuous time, per axis; parameters are configuration, defaults from the sources named):

* **Otolith** (specific force in, sensed specific force out), Young & Meiry's form
  ``f̂/f = K (τa s + 1) / ((τL s + 1)(τS s + 1))`` with K = 0.4, τa = 13.2 s, τL = 5.33 s,
  τS = 0.66 s.  Its mid-band gain K·τa/τL ≈ 0.99, so the thresholds below apply to its output.
* **Semicircular canal** (angular velocity in, sensed angular velocity out)
  ``ω̂/ω = K τa τ1 s² / ((τa s + 1)(τ1 s + 1)) · [(τL s + 1)/(τ2 s + 1)]`` with K = 1 (mid-band
  gain 1), τ1 = 5.73 s, adaptation τa = 80 s and the optional lead τL = 0.06 s, τ2 = 0.005 s
  (domain §7; the Chalmers-derived script and J. Neurophysiol. 102:2232 give τ1 ≈ 5.7 s and
  τa = 80 s; the lead is [R]).  The drive gives angular *acceleration*, so the model used here
  is the canal's transfer function times 1/s (one s cancels: it stays proper).

Both are discretised exactly for a piecewise-linear input (first-order hold, via the matrix
exponential; :func:`discretise`), not by an Euler step, and run with ``scipy.signal.lfilter``.

Thresholds (on the sensed signals; [R], Reid & Nahon / Telban & Cardullo, domain §7):
otolith 0.17 m/s² in x and y, 0.28 m/s² in z; canals 3.0 / 3.6 / 2.6 deg/s in roll / pitch / yaw.

Perceived error (domain §7, "the same form as E_MC, applied to V(A) versus V(A*)"):
``E_perc = Σ_i w_i Σ_t e_i(t)² / max(Σ_t V(A*)_i², N·thr_i²)`` with ``e = V(A) − V(A*)``; with the dead zone
on, ``e`` is first shrunk by the threshold (``sign(e)·max(|e| − thr, 0)``), so a false cue the pilot
cannot feel costs nothing.  The models are linear, so ``V(A) − V(A*) = V(A − A*)``: one filter pass
over the error.  Heave is taken as A + g on both sides (as in E_MC).  ``time_above`` is the time,
per axis, during which ``|e|`` exceeds the threshold: how long a false cue can be felt.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np
import numpy.typing as npt
import scipy.linalg
import scipy.signal
from numba import njit

from .units import AXES, DEG, G0

__all__ = ["OtolithModel", "CanalModel", "PerceptionConfig", "Perceived", "DEFAULT_PERCEPTION",
           "discretise", "sense", "perceived_error", "otolith_tf", "canal_tf"]

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class OtolithModel:
    """``K (τa s + 1) / ((τL s + 1)(τS s + 1))`` — specific force in, sensed specific force out."""

    gain: float = 0.4
    tau_a: float = 13.2
    tau_l: float = 5.33
    tau_s: float = 0.66

    def __post_init__(self) -> None:
        for name in ("gain", "tau_a", "tau_l", "tau_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"otolith {name} must be a positive number, got {v!r}")


@dataclass(frozen=True)
class CanalModel:
    """``K τa τ1 s² / ((τa s + 1)(τ1 s + 1)) · [(τL s + 1)/(τ2 s + 1)]`` — angular velocity in."""

    gain: float = 1.0
    tau_1: float = 5.73
    tau_a: float = 80.0
    lead: bool = True
    tau_l: float = 0.06
    tau_2: float = 0.005

    def __post_init__(self) -> None:
        for name in ("gain", "tau_1", "tau_a", "tau_l", "tau_2"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"canal {name} must be a positive number, got {v!r}")


DEFAULT_THRESHOLDS: tuple[float, ...] = (0.17, 0.17, 0.28, 3.0 * DEG, 3.6 * DEG, 2.6 * DEG)
"""Per-axis perception thresholds on the sensed signals, SI: m/s² (surge, sway, heave), rad/s (roll, pitch, yaw)."""


@dataclass(frozen=True)
class PerceptionConfig:
    """Models per axis, thresholds, and the dead zone switch (all configuration; see the module doc)."""

    otolith: tuple[OtolithModel, OtolithModel, OtolithModel] = (OtolithModel(),) * 3
    canal: tuple[CanalModel, CanalModel, CanalModel] = (CanalModel(),) * 3
    thresholds: tuple[float, ...] = DEFAULT_THRESHOLDS
    dead_zone: bool = False

    def __post_init__(self) -> None:
        if len(self.otolith) != 3 or len(self.canal) != 3:
            raise ValueError("perception: otolith and canal need one model per axis (3 each)")
        if len(self.thresholds) != 6 or not all(math.isfinite(t) and t > 0 for t in self.thresholds):
            raise ValueError(f"perception thresholds: six positive numbers, got {self.thresholds!r}")

    def with_dead_zone(self, on: bool = True) -> PerceptionConfig:
        return replace(self, dead_zone=on)

    def to_dict(self) -> dict[str, Any]:
        return {"otolith": {a: asdict(m) for a, m in zip(AXES[:3], self.otolith, strict=True)},
                "canal": {a: asdict(m) for a, m in zip(AXES[3:], self.canal, strict=True)},
                "thresholds": dict(zip(AXES, self.thresholds, strict=True)),
                "threshold_units": {a: ("rad/s" if i >= 3 else "m/s^2") for i, a in enumerate(AXES)},
                "dead_zone": self.dead_zone}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any] | None) -> PerceptionConfig:
        """From JSON (every key optional; unknown keys are refused, naming them)."""
        if not d:
            return cls()
        unknown = set(d) - {"otolith", "canal", "thresholds", "dead_zone", "threshold_units"}
        if unknown:
            raise ValueError(f"perception: unknown key(s) {sorted(unknown)}")
        base = cls()

        def models(key: str, axes: tuple[str, ...], kind: type[Any], default: tuple[Any, ...]) -> tuple[Any, ...]:
            spec = d.get(key) or {}
            if not isinstance(spec, Mapping):
                raise ValueError(f"perception.{key}: an object by axis")
            bad = set(spec) - set(axes)
            if bad:
                raise ValueError(f"perception.{key}: unknown axis {sorted(bad)} (expected {list(axes)})")
            out = []
            for a, m in zip(axes, default, strict=True):
                try:
                    out.append(kind(**{**asdict(m), **dict(spec.get(a) or {})}))
                except TypeError as e:
                    raise ValueError(f"perception.{key}.{a}: {e}") from None
            return tuple(out)

        thr = d.get("thresholds")
        thresholds = base.thresholds
        if thr is not None:
            if not isinstance(thr, Mapping) or set(thr) - set(AXES):
                raise ValueError(f"perception.thresholds: an object by axis ({list(AXES)})")
            thresholds = tuple(float(thr.get(a, t)) for a, t in zip(AXES, base.thresholds, strict=True))
        return cls(otolith=models("otolith", AXES[:3], OtolithModel, base.otolith),
                   canal=models("canal", AXES[3:], CanalModel, base.canal),
                   thresholds=thresholds, dead_zone=bool(d.get("dead_zone", False)))


DEFAULT_PERCEPTION = PerceptionConfig()


# ---------------------------------------------------------------------------------------------
def otolith_tf(m: OtolithModel) -> tuple[FloatArray, FloatArray]:
    """(num, den) in s, highest power first: specific force → sensed specific force."""
    num = m.gain * np.array([m.tau_a, 1.0])
    den = np.polymul([m.tau_l, 1.0], [m.tau_s, 1.0])
    return np.asarray(num, dtype=np.float64), np.asarray(den, dtype=np.float64)


def canal_tf(m: CanalModel, input_is_acceleration: bool = True) -> tuple[FloatArray, FloatArray]:
    """(num, den): angular acceleration (default) or velocity → sensed angular velocity."""
    num: npt.NDArray[Any] = m.gain * m.tau_a * m.tau_1 * np.array([1.0, 0.0] if input_is_acceleration
                                                                   else [1.0, 0.0, 0.0])
    den: npt.NDArray[Any] = np.polymul([m.tau_a, 1.0], [m.tau_1, 1.0])
    if m.lead:
        num = np.polymul(num, [m.tau_l, 1.0])
        den = np.polymul(den, [m.tau_2, 1.0])
    return np.asarray(num, dtype=np.float64), np.asarray(den, dtype=np.float64)


def discretise(num: FloatArray, den: FloatArray, dt: float) -> tuple[FloatArray, FloatArray]:
    """Exact discretisation for an input that is linear between samples (first-order hold).

    State space (controllable form) ``x' = A x + B u, y = C x + D u``; over one step with
    ``u(t) = u_k + (u_{k+1} − u_k) t/dt`` the exact update follows from one matrix exponential
    of the block matrix [[A, B, 0], [0, 0, I/dt], [0, 0, 0]] (Franklin, Powell & Workman).
    Returned as (b, a) for ``lfilter``."""
    a_c, b_c, c_c, d_c = scipy.signal.tf2ss(num, den)
    n = a_c.shape[0]
    m = np.zeros((n + 2, n + 2))
    m[:n, :n] = a_c * dt
    m[:n, n:n + 1] = b_c * dt
    m[n, n + 1] = 1.0
    e = scipy.linalg.expm(m)
    phi, gam1, gam2 = e[:n, :n], e[:n, n:n + 1], e[:n, n + 1:n + 2]
    # x_{k+1} = Φ x_k + Γ1 u_k + Γ2 (u_{k+1} − u_k); with ξ_k = x_k − Γ2 u_k:
    # ξ_{k+1} = Φ ξ_k + (Γ1 + Φ Γ2 − Γ2) u_k,  y_k = C ξ_k + (D + C Γ2) u_k
    bd = gam1 + phi @ gam2 - gam2
    dd = d_c + c_c @ gam2
    b, a = scipy.signal.ss2tf(phi, bd, c_c, dd)
    return np.asarray(b[0], dtype=np.float64), np.asarray(a, dtype=np.float64)


_CACHE: dict[tuple[Any, ...], tuple[FloatArray, FloatArray]] = {}


def _filters(cfg: PerceptionConfig, dt: float) -> list[tuple[FloatArray, FloatArray]]:
    out = []
    for i in range(6):
        model: OtolithModel | CanalModel = cfg.otolith[i] if i < 3 else cfg.canal[i - 3]
        key = (model, round(dt, 12))
        if key not in _CACHE:
            tf = otolith_tf(model) if isinstance(model, OtolithModel) else canal_tf(model)
            _CACHE[key] = discretise(tf[0], tf[1], dt)
        out.append(_CACHE[key])
    return out


@njit(cache=True)
def _iir_rows(bs: FloatArray, as_: FloatArray, x: FloatArray, out: FloatArray) -> None:  # pragma: no cover - numba
    """Row r of ``out`` = row r of ``x`` through the IIR filter (bs[r], as_[r]) (a[0] = 1, zero
    initial state): transposed direct form II, the same recursion as ``scipy.signal.lfilter``.
    The rows advance together, sample by sample: six independent recursions keep the CPU busy
    where one would wait on its own previous output."""
    rows, n = x.shape
    order = bs.shape[1] - 1
    z = np.zeros((rows, order + 1))
    for i in range(n):
        for r in range(rows):
            xi = x[r, i]
            y = bs[r, 0] * xi + z[r, 0]
            for k in range(order - 1):
                z[r, k] = bs[r, k + 1] * xi + z[r, k + 1] - as_[r, k + 1] * y
            z[r, order - 1] = bs[r, order] * xi - as_[r, order] * y
            out[r, i] = y


def _coefficients(cfg: PerceptionConfig, dt: float) -> tuple[FloatArray, FloatArray]:
    """(6, p + 1) numerator and denominator rows of the six discrete filters, a[0] = 1, padded to one order."""
    filt = _filters(cfg, dt)
    p = max(max(len(b), len(a)) for b, a in filt)
    bs = np.zeros((6, p))
    as_ = np.zeros((6, p))
    for i, (b, a) in enumerate(filt):
        bs[i, :len(b)] = np.asarray(b) / a[0]
        as_[i, :len(a)] = np.asarray(a) / a[0]
    return bs, as_


def _sense_rows(x: FloatArray, dt: float, cfg: PerceptionConfig) -> FloatArray:
    """(6, N) sensed rows from (6, N) input rows: each axis through its discrete filter (a compiled
    loop: ``lfilter`` row by row costs more than the drive; checked equal to it in the tests)."""
    key = ("coefficients", cfg, round(dt, 12))
    if key not in _CACHE:
        _CACHE[key] = _coefficients(cfg, dt)
    bs, as_ = _CACHE[key]
    xx = np.ascontiguousarray(x, dtype=np.float64)
    out = np.empty_like(xx)
    if xx.shape[1]:
        _iir_rows(bs, as_, xx, out)
    return out


def _sense_rows_lfilter(x: FloatArray, dt: float, cfg: PerceptionConfig) -> FloatArray:
    """The reference for :func:`_sense_rows`: ``scipy.signal.lfilter`` per axis."""
    filt = _filters(cfg, dt)
    return np.array([scipy.signal.lfilter(b, a, x[i]) for i, (b, a) in enumerate(filt)])


def sense(signals: FloatArray, dt: float, cfg: PerceptionConfig = DEFAULT_PERCEPTION,
          heave_plus_g: bool = True) -> FloatArray:
    """(N, 6) sensed signals from (N, 6) specific force / angular acceleration (the drive's layout).

    Heave is taken as A + g first (``heave_plus_g``), so a cab at rest senses zero.  Each filter
    starts at rest (zero state), as the drive does."""
    x = np.ascontiguousarray(np.asarray(signals, dtype=np.float64).T)
    if heave_plus_g:
        x[2] += G0
    return _sense_rows(x, dt, cfg).T


@dataclass(frozen=True)
class Perceived:
    """The perceived-motion error of one drive (see the module doc)."""

    error: float
    normalized: dict[str, float]
    rms: dict[str, float]
    time_above: dict[str, float]
    dead_zone: bool
    thresholds: dict[str, float] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return {"error": self.error, "normalized": self.normalized, "rms": self.rms,
                "time_above_s": self.time_above, "dead_zone": self.dead_zone, "thresholds": self.thresholds}


def perceived_denominators(desired: FloatArray, dt: float, cfg: PerceptionConfig = DEFAULT_PERCEPTION) -> FloatArray:
    """(6,) Σ V(A*)² per axis, floored at N·thr² (a trajectory's constant: cache it when optimising)."""
    v = sense(desired, dt, cfg)
    n = desired.shape[0]
    return np.asarray(np.maximum(np.sum(v * v, axis=0), n * np.asarray(cfg.thresholds) ** 2), dtype=np.float64)


def perceived_error(desired: FloatArray, produced: FloatArray, dt: float, weights: FloatArray,
                    cfg: PerceptionConfig = DEFAULT_PERCEPTION, denom: FloatArray | None = None) -> Perceived:
    """Perceived-motion error of ``produced`` against ``desired`` (both (N, 6), the drive's layout)."""
    if desired.shape != produced.shape or desired.ndim != 2 or desired.shape[1] != 6:
        raise ValueError(f"perceived_error: desired and produced must both be (N, 6), got {desired.shape}, "
                         f"{produced.shape}")
    e = _sense_rows(np.ascontiguousarray((produced - desired).T), dt, cfg)  # linear: V(A) − V(A*) = V(A − A*)
    thr = np.asarray(cfg.thresholds)[:, None]
    mag = np.abs(e)
    above = np.count_nonzero(mag > thr, axis=1)
    if cfg.dead_zone:
        mag = np.maximum(mag - thr, 0.0)  # the sign does not matter for a squared error
    sq = np.einsum("ij,ij->i", mag, mag)
    d = perceived_denominators(desired, dt, cfg) if denom is None else denom
    norm = sq / d
    w = np.asarray(weights, dtype=np.float64)
    n = max(desired.shape[0], 1)
    return Perceived(error=float(np.sum(w * norm)),
                     normalized={a: float(v) for a, v in zip(AXES, norm, strict=True)},
                     rms={a: float(v) for a, v in zip(AXES, np.sqrt(sq / n), strict=True)},
                     time_above={a: float(v) * dt for a, v in zip(AXES, above, strict=True)},
                     dead_zone=cfg.dead_zone,
                     thresholds={a: float(t) for a, t in zip(AXES, cfg.thresholds, strict=True)})
