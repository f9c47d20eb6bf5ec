"""Hexapod (Stewart platform) geometry and kinematics: pure numerics (domain reference section 9).

Frames, z down as everywhere in this project:

* **base frame** — origin at the centroid of the base joints, x forward (surge), y right (sway),
  z down; the base joints ``a_i`` lie in it.
* **platform frame** — origin at the centroid of the platform joints ``b_i``, axes parallel to the
  base frame at neutral.  At neutral the platform centroid is at ``neutral_position_m`` (base
  frame; ``(0, 0, -h0)`` for a neutral height ``h0`` above the base plane).

The motion drive moves the **centre of rotation** (``centre_of_rotation_m``, platform frame,
relative to the platform centroid): its rail position ``x`` is that point's displacement from
neutral and the 3-2-1 Euler angles ``(roll, pitch, yaw)`` rotate about it,
``R = Rz(yaw) Ry(pitch) Rx(roll)``.  Leg ``i`` runs from ``a_i`` to

    p + R q_i,   p = neutral_position + c + x,   q_i = b_i - c,

so its vector is ``d_i = p + R q_i - a_i`` and its length ``l_i = |d_i|``.  Rates and accelerations
(section 9.2): with ``r_i = R q_i``, ``n_i = d_i / l_i``, ``v_i = x' + omega x r_i``::

    l'_i  = n_i . v_i
    l''_i = n_i . (x'' + alpha x r_i + omega x (omega x r_i)) + (|v_i|^2 - l'_i^2) / l_i

``omega`` and ``alpha`` in the base frame, from the Euler rates with the drive's own convention
(``omega_B = E(phi, theta) eta'``, ``alpha_B = E' eta' + E eta''``, rotated by ``R``).

Forward kinematics (lengths -> pose) by Newton iteration on the IK residual; the reachable
translational envelope from neutral by radial bisection; per-step stroke margins.  Everything SI.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

__all__ = [
    "HexapodGeometry",
    "LegKinematics",
    "Envelope",
    "pair_layout",
    "rotation_matrices",
    "body_rates",
    "leg_kinematics",
    "leg_lengths",
    "forward_kinematics",
    "stroke_use",
    "stroke_margin",
    "single_axis_excursions",
    "translational_envelope",
    "centroid_displacement",
    "HEXAPOD_KEYS",
]

FloatArray = npt.NDArray[np.float64]

HEXAPOD_KEYS = frozenset({
    "base", "platform", "base_joints_m", "platform_joints_m", "neutral_height_m", "neutral_position_m",
    "pilot_point_m", "centre_of_rotation_m", "leg_length_limits_m", "stroke_m", "leg_velocity_m_s",
    "leg_acceleration_m_s2", "notes",
})
"""The fields of a simulator's ``hexapod`` object (docs/hexapod.md, 'Configuration')."""

_LAYOUT_KEYS = frozenset({"radius_m", "pair_angle_rad", "pair_centres_rad"})
_DEFAULT_CENTRES = (0.0, 2.0 * math.pi / 3.0, 4.0 * math.pi / 3.0)
_MAX_COND = 1e6   # a Jacobian at neutral worse conditioned than this is a degenerate layout


# --------------------------------------------------------------------------------------------
def pair_layout(radius: float, pair_angle: float, centres: Sequence[float] = _DEFAULT_CENTRES) -> FloatArray:
    """(6, 3) joints on a circle of ``radius`` (z = 0), in pairs at ``centre -+ pair_angle / 2``.

    Joint ``2k`` is at ``centres[k] - pair_angle / 2`` and joint ``2k + 1`` at ``centres[k] +
    pair_angle / 2`` (angles from +x towards +y); leg ``i`` joins base joint ``i`` to platform joint
    ``i``.  The usual 6-6 layout: base pairs close (small angle), platform pairs wide (e.g. 100 deg
    about the same centres, which is a close pair of 20 deg about the centres rotated by 60 deg).
    """
    ang = np.array([c + s * pair_angle / 2.0 for c in centres for s in (-1.0, 1.0)])
    return np.column_stack([radius * np.cos(ang), radius * np.sin(ang), np.zeros(6)])


