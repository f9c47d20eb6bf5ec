"""The :class:`Trajectory` type and the section-3 rules that turn a numeric table into one.

Shared by the canonical reader (:mod:`motioncore.trajectory`) and the importers
(:mod:`motioncore.importers`), below both so that neither imports the other's reader:
``units <- csvio <- table <- importers <- trajectory``.

:func:`from_table` applies, to a header of canonical column names and a float table: duplicate
rows, time order, duration, channel presence, units (given, or inferred from the 1-g level of
heave), physical bounds, resampling and rate differentiation.  Every problem it finds before it
has to stop is reported in one :class:`~motioncore.csvio.TrajectoryError`.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from .csvio import TrajectoryError, drop_consecutive_duplicates, split_header
from .units import AXES, DEG, G0, ROTATIONAL, TRANSLATIONAL, unit_factor

__all__ = [
    "Trajectory",
    "from_table",
    "header_problems",
    "differentiate_rate",
    "duration_problems",
    "MIN_DURATION_S",
    "MAX_DURATION_S",
    "MAX_ACCEL_G",
    "MAX_ANGULAR_ACCEL_DEG_S2",
    "JITTER_TOL",
]

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

MIN_DURATION_S = 2.0
MAX_DURATION_S = 4 * 3600.0
MAX_ACCEL_G = 100.0
"""Default physical bound on |specific force| of a translational channel, g."""
MAX_ANGULAR_ACCEL_DEG_S2 = 10_000.0
"""Default physical bound on |angular acceleration| of a rotational channel, deg/s^2."""
JITTER_TOL = 1e-3
"""Relative deviation of a sample interval from the median above which a file is resampled."""


@dataclass(frozen=True)
class Trajectory:
    """Desired pilot-station accelerations on a uniform time grid, SI.

    Attributes
    ----------
    time : (N,) float array, s, uniform spacing, starting at the file's first time.
    accel : (N, 6) float array; columns surge, sway, heave (specific force, m/s^2, heave is
        f_z and reads -g at rest) and roll, pitch, yaw (angular acceleration, rad/s^2).
    name : str
    warnings : tuple of str — every inference, resampling or dropped row, never silent.
    """

    time: FloatArray
    accel: FloatArray
    name: str = "trajectory"
    warnings: tuple[str, ...] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        t = np.asarray(self.time, dtype=np.float64)
        a = np.asarray(self.accel, dtype=np.float64)
        if t.ndim != 1 or a.shape != (t.size, 6):
            raise ValueError(f"time must be (N,) and accel (N, 6); got {t.shape} and {a.shape}")
        if t.size < 2:
            raise ValueError("a trajectory needs at least 2 samples")
        object.__setattr__(self, "time", t)
        object.__setattr__(self, "accel", a)

    @property
    def dt(self) -> float:
        """Sample interval, s."""
        return float((self.time[-1] - self.time[0]) / (self.time.size - 1))

    @property
    def rate_hz(self) -> float:
        return 1.0 / self.dt

    @property
    def duration_s(self) -> float:
        return float(self.time[-1] - self.time[0])

    @property
    def n(self) -> int:
        return int(self.time.size)

    def heave_plus_g(self) -> FloatArray:
        """Heave as the paper plots it, A_heave + g (0 at rest), m/s^2."""
        return self.accel[:, 2] + G0

    def resampled(self, rate_hz: float) -> Trajectory:
        """The same trajectory linearly interpolated onto a uniform grid at ``rate_hz``."""
        if rate_hz <= 0 or not math.isfinite(rate_hz):
            raise ValueError(f"rate_hz must be positive and finite, got {rate_hz}")
        if abs(rate_hz - self.rate_hz) <= 1e-9 * rate_hz:
            return self
        n = int(math.floor(self.duration_s * rate_hz + 1e-9)) + 1
        t = self.time[0] + np.arange(n) / rate_hz
        a = np.column_stack([np.interp(t, self.time, self.accel[:, j]) for j in range(6)])
        return Trajectory(t, a, self.name, self.warnings)


# --------------------------------------------------------------------------------------------
# header

_CHANNEL_NAMES = {
    "surge": ("surge", "accel"),
    "sway": ("sway", "accel"),
    "heave": ("heave", "accel"),
    "heave_plus_g": ("heave", "accel+g"),
    "roll": ("roll", "angacc"),
    "pitch": ("pitch", "angacc"),
    "yaw": ("yaw", "angacc"),
    "roll_rate": ("roll", "rate"),
    "pitch_rate": ("pitch", "rate"),
    "yaw_rate": ("yaw", "rate"),
}


@dataclass
class _Plan:
    """What a canonical header says: time column, channels (column, kind, unit), ignored columns."""

    time: int | None = None
    time_factor: float | None = None
    found: dict[str, tuple[int, str, str | None]] = field(default_factory=dict)
    factors: dict[str, float] = field(default_factory=dict)
    ignored: list[int] = field(default_factory=list)
    problems: list[TrajectoryError] = field(default_factory=list)


def _analyse(header: Sequence[str], row: int, missing_fix: str | None) -> _Plan:
    plan = _Plan()
    names_units = [split_header(h) for h in header]
    names = [n for n, _ in names_units]
    probs = plan.problems
    if any(not h.strip() for h in header):
        probs.append(TrajectoryError("a header cell is empty", row=row, fix="name every column"))
    if "time" not in names:
        probs.append(TrajectoryError("there is no time column", row=row, fix="name the first column 'time [s]'"))
    first_of: dict[str, int] = {}
    for i, nm in enumerate(names):
        if nm and nm in first_of:
            probs.append(TrajectoryError("the column appears twice", row=row, column=header[i], fix="keep one of them"))
        first_of.setdefault(nm, i)
    if "time" in first_of:
        ti = first_of["time"]
        plan.time = ti
        try:
            plan.time_factor = unit_factor(names_units[ti][1] or "s", "time")
        except ValueError as e:
            probs.append(TrajectoryError(str(e), row=row, column=header[ti], fix="write the time column as 'time [s]'"))
    for i, (nm, unit) in enumerate(names_units):
        if i == plan.time or (nm in first_of and first_of[nm] != i):
            continue
        if nm not in _CHANNEL_NAMES:
            plan.ignored.append(i)
            continue
        axis, kind = _CHANNEL_NAMES[nm]
        if axis in plan.found:
            probs.append(TrajectoryError(f"channel {axis} is given twice", row=row, column=header[i],
                                         fix=f"keep one column for {axis}"))
            continue
        plan.found[axis] = (i, kind, unit)
        if unit is not None:
            quantity = "accel" if kind in ("accel", "accel+g") else kind
            try:
                plan.factors[axis] = unit_factor(unit, quantity)
            except ValueError as e:
                accepted = {"accel": "m/s^2, ft/s^2 or g", "angacc": "rad/s^2 or deg/s^2",
                            "rate": "rad/s or deg/s"}[quantity]
                probs.append(TrajectoryError(str(e), row=row, column=header[i], fix=f"use {accepted}"))
    missing = [a for a in AXES if a not in plan.found]
    if missing:
        def alt(axis: str) -> str:
            return " (or heave_plus_g)" if axis == "heave" else f" (or {axis}_rate)" if axis in ROTATIONAL else ""
        if len(missing) == 1:
            axis = missing[0]
            probs.append(TrajectoryError(f"missing channel {axis}", row=row, column=axis,
                                         fix=missing_fix or f"add a column '{axis} [unit]'{alt(axis)}"))
        else:
            probs.append(TrajectoryError(
                f"missing channels {', '.join(missing)}", row=row,
                fix=missing_fix or "add the columns " + ", ".join(f"'{a} [unit]'{alt(a)}" for a in missing)))
    return plan


def header_problems(header: Sequence[str], *, header_row: int = 1, missing_fix: str | None = None) -> list[TrajectoryError]:
    """The problems a canonical header has by itself (no time column, missing channels, units ...).

    ``missing_fix`` replaces the fix of the missing-channel problem (the readers pass a hint to
    the right mapping preset when the header is a known log's).
    """
    return _analyse(header, header_row, missing_fix).problems


# --------------------------------------------------------------------------------------------
# table rules


def rate_window_samples(n: int, dt: float, window_s: float) -> int:
    """Samples in :func:`differentiate_rate`'s window: ``window_s / dt`` rounded to an odd count, at
    least 5 and at most the ``n`` samples there are.  The window actually applied spans
    ``(samples - 1) * dt`` (at 10 Hz a 0.05 s request is 5 samples: 0.4 s)."""
    w = max(5, int(round(window_s / dt)) | 1)
    if w > n:
        w = n if n % 2 == 1 else n - 1
    return w


def differentiate_rate(time: FloatArray, rate: FloatArray, window_s: float = 0.05) -> FloatArray:
    """Angular acceleration from an angular-rate signal, with smoothing.

    A Savitzky-Golay first derivative (quadratic fit) over a window of ``window_s`` seconds
    (at least 5 samples, odd) on the uniform grid; at the ends the fit is extrapolated.  On
    noise-free polynomial data of degree <= 2 it is exact.

    Parameters
    ----------
    time : (N,) uniform, s
    rate : (N,) rad/s
    window_s : float, smoothing window in s
    """
    from scipy.signal import savgol_filter

    n = rate.size
    dt = float((time[-1] - time[0]) / (n - 1))
    w = rate_window_samples(n, dt, window_s)
    if w < 3:
        return np.gradient(rate, dt)
    return np.asarray(savgol_filter(rate, w, min(2, w - 1), deriv=1, delta=dt, mode="interp"), dtype=np.float64)


def _uniform(time: FloatArray, data: FloatArray, warnings: list[str]) -> tuple[FloatArray, FloatArray]:
    """Resample non-uniform samples onto a uniform grid at the median interval (linear)."""
    dt = np.diff(time)
    med = float(np.median(dt, overwrite_input=True))  # partitions dt in place: min and max are unchanged
    # max |dt - med| without an (N,) temporary: subtracting a constant keeps the order
    if max(float(dt.max()) - med, med - float(dt.min())) <= JITTER_TOL * med:
        return time, data
    n = int(math.floor((time[-1] - time[0]) / med + 1e-9)) + 1
    t = time[0] + np.arange(n) * med
    out = np.column_stack([np.interp(t, time, data[:, j]) for j in range(data.shape[1])])
    warnings.append(
        f"sampling was non-uniform (intervals {dt.min():.6g}..{dt.max():.6g} s); resampled by linear "
        f"interpolation to a uniform {1.0 / med:.6g} Hz ({n} samples)"
    )
    return t, out


def _time_problems(t: FloatArray, lines: IntArray, column: str) -> list[TrajectoryError]:
    if t.size < 2:
        return [TrajectoryError("fewer than 2 data rows", fix="give at least 2 s of samples")]
    bad = np.nonzero(np.diff(t) <= 0)[0]
    if bad.size:
        k = int(bad[0]) + 1
        return [TrajectoryError(
            f"time {t[k]:.6g} s does not increase (previous row has {t[k - 1]:.6g} s)",
            row=int(lines[k]), column=column,
            fix="sort the rows by time and remove rows that repeat a time with different values")]
    return duration_problems(float(t[-1] - t[0]))


def duration_problems(duration_s: float) -> list[TrajectoryError]:
    """Shorter than 2 s or longer than 4 h (product section 3)."""
    if duration_s < MIN_DURATION_S:
        return [TrajectoryError(f"the trajectory lasts {duration_s:.3g} s, shorter than {MIN_DURATION_S:g} s",
                                fix="give at least 2 s of samples")]
    if duration_s > MAX_DURATION_S:
        return [TrajectoryError(f"the trajectory lasts {duration_s:.6g} s, longer than 4 h",
                                fix="split it into pieces of at most 4 h")]
    return []


_CHUNK = 65_536
"""Rows per chunk of the in-place steps (bounds, the accel table written over the read table)."""


def _first_over(si: FloatArray, bound: float) -> int | None:
    over = ~(np.abs(si) <= bound)  # NaN and inf count as over
    if not over.any():
        return None
    return int(np.argmax(over))


def from_table(
    header: Sequence[str],
    rows: FloatArray,
    *,
    name: str = "trajectory",
    line_numbers: IntArray | None = None,
    warnings: Iterable[str] = (),
    rate_window_s: float = 0.05,
    header_row: int = 1,
    max_accel_g: float | None = MAX_ACCEL_G,
    max_angular_accel_deg_s2: float | None = MAX_ANGULAR_ACCEL_DEG_S2,
    missing_fix: str | None = None,
    consume: bool = False,
) -> Trajectory:
    """Build a :class:`Trajectory` from a canonical header and a numeric table.

    ``rows`` is (N, len(header)); ``line_numbers`` gives each row's line in the source file
    for error messages (default: row index + 2), ``header_row`` the header's.  Applies the
    section-3 rules: duplicate rows, time order, duration, channel presence, unit inference,
    physical bounds (``max_accel_g`` on |specific force|, ``max_angular_accel_deg_s2`` on
    |angular acceleration|, also of differentiated rates; None switches a bound off),
    resampling.  Rate channels are differentiated with :func:`differentiate_rate` over
    ``rate_window_s`` seconds.  Every problem found before one stops the analysis is reported
    in one :class:`TrajectoryError`.

    ``consume=True`` lets the result's accel table take the memory of ``rows`` (which must be
    an array the caller owns and drops, with no views of it left): the readers pass it, so
    that a file costs one table, not two.
    """
    warn = list(warnings)
    header = list(header)
    if line_numbers is None:
        line_numbers = np.arange(rows.shape[0], dtype=np.int64) + 2
    plan = _analyse(header, header_row, missing_fix)
    problems = list(plan.problems)

    # exact duplicate rows, then time order and duration
    rows, line_numbers, n_dup, first_dup = drop_consecutive_duplicates(rows, line_numbers)
    if n_dup:
        warn.append(f"dropped {n_dup} exact duplicate row(s) (first at row {first_dup})")
    t = np.empty(0)
    if plan.time is not None and plan.time_factor is not None:
        t = rows[:, plan.time] * plan.time_factor
        with np.errstate(all="ignore"):
            problems += _time_problems(t, line_numbers, header[plan.time])
    if problems:
        raise TrajectoryError.combine(problems)
    assert plan.time is not None
    found = plan.found
    for i in plan.ignored:
        warn.append(f"column {header[i]!r} is not a channel and was ignored")

    # translational unit inference from the 1-g level of heave
    inferred: str | None = None
    if any(found[a][2] is None for a in TRANSLATIONAL):
        hi, hkind, hunit = found["heave"]
        if hunit is not None:
            inferred = hunit
        elif hkind == "accel":
            level = float(np.median(np.abs(rows[:, hi])))
            for u, g_level in (("m/s^2", G0), ("ft/s^2", G0 / 0.3048), ("g", 1.0)):
                if abs(level - g_level) <= 0.2 * g_level:
                    inferred = u
                    break
        if inferred is None:
            raise TrajectoryError(
                "translational units are missing and cannot be inferred from the 1-g level of heave",
                row=header_row, column=header[found["heave"][0]],
                fix="write the unit in brackets, e.g. 'surge [ft/s^2]'")
    units: dict[str, str] = {}
    factors: dict[str, float] = {}
    notes: dict[str, list[str]] = {axis: [] for axis in AXES}  # per axis, after the resampling note
    for axis in AXES:
        i, kind, unit = found[axis]
        if unit is None:
            if kind in ("accel", "accel+g"):
                assert inferred is not None
                unit = inferred
                notes[axis].append(f"column {header[i]!r} has no unit; inferred {inferred} from the 1-g level of heave")
            else:
                unit = "deg/s^2" if kind == "angacc" else "deg/s"
                notes[axis].append(f"column {header[i]!r} has no unit; assumed {unit}")
        units[axis] = unit
        if axis in plan.factors:
            factors[axis] = plan.factors[axis]
        else:
            factors[axis] = unit_factor(unit, "accel" if kind in ("accel", "accel+g") else kind)

    # physical bounds, on the rows as read (rates: after differentiation, below), in chunks of rows
    checks = [(i, axis, kind, b) for axis in AXES for i, kind, _ in [found[axis]]
              if kind != "rate" and (b := _bound(axis, max_accel_g, max_angular_accel_deg_s2)) is not None]
    with np.errstate(all="ignore"):
        for r0 in range(0, rows.shape[0], _CHUNK):
            over: list[tuple[int, int, str]] = []
            for i, axis, kind, bound in checks:
                si = rows[r0 : r0 + _CHUNK, i] * factors[axis]
                if kind == "accel+g":
                    si -= G0
                k = _first_over(si, bound)
                if k is not None:
                    over.append((r0 + k, i, axis))
            if over:
                k, i, axis = min(over)
                raise _bound_error(axis, float(rows[k, i]), units[axis], int(line_numbers[k]), header[i],
                                   max_accel_g, max_angular_accel_deg_s2)

    t_read = t
    t, data = _uniform(t, rows, warn)
    rates: dict[int, FloatArray] = {}
    for j, axis in enumerate(AXES):
        i, kind, _ = found[axis]
        warn += notes[axis]
        if kind != "rate":
            continue
        with np.errstate(all="ignore"):
            rates[j] = differentiate_rate(t, data[:, i] * factors[axis], rate_window_s)
        dt = float((t[-1] - t[0]) / (t.size - 1))
        applied = rate_window_samples(t.size, dt, rate_window_s)
        span = (applied - 1) * dt  # first to last sample of the fit
        asked = "" if abs(span - rate_window_s) <= 1e-6 * rate_window_s else f"; {rate_window_s:g} s asked"
        warn.append(f"{axis} given as a rate; differentiated (Savitzky-Golay, {span:.3g} s window: "
                    f"{applied} samples{asked})")
        rate_bound = _bound(axis, max_accel_g, max_angular_accel_deg_s2)
        k = _first_over(rates[j], rate_bound) if rate_bound is not None else None
        if k is not None:
            src = min(int(np.searchsorted(t_read, t[k])), t_read.size - 1)
            raise _bound_error(axis, float(rates[j][k]) / DEG, "deg/s^2", int(line_numbers[src]), header[i],
                               max_accel_g, max_angular_accel_deg_s2, rate=True)
    del t_read
    if consume and data is rows and rows.flags.owndata and rows.flags.c_contiguous and rows.shape[1] >= 6:
        accel = _accel_over_rows(rows, found, factors, rates)
    else:
        accel = np.empty((t.size, 6))
        _accel_rows(data, found, factors, rates, 0, t.size, accel)
    return Trajectory(t, accel, name, tuple(warn))


def _accel_rows(data: FloatArray, found: dict[str, tuple[int, str, str | None]], factors: dict[str, float],
                rates: dict[int, FloatArray], r0: int, r1: int, out: FloatArray) -> None:
    """SI channels of rows r0..r1 of ``data`` into ``out`` (r1 - r0, 6)."""
    for j, axis in enumerate(AXES):
        i, kind, _ = found[axis]
        if kind == "rate":
            out[:, j] = rates[j][r0:r1]
        elif kind in ("accel", "accel+g"):
            out[:, j] = data[r0:r1, i] * factors[axis] - (G0 if kind == "accel+g" else 0.0)
        else:
            out[:, j] = data[r0:r1, i] * factors[axis]


def _accel_over_rows(rows: FloatArray, found: dict[str, tuple[int, str, str | None]], factors: dict[str, float],
                     rates: dict[int, FloatArray]) -> FloatArray:
    """The (N, 6) accel table written over the (N, k >= 6) table it is computed from, then the
    buffer shrunk in place: no second table.  Row r goes to flat[6r:6r+6], never ahead of the
    rows still to be read (6r <= k r), one chunk at a time through a small buffer."""
    n, k = rows.shape
    flat = rows.reshape(-1)
    chunk = np.empty((min(_CHUNK, n), 6))
    for r0 in range(0, n, _CHUNK):
        r1 = min(n, r0 + _CHUNK)
        part = chunk[: r1 - r0]
        _accel_rows(rows, found, factors, rates, r0, r1, part)
        flat[6 * r0 : 6 * r1] = part.reshape(-1)
    del flat
    rows.resize((n, 6), refcheck=False)  # realloc to the smaller size: no copy of the rows
    return rows


def _bound(axis: str, max_accel_g: float | None, max_angular_accel_deg_s2: float | None) -> float | None:
    """The bound in SI, or None."""
    if axis in TRANSLATIONAL:
        return None if max_accel_g is None else max_accel_g * G0
    return None if max_angular_accel_deg_s2 is None else max_angular_accel_deg_s2 * DEG


def _bound_error(axis: str, value: float, unit: str, row: int, column: str, max_accel_g: float | None,
                 max_angular_accel_deg_s2: float | None, *, rate: bool = False) -> TrajectoryError:
    if axis in TRANSLATIONAL:
        limit = f"{max_accel_g:g} g"
        param = "max_accel_g"
    else:
        limit = f"{max_angular_accel_deg_s2:g} deg/s^2"
        param = "max_angular_accel_deg_s2"
    what = f"the rate's derivative reaches {value:.6g} {unit}" if rate else f"{value:.6g} {unit}"
    return TrajectoryError(f"{what}, beyond the physical bound of {limit}", row=row, column=column,
                           fix=f"check the column's unit and sign, or remove the spike (the bound is {param})")