def _vec(v: Any, where: str, n: int = 3) -> FloatArray:
    if not (isinstance(v, list | tuple) and len(v) == n
            and all(isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(float(x)) for x in v)):
        raise ValueError(f"{where} must be a list of {n} finite numbers")
    return np.array([float(x) for x in v])


def _pos(d: Mapping[str, Any], key: str, where: str) -> float:
    if key not in d:
        raise ValueError(f"{where}: missing field {key!r}")
    v = d[key]
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(float(v)) or float(v) <= 0:
        raise ValueError(f"{where}.{key} must be a positive finite number, got {v!r}")
    return float(v)


def _joints(d: Mapping[str, Any], ring: str) -> FloatArray:
    """(6, 3) joints of ``ring`` ("base" / "platform") from explicit ``{ring}_joints_m`` or a layout."""
    explicit, layout = f"{ring}_joints_m", ring
    if (explicit in d) == (layout in d):
        raise ValueError(f"hexapod: give exactly one of {explicit!r} (6 x 3 array, m) or {layout!r} "
                         f"(radius_m, pair_angle_rad[, pair_centres_rad])")
    if explicit in d:
        rows = d[explicit]
        if not (isinstance(rows, list | tuple) and len(rows) == 6):
            raise ValueError(f"hexapod.{explicit} must be 6 rows of [x, y, z] (m)")
        return np.array([_vec(r, f"hexapod.{explicit}[{i}]") for i, r in enumerate(rows)])
    lay = d[layout]
    if not isinstance(lay, Mapping):
        raise ValueError(f"hexapod.{layout} must be an object with radius_m and pair_angle_rad")
    extra = set(lay) - _LAYOUT_KEYS
    if extra:
        raise ValueError(f"hexapod.{layout}: unknown field(s) {sorted(extra)}; allowed: {sorted(_LAYOUT_KEYS)}")
    radius = _pos(lay, "radius_m", f"hexapod.{layout}")
    if "pair_angle_rad" not in lay:
        raise ValueError(f"hexapod.{layout}: missing field 'pair_angle_rad'")
    ga = lay["pair_angle_rad"]
    if isinstance(ga, bool) or not isinstance(ga, int | float) or not (0.0 <= float(ga) < math.pi):
        raise ValueError(f"hexapod.{layout}.pair_angle_rad must be a number in [0, pi), got {ga!r}")
    centres = (_vec(lay["pair_centres_rad"], f"hexapod.{layout}.pair_centres_rad")
               if "pair_centres_rad" in lay else np.array(_DEFAULT_CENTRES))
    return pair_layout(radius, float(ga), tuple(float(c) for c in centres))


@dataclass(frozen=True, eq=False)
class HexapodGeometry:
    """A six-actuator platform: joints, neutral pose, reference points and actuator limits (SI).

    base_joints_m : (6, 3) base joints a_i, base frame
    platform_joints_m : (6, 3) platform joints b_i, platform frame (relative to their centroid is
        usual, but any origin works: the platform frame's origin is what ``neutral_position_m`` places)
    neutral_position_m : (3,) platform-frame origin at neutral, base frame (z down: above the base is
        negative z)
    pilot_point_m : (3,) the pilot reference point, platform frame
    centre_of_rotation_m : (3,) the point the drive translates and rotates about, platform frame
    leg_length_limits_m : (min, max) actuator length limits, m (all legs)
    leg_velocity_m_s, leg_acceleration_m_s2 : actuator rate and acceleration limits
    """

    base_joints_m: FloatArray
    platform_joints_m: FloatArray
    neutral_position_m: FloatArray
    leg_length_limits_m: tuple[float, float]
    leg_velocity_m_s: float
    leg_acceleration_m_s2: float
    pilot_point_m: FloatArray = field(default_factory=lambda: np.zeros(3))
    centre_of_rotation_m: FloatArray = field(default_factory=lambda: np.zeros(3))
    notes: str = ""

    def _key(self) -> tuple[Any, ...]:
        return (self.base_joints_m.tobytes(), self.platform_joints_m.tobytes(), self.neutral_position_m.tobytes(),
                self.pilot_point_m.tobytes(), self.centre_of_rotation_m.tobytes(), self.leg_length_limits_m,
                self.leg_velocity_m_s, self.leg_acceleration_m_s2, self.notes)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, HexapodGeometry) and self._key() == other._key()

    def __hash__(self) -> int:
        return hash(self._key())

    def __post_init__(self) -> None:
        for name, shape in (("base_joints_m", (6, 3)), ("platform_joints_m", (6, 3)), ("neutral_position_m", (3,)),
                            ("pilot_point_m", (3,)), ("centre_of_rotation_m", (3,))):
            a = np.array(getattr(self, name), dtype=np.float64)
            if a.shape != shape or not np.all(np.isfinite(a)):
                raise ValueError(f"hexapod.{name} must be a finite {' x '.join(map(str, shape))} array (m)")
            if np.any(np.abs(a) > 100.0):
                raise ValueError(f"hexapod.{name}: every coordinate must be within +-100 m")
            a.setflags(write=False)
            object.__setattr__(self, name, a)
        lo, hi = (float(v) for v in self.leg_length_limits_m)
        if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 < lo < hi):
            raise ValueError(f"hexapod.leg_length_limits_m must be [min, max] with 0 < min < max, got [{lo}, {hi}]")
        object.__setattr__(self, "leg_length_limits_m", (lo, hi))
        for name in ("leg_velocity_m_s", "leg_acceleration_m_s2"):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"hexapod.{name} must be positive and finite, got {v}")
            object.__setattr__(self, name, v)
        self._check_layout()

    def _check_layout(self) -> None:
        a, b = self.base_joints_m, self.platform_joints_m
        for name, j in (("base_joints_m", a), ("platform_joints_m", b)):
            dist = np.linalg.norm(j[:, None, :] - j[None, :, :], axis=2) + np.eye(6)
            if np.min(dist) < 1e-3:
                ij = np.unravel_index(int(np.argmin(dist)), dist.shape)
                raise ValueError(f"hexapod.{name}: degenerate layout, joints {int(ij[0]) + 1} and {int(ij[1]) + 1} "
                                 f"coincide")
        l0 = self.neutral_lengths
        if np.min(l0) < 1e-3:
            raise ValueError("hexapod.neutral_position_m: degenerate layout, a leg has zero length at neutral")
        lo, hi = self.leg_length_limits_m
        for i, li in enumerate(l0):
            if not (lo < li < hi):
                raise ValueError(f"hexapod.leg_length_limits_m: leg {i + 1} at the neutral pose is {li:.4f} m, "
                                 f"outside the stroke [{lo:.4f}, {hi:.4f}] m")
        jac = _jacobian(self, np.zeros(6))
        cond = float(np.linalg.cond(jac))
        if not (math.isfinite(cond) and cond < _MAX_COND):
            raise ValueError(f"hexapod.platform_joints_m: degenerate layout, the legs' Jacobian at the neutral pose "
                             f"is singular (condition number {cond:.3g}): the platform could move with every leg "
                             f"held (e.g. legs lying in radial planes, or all joints on a line)")

    # derived ---------------------------------------------------------------------------------
    @property
    def cor_neutral(self) -> FloatArray:
        """(3,) the centre of rotation at neutral, base frame."""
        return np.asarray(self.neutral_position_m + self.centre_of_rotation_m, dtype=np.float64)

    @property
    def joints_about_cor(self) -> FloatArray:
        """(6, 3) platform joints relative to the centre of rotation, platform frame (q_i = b_i - c)."""
        return np.asarray(self.platform_joints_m - self.centre_of_rotation_m[None, :], dtype=np.float64)

    @property
    def neutral_lengths(self) -> FloatArray:
        """(6,) leg lengths at the neutral pose, m."""
        d = self.neutral_position_m[None, :] + self.platform_joints_m - self.base_joints_m
        return np.asarray(np.linalg.norm(d, axis=1), dtype=np.float64)

    @property
    def pilot_offset_m(self) -> tuple[float, float, float]:
        """The pilot reference point relative to the centre of rotation (the drive's pilot offset)."""
        r = self.pilot_point_m - self.centre_of_rotation_m
        return (float(r[0]), float(r[1]), float(r[2]))

    # JSON --------------------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """The expanded form (explicit joints), which :meth:`from_dict` reads back."""
        d: dict[str, Any] = {
            "base_joints_m": self.base_joints_m.tolist(),
            "platform_joints_m": self.platform_joints_m.tolist(),
            "neutral_position_m": self.neutral_position_m.tolist(),
            "pilot_point_m": self.pilot_point_m.tolist(),
            "centre_of_rotation_m": self.centre_of_rotation_m.tolist(),
            "leg_length_limits_m": list(self.leg_length_limits_m),
            "leg_velocity_m_s": self.leg_velocity_m_s,
            "leg_acceleration_m_s2": self.leg_acceleration_m_s2,
            "neutral_leg_lengths_m": self.neutral_lengths.tolist(),
        }
        if self.notes:
            d["notes"] = self.notes
        return d

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> HexapodGeometry:
        """From a simulator's ``hexapod`` object (explicit joints or radii + pair angles)."""
        if not isinstance(d, Mapping):
            raise ValueError("hexapod must be a JSON object")
        extra = set(d) - HEXAPOD_KEYS - {"neutral_leg_lengths_m"}
        if extra:
            raise ValueError(f"hexapod: unknown field(s) {sorted(extra)}; allowed: {sorted(HEXAPOD_KEYS)}")
        base = _joints(d, "base")
        plat = _joints(d, "platform")
        if ("neutral_height_m" in d) == ("neutral_position_m" in d):
            raise ValueError("hexapod: give exactly one of 'neutral_height_m' (platform above the base plane, m) "
                             "or 'neutral_position_m' ([x, y, z] base frame, z down)")
        if "neutral_height_m" in d:
            p0 = np.array([0.0, 0.0, -_pos(d, "neutral_height_m", "hexapod")])
        else:
            p0 = _vec(d["neutral_position_m"], "hexapod.neutral_position_m")
        pilot = _vec(d["pilot_point_m"], "hexapod.pilot_point_m") if "pilot_point_m" in d else np.zeros(3)
        cor = (_vec(d["centre_of_rotation_m"], "hexapod.centre_of_rotation_m") if "centre_of_rotation_m" in d
               else np.zeros(3))
        if ("leg_length_limits_m" in d) == ("stroke_m" in d):
            raise ValueError("hexapod: give exactly one of 'leg_length_limits_m' ([min, max], m) or 'stroke_m' "
                             "(+- about the neutral leg length, m)")
        if "stroke_m" in d:
            s = _pos(d, "stroke_m", "hexapod")
            l0 = np.linalg.norm(p0[None, :] + plat - base, axis=1)
            if np.ptp(l0) > 1e-9:
                raise ValueError("hexapod.stroke_m needs equal neutral leg lengths (they differ by "
                                 f"{np.ptp(l0):.3g} m): give leg_length_limits_m instead")
            lims = (float(l0[0]) - s, float(l0[0]) + s)
        else:
            lv = _vec(d["leg_length_limits_m"], "hexapod.leg_length_limits_m", 2)
            lims = (float(lv[0]), float(lv[1]))
        notes = d.get("notes", "")
        if not isinstance(notes, str):
            raise ValueError("hexapod.notes must be a string")
        geo = cls(base, plat, p0, lims, _pos(d, "leg_velocity_m_s", "hexapod"),
                  _pos(d, "leg_acceleration_m_s2", "hexapod"), pilot, cor, notes)
        if "neutral_leg_lengths_m" in d:  # written by to_dict for readers; must agree when read back
            given = _vec(d["neutral_leg_lengths_m"], "hexapod.neutral_leg_lengths_m", 6)
            if np.max(np.abs(given - geo.neutral_lengths)) > 1e-6:
                raise ValueError("hexapod.neutral_leg_lengths_m disagrees with the joints and neutral position "
                                 "(it is derived: leave it out)")
        return geo


# --------------------------------------------------------------------------------------------
def rotation_matrices(angles: FloatArray) -> FloatArray:
    """(N, 3, 3) R = Rz(yaw) Ry(pitch) Rx(roll) (platform -> base) from (N, 3) 3-2-1 Euler angles."""
    a = np.atleast_2d(np.asarray(angles, dtype=np.float64))
    sf, cf = np.sin(a[:, 0]), np.cos(a[:, 0])
    st, ct = np.sin(a[:, 1]), np.cos(a[:, 1])
    sp, cp = np.sin(a[:, 2]), np.cos(a[:, 2])
    r = np.empty((a.shape[0], 3, 3))
    r[:, 0, 0] = ct * cp
    r[:, 0, 1] = sf * st * cp - cf * sp
    r[:, 0, 2] = cf * st * cp + sf * sp
    r[:, 1, 0] = ct * sp
    r[:, 1, 1] = sf * st * sp + cf * cp
    r[:, 1, 2] = cf * st * sp - sf * cp
    r[:, 2, 0] = -st
    r[:, 2, 1] = sf * ct
    r[:, 2, 2] = cf * ct
    return r


def body_rates(angles: FloatArray, rates: FloatArray, accels: FloatArray) -> tuple[FloatArray, FloatArray]:
    """(N, 3) body angular velocity and acceleration from Euler angles, rates and accelerations
    (omega_B = E eta', alpha_B = E' eta' + E eta''), the drive's convention (docs/drive.md step 4)."""
    a = np.atleast_2d(angles)
    d = np.atleast_2d(rates)
    dd = np.atleast_2d(accels)
    sf, cf = np.sin(a[:, 0]), np.cos(a[:, 0])
    st, ct = np.sin(a[:, 1]), np.cos(a[:, 1])
    fd, td, pd = d[:, 0], d[:, 1], d[:, 2]
    w = np.column_stack([fd - st * pd, cf * td + sf * ct * pd, -sf * td + cf * ct * pd])
    al = np.column_stack([
        dd[:, 0] - st * dd[:, 2] - ct * td * pd,
        cf * dd[:, 1] + sf * ct * dd[:, 2] - sf * fd * td + (cf * ct * fd - sf * st * td) * pd,
        -sf * dd[:, 1] + cf * ct * dd[:, 2] - cf * fd * td + (-sf * ct * fd - cf * st * td) * pd,
    ])
    return np.asarray(w, dtype=np.float64), np.asarray(al, dtype=np.float64)


@dataclass(frozen=True)
class LegKinematics:
    """Leg lengths (m), rates (m/s) and accelerations (m/s^2), each (N, 6)."""

    length: FloatArray
    rate: FloatArray
    acceleration: FloatArray


def leg_lengths(geo: HexapodGeometry, pose: FloatArray) -> FloatArray:
    """(N, 6) leg lengths for drive poses (N, 6): centre-of-rotation displacement from neutral (m,
    base frame) and 3-2-1 Euler angles (rad)."""
    p = np.atleast_2d(np.asarray(pose, dtype=np.float64))
    r = np.einsum("nij,kj->nki", rotation_matrices(p[:, 3:]), geo.joints_about_cor)
    d = (geo.cor_neutral + p[:, :3])[:, None, :] + r - geo.base_joints_m[None, :, :]
    return np.asarray(np.sqrt(np.einsum("nki,nki->nk", d, d)), dtype=np.float64)


def leg_kinematics(geo: HexapodGeometry, pose: FloatArray, velocity: FloatArray,
                   acceleration: FloatArray) -> LegKinematics:
    """Inverse kinematics over a whole history (section 9.2), vectorised: pose, velocity and
    acceleration are (N, 6) drive quantities (rail translation of the centre of rotation, Euler
    angles and their first and second time derivatives)."""
    p = np.atleast_2d(np.asarray(pose, dtype=np.float64))
    v = np.atleast_2d(np.asarray(velocity, dtype=np.float64))
    a = np.atleast_2d(np.asarray(acceleration, dtype=np.float64))
    rot = rotation_matrices(p[:, 3:])
    wb, ab = body_rates(p[:, 3:], v[:, 3:], a[:, 3:])
    w = np.einsum("nij,nj->ni", rot, wb)
    al = np.einsum("nij,nj->ni", rot, ab)
    r = np.einsum("nij,kj->nki", rot, geo.joints_about_cor)          # (N, 6, 3)
    d = (geo.cor_neutral + p[:, :3])[:, None, :] + r - geo.base_joints_m[None, :, :]
    length = np.sqrt(np.einsum("nki,nki->nk", d, d))
    n = d / length[:, :, None]
    wn = np.broadcast_to(w[:, None, :], r.shape)
    vel = v[:, None, :3] + np.cross(wn, r)
    rate = np.einsum("nki,nki->nk", n, vel)
    acc = a[:, None, :3] + np.cross(np.broadcast_to(al[:, None, :], r.shape), r) + np.cross(wn, np.cross(wn, r))
    lacc = np.einsum("nki,nki->nk", n, acc) + (np.einsum("nki,nki->nk", vel, vel) - rate * rate) / length
    return LegKinematics(np.asarray(length, dtype=np.float64), np.asarray(rate, dtype=np.float64),
                         np.asarray(lacc, dtype=np.float64))


def _jacobian(geo: HexapodGeometry, pose: FloatArray) -> FloatArray:
    """(6, 6) d(leg lengths) / d(pose): translation columns n_i, angle columns (r_i x n_i) . R E."""
    p = np.asarray(pose, dtype=np.float64)
    rot = rotation_matrices(p[3:])[0]
    r = geo.joints_about_cor @ rot.T
    d = geo.cor_neutral + p[:3] + r - geo.base_joints_m
    n = d / np.linalg.norm(d, axis=1)[:, None]
    sf, cf = math.sin(p[3]), math.cos(p[3])
    st, ct = math.sin(p[4]), math.cos(p[4])
    e = np.array([[1.0, 0.0, -st], [0.0, cf, sf * ct], [0.0, -sf, cf * ct]])
    return np.asarray(np.hstack([n, np.cross(r, n) @ rot @ e]), dtype=np.float64)


def forward_kinematics(geo: HexapodGeometry, lengths: FloatArray, guess: FloatArray | None = None,
                       tol: float = 1e-13, max_iter: int = 50) -> FloatArray:
    """Pose(s) (6,) or (N, 6) whose leg lengths are ``lengths`` ((6,) or (N, 6)), by Newton iteration
    from ``guess`` (default neutral; along a history each step starts from the previous answer).

    Raises ``ValueError`` if an iteration does not converge (lengths out of reach, or a singular pose).
    """
    lt = np.asarray(lengths, dtype=np.float64)
    single = lt.ndim == 1
    lt = np.atleast_2d(lt)
    out = np.empty((lt.shape[0], 6))
    x = np.zeros(6) if guess is None else np.array(guess, dtype=np.float64).ravel()[:6]
    for k in range(lt.shape[0]):
        for _ in range(max_iter):
            res = leg_lengths(geo, x)[0] - lt[k]
            if np.max(np.abs(res)) < tol:
                break
            try:
                x = x - np.linalg.solve(_jacobian(geo, x), res)
            except np.linalg.LinAlgError:
                raise ValueError(f"forward kinematics reached a singular pose at row {k}") from None
            if not np.all(np.isfinite(x)):
                raise ValueError(f"forward kinematics diverged at row {k}")
        else:
            raise ValueError(f"forward kinematics did not converge at row {k} (residual "
                             f"{np.max(np.abs(res)):.3g} m)")
        out[k] = x
    return out[0] if single else out


# --------------------------------------------------------------------------------------------
def stroke_use(geo: HexapodGeometry, lengths: FloatArray) -> FloatArray:
    """(N, 6) fraction of the stroke used on each side of neutral: (l - l0) / (l_max - l0) when longer
    than at neutral, (l0 - l) / (l0 - l_min) when shorter (1 = at a limit; the drive's margin applies
    to this)."""
    ln = np.atleast_2d(np.asarray(lengths, dtype=np.float64))
    l0 = geo.neutral_lengths[None, :]
    lo, hi = geo.leg_length_limits_m
    return np.asarray(np.where(ln >= l0, (ln - l0) / (hi - l0), (l0 - ln) / (l0 - lo)), dtype=np.float64)


def stroke_margin(geo: HexapodGeometry, lengths: FloatArray) -> tuple[FloatArray, FloatArray, npt.NDArray[np.int64]]:
    """Per step, the smallest distance of any leg to a length limit: (margin m (N,), margin as % of the
    full stroke l_max - l_min (N,), 0-based index of that leg (N,)).  Negative = beyond a limit."""
    ln = np.atleast_2d(np.asarray(lengths, dtype=np.float64))
    lo, hi = geo.leg_length_limits_m
    m = np.minimum(ln - lo, hi - ln)
    leg = np.argmin(m, axis=1)
    mm = m[np.arange(m.shape[0]), leg]
    return np.asarray(mm, dtype=np.float64), np.asarray(100.0 * mm / (hi - lo), dtype=np.float64), leg.astype(np.int64)


def _inside(geo: HexapodGeometry, poses: FloatArray, margin: float) -> npt.NDArray[np.bool_]:
    return np.asarray(np.all(stroke_use(geo, leg_lengths(geo, poses)) <= margin, axis=1))


def _bisect_rays(geo: HexapodGeometry, dirs: FloatArray, base_pose: FloatArray, margin: float, top: float,
                 tol: float, n_scan: int = 64) -> FloatArray:
    """Largest t along each (K, 6) direction from ``base_pose`` up to which every leg stays within
    margin x stroke: a scan in ``n_scan`` steps finds the first step out of stroke (so a ray that leaves
    and re-enters the workspace stops at the first exit), then bisection to ``tol``."""
    k = dirs.shape[0]
    ts = np.linspace(0.0, top, n_scan + 1)[1:]
    poses = base_pose[None, None, :] + ts[None, :, None] * dirs[:, None, :]
    ok = _inside(geo, poses.reshape(-1, 6), margin).reshape(k, n_scan)
    first_out = np.argmax(~ok, axis=1)
    if np.any(np.all(ok, axis=1)):
        raise ValueError(f"the envelope reaches beyond {top:g} along some direction; raise the search radius")
    hi = ts[first_out]
    lo = np.where(first_out > 0, ts[np.maximum(first_out - 1, 0)], 0.0)
    while np.max(hi - lo) > tol:
        mid = 0.5 * (lo + hi)
        inside = _inside(geo, base_pose[None, :] + mid[:, None] * dirs, margin)
        lo = np.where(inside, mid, lo)
        hi = np.where(inside, hi, mid)
    return lo


def single_axis_excursions(geo: HexapodGeometry, margin: float = 1.0, tol: float = 1e-7) -> FloatArray:
    """(6, 2) single-degree-of-freedom excursions from neutral [negative, positive] per axis (m, rad;
    both entries >= 0), by bisection until a leg reaches margin x its stroke (domain section 9.3)."""
    dirs = np.vstack([np.eye(6), -np.eye(6)])
    span = float(np.ptp(np.asarray(geo.leg_length_limits_m)))
    top = np.where(np.arange(12) % 6 < 3, 4.0 * span + 1.0, math.pi / 2 - 1e-6)
    t = np.empty(12)
    for i in range(12):  # the search radius differs between translations and rotations
        t[i] = _bisect_rays(geo, dirs[i:i + 1], np.zeros(6), margin, float(top[i]), tol)[0]
    return np.column_stack([t[6:], t[:6]])


@dataclass(frozen=True)
class Envelope:
    """The reachable translational envelope at a fixed attitude: a closed (n_elevation + 1, n_azimuth + 1)
    grid of points (base frame, centre-of-rotation displacement from neutral, m), with the radius found
    along each direction."""

    directions: FloatArray   # (ne + 1, na + 1, 3) unit vectors
    radius: FloatArray       # (ne + 1, na + 1) m
    points: FloatArray       # (ne + 1, na + 1, 3) m
    attitude: FloatArray     # (3,) rad

    def to_dict(self) -> dict[str, Any]:
        return {"points_m": self.points.tolist(), "radius_m": self.radius.tolist(),
                "attitude_rad": self.attitude.tolist()}


def translational_envelope(geo: HexapodGeometry, n_azimuth: int = 24, n_elevation: int = 12,
                           attitude: Sequence[float] = (0.0, 0.0, 0.0), margin: float = 1.0,
                           tol: float = 1e-5) -> Envelope:
    """Radial bisection from neutral along a latitude-longitude grid of directions (section 9.3): where
    the centre of rotation can go with the platform held at ``attitude`` and every leg within margin x
    stroke.  At neutral attitude it is a hexagonal bipyramid-like solid."""
    az = np.linspace(0.0, 2.0 * math.pi, n_azimuth + 1)
    el = np.linspace(-math.pi / 2, math.pi / 2, n_elevation + 1)
    ee, aa = np.meshgrid(el, az, indexing="ij")
    dirs = np.stack([np.cos(ee) * np.cos(aa), np.cos(ee) * np.sin(aa), np.sin(ee)], axis=-1)
    flat = dirs.reshape(-1, 3)
    att = np.array([float(v) for v in attitude])
    base_pose = np.r_[np.zeros(3), att]
    if not _inside(geo, base_pose[None, :], margin)[0]:
        raise ValueError("the attitude puts a leg out of stroke at the neutral position")
    span = float(np.ptp(np.asarray(geo.leg_length_limits_m)))
    rad = _bisect_rays(geo, np.hstack([flat, np.zeros_like(flat)]), base_pose, margin, 4.0 * span + 1.0, tol)
    radius = rad.reshape(ee.shape)
    return Envelope(dirs, radius, dirs * radius[..., None], att)


def centroid_displacement(geo: HexapodGeometry, pose: FloatArray) -> FloatArray:
    """(N, 6) the platform-frame origin's (centroid's) displacement from neutral and the Euler angles,
    from drive poses about the centre of rotation c: x + c - R c."""
    p = np.atleast_2d(np.asarray(pose, dtype=np.float64))
    rc = np.einsum("nij,j->ni", rotation_matrices(p[:, 3:]), geo.centre_of_rotation_m)
    out = p.copy()
    out[:, :3] = p[:, :3] + geo.centre_of_rotation_m[None, :] - rc
    return out
