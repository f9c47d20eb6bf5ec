"""Trajectories: desired pilot-station accelerations on a uniform time grid, and the canonical CSV.

Canonical CSV (product spec section 3)::

    time [s],surge [ft/s^2],sway [ft/s^2],heave [ft/s^2],roll [deg/s^2],pitch [deg/s^2],yaw [deg/s^2]

Inside the core every trajectory is SI: ``accel[:, 0:3]`` is specific force at the pilot station
in m/s^2 (body axes x forward, y right, z down; heave reads -g level at rest) and
``accel[:, 3:6]`` is body angular acceleration in rad/s^2.

All malformed input raises :class:`TrajectoryError`, whose message names the row (1-based line
number in the file, the header being line 1), the column and how to fix it.
"""

from __future__ import annotations

import csv
import io
import math
import os
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import numpy.typing as npt

from .units import AXES, G0, ROTATIONAL, TRANSLATIONAL, unit_factor

__all__ = [
    "Trajectory",
    "TrajectoryError",
    "read_trajectory",
    "parse_trajectory",
    "write_trajectory",
    "trajectory_to_csv",
    "from_table",
    "differentiate_rate",
    "MAX_BYTES",
    "MAX_ROWS",
    "MIN_DURATION_S",
    "MAX_DURATION_S",
]

FloatArray = npt.NDArray[np.float64]

MAX_BYTES = 50 * 1024 * 1024
MAX_ROWS = 2_000_000
MIN_DURATION_S = 2.0
MAX_DURATION_S = 4 * 3600.0
JITTER_TOL = 1e-3
"""Relative deviation of a sample interval from the median above which a file is resampled."""


class TrajectoryError(ValueError):
    """A trajectory file or table cannot be used.

    Attributes ``row`` (1-based line in the file, or None) and ``column`` (name, or None)
    locate the problem; ``fix`` says how to correct it.  ``str(err)`` is one line.
    """

    def __init__(self, problem: str, *, row: int | None = None, column: str | None = None, fix: str = ""):
        self.problem = problem
        self.row = row
        self.column = column
        self.fix = fix
        where = []
        if row is not None:
            where.append(f"row {row}")
        if column is not None:
            where.append(f"column {column!r}")
        msg = (", ".join(where) + ": " if where else "") + problem
        if fix:
            msg += f" (fix: {fix})"
        super().__init__(msg)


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
# header parsing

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


def _split_header(cell: str) -> tuple[str, str | None]:
    """``'surge [ft/s^2]'`` -> ``('surge', 'ft/s^2')``; a missing unit gives None."""
    cell = cell.strip()
    if "[" in cell and cell.endswith("]"):
        name, unit = cell[:-1].split("[", 1)
        return name.strip().lower(), unit.strip()
    return cell.lower(), None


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
    w = max(5, int(round(window_s / dt)) | 1)
    if w > n:
        w = n if n % 2 == 1 else n - 1
    if w < 3:
        return np.gradient(rate, dt)
    return np.asarray(savgol_filter(rate, w, min(2, w - 1), deriv=1, delta=dt, mode="interp"), dtype=np.float64)


def _uniform(time: FloatArray, data: FloatArray, warnings: list[str]) -> tuple[FloatArray, FloatArray]:
    """Resample non-uniform samples onto a uniform grid at the median interval (linear)."""
    dt = np.diff(time)
    med = float(np.median(dt))
    if np.max(np.abs(dt - med)) <= JITTER_TOL * med:
        return time, data
    n = int(math.floor((time[-1] - time[0]) / med + 1e-9)) + 1
    t = time[0] + np.arange(n) * med
    out = np.column_stack([np.interp(t, time, data[:, j]) for j in range(data.shape[1])])
    warnings.append(
        f"sampling was non-uniform (intervals {dt.min():.6g}..{dt.max():.6g} s); resampled by linear "
        f"interpolation to a uniform {1.0 / med:.6g} Hz ({n} samples)"
    )
    return t, out


def from_table(
    header: list[str],
    rows: FloatArray,
    *,
    name: str = "trajectory",
    line_numbers: npt.NDArray[np.int64] | None = None,
    warnings: Iterable[str] = (),
    rate_window_s: float = 0.05,
) -> Trajectory:
    """Build a :class:`Trajectory` from a canonical header and a numeric table.

    ``rows`` is (N, len(header)); ``line_numbers`` gives each row's line in the source file
    for error messages (default: row index + 2).  Applies the section-3 rules: duplicate rows,
    time order, duration, channel presence, unit inference, resampling.  Rate channels are
    differentiated with :func:`differentiate_rate` over ``rate_window_s`` seconds.
    """
    warn = list(warnings)
    if line_numbers is None:
        line_numbers = np.arange(rows.shape[0], dtype=np.int64) + 2
    names_units = [_split_header(h) for h in header]
    names = [n for n, _ in names_units]
    if "time" not in names:
        raise TrajectoryError("there is no time column", row=1, fix="name the first column 'time [s]'")
    for i, nm in enumerate(names):
        if nm and names.index(nm) != i:
            raise TrajectoryError("the column appears twice", row=1, column=header[i], fix="keep one of them")

    # exact duplicate rows, then time order
    if rows.shape[0] >= 2:
        same = np.all(rows[1:] == rows[:-1], axis=1)
        if np.any(same):
            keep = np.concatenate([[True], ~same])
            warn.append(f"dropped {int(np.sum(same))} exact duplicate row(s) (first at row {int(line_numbers[1:][same][0])})")
            rows = rows[keep]
            line_numbers = line_numbers[keep]
    ti = names.index("time")
    t_unit = names_units[ti][1] or "s"
    try:
        t = rows[:, ti] * unit_factor(t_unit, "time")
    except ValueError as e:
        raise TrajectoryError(str(e), row=1, column=header[ti], fix="write the time column as 'time [s]'") from None
    if t.size < 2:
        raise TrajectoryError("fewer than 2 data rows", fix="give at least 2 s of samples")
    bad = np.nonzero(np.diff(t) <= 0)[0]
    if bad.size:
        k = int(bad[0]) + 1
        raise TrajectoryError(
            f"time {t[k]:.6g} s does not increase (previous row has {t[k - 1]:.6g} s)",
            row=int(line_numbers[k]),
            column=header[ti],
            fix="sort the rows by time and remove rows that repeat a time with different values",
        )
    dur = float(t[-1] - t[0])
    if dur < MIN_DURATION_S:
        raise TrajectoryError(f"the trajectory lasts {dur:.3g} s, shorter than {MIN_DURATION_S:g} s",
                              fix="give at least 2 s of samples")
    if dur > MAX_DURATION_S:
        raise TrajectoryError(f"the trajectory lasts {dur:.6g} s, longer than 4 h",
                              fix="split it into pieces of at most 4 h")

    # channels
    found: dict[str, tuple[int, str, str | None]] = {}
    for i, (nm, unit) in enumerate(names_units):
        if i == ti:
            continue
        if nm not in _CHANNEL_NAMES:
            warn.append(f"column {header[i]!r} is not a channel and was ignored")
            continue
        axis, kind = _CHANNEL_NAMES[nm]
        if axis in found:
            raise TrajectoryError(f"channel {axis} is given twice", row=1, column=header[i],
                                  fix=f"keep one column for {axis}")
        found[axis] = (i, kind, unit)
    for axis in AXES:
        if axis not in found:
            alt = " (or heave_plus_g)" if axis == "heave" else f" (or {axis}_rate)" if axis in ROTATIONAL else ""
            raise TrajectoryError(f"missing channel {axis}", row=1, column=axis,
                                  fix=f"add a column '{axis} [unit]'{alt}")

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
                row=1, column=header[found["heave"][0]], fix="write the unit in brackets, e.g. 'surge [ft/s^2]'")

    t, data = _uniform(t, rows, warn)
    accel = np.empty((t.size, 6))
    for j, axis in enumerate(AXES):
        i, kind, unit = found[axis]
        col = data[:, i]
        if kind in ("accel", "accel+g"):
            if unit is None:
                unit = inferred
                warn.append(f"column {header[i]!r} has no unit; inferred {inferred} from the 1-g level of heave")
            assert unit is not None
            try:
                f = unit_factor(unit, "accel")
            except ValueError as e:
                raise TrajectoryError(str(e), row=1, column=header[i], fix="use m/s^2, ft/s^2 or g") from None
            accel[:, j] = col * f - (G0 if kind == "accel+g" else 0.0)
        else:
            default = "deg/s^2" if kind == "angacc" else "deg/s"
            if unit is None:
                unit = default
                warn.append(f"column {header[i]!r} has no unit; assumed {default}")
            try:
                f = unit_factor(unit, kind)
            except ValueError as e:
                accepted = "rad/s^2 or deg/s^2" if kind == "angacc" else "rad/s or deg/s"
                raise TrajectoryError(str(e), row=1, column=header[i], fix=f"use {accepted}") from None
            if kind == "rate":
                accel[:, j] = differentiate_rate(t, col * f, rate_window_s)
                warn.append(f"{axis} given as a rate; differentiated (Savitzky-Golay, {rate_window_s:g} s window)")
            else:
                accel[:, j] = col * f
    return Trajectory(t - 0.0, accel, name, tuple(warn))


def parse_trajectory(data: bytes | str, *, name: str = "trajectory") -> Trajectory:
    """Parse canonical CSV content (bytes or text) into a :class:`Trajectory`.

    Raises :class:`TrajectoryError` for every malformed input of product section 3.
    """
    if isinstance(data, str):
        raw_len = len(data.encode("utf-8", errors="surrogatepass"))
        text = data
    else:
        raw_len = len(data)
        if raw_len > MAX_BYTES:
            raise TrajectoryError(f"the file is {raw_len / 2**20:.1f} MB, larger than 50 MB",
                                  fix="decimate it or split it")
        try:
            text = data.decode("utf-8-sig")
        except UnicodeDecodeError as e:
            line = data[: e.start].count(b"\n") + 1
            raise TrajectoryError("the file is not UTF-8 text", row=line,
                                  fix="save it as UTF-8 CSV (comma-separated)") from None
    if raw_len > MAX_BYTES:
        raise TrajectoryError(f"the file is {raw_len / 2**20:.1f} MB, larger than 50 MB", fix="decimate it or split it")
    if "\x00" in text:
        raise TrajectoryError("the file contains NUL bytes; it is not CSV text", fix="save it as UTF-8 CSV")
    header, rows, lines = _read_csv_table(text)
    return from_table(header, rows, name=name, line_numbers=lines)


def _read_csv_table(text: str) -> tuple[list[str], FloatArray, npt.NDArray[np.int64]]:
    """Header and numeric rows of a CSV text; blank lines and ``#`` comment lines are skipped."""
    reader = csv.reader(io.StringIO(text))
    header: list[str] | None = None
    values: list[list[float]] = []
    lines: list[int] = []
    try:
        for row in reader:
            line = reader.line_num
            if not row or all(not c.strip() for c in row) or row[0].lstrip().startswith("#"):
                continue
            if header is None:
                header = [c.strip() for c in row]
                if any(not h for h in header):
                    raise TrajectoryError("a header cell is empty", row=line, fix="name every column")
                if all(_is_number(h) for h in header):
                    raise TrajectoryError("the first line has no column names", row=line,
                                          fix="add a header such as 'time [s],surge [ft/s^2],...'")
                continue
            if len(row) != len(header):
                raise TrajectoryError(f"has {len(row)} cells but the header has {len(header)}", row=line,
                                      fix="give every row one value per column")
            values.append([parse_cell(cell, line, header[c]) for c, cell in enumerate(row)])
            lines.append(line)
            check_row_count(len(values), line)
    except csv.Error as e:
        raise TrajectoryError(f"not valid CSV ({e})", row=reader.line_num, fix="save it as comma-separated text") from None
    check_table_present(header is not None, bool(values))
    assert header is not None
    return header, np.asarray(values, dtype=np.float64), np.asarray(lines, dtype=np.int64)


def parse_cell(cell: str, line: int, column: str) -> float:
    """One numeric cell; a TrajectoryError naming row and column if it is not a finite number."""
    try:
        v = float(cell)
    except ValueError:
        raise TrajectoryError(f"{cell.strip()[:40]!r} is not a number", row=line, column=column,
                              fix="write a plain decimal number such as -8.1") from None
    if not math.isfinite(v):
        raise TrajectoryError(f"{cell.strip()!r} is not finite", row=line, column=column,
                              fix="replace NaN/inf with a measured value or remove the row")
    return v


def check_row_count(n: int, line: int) -> None:
    if n > MAX_ROWS:
        raise TrajectoryError("more than 2 million data rows", row=line, fix="decimate the file")


def check_table_present(has_header: bool, has_rows: bool) -> None:
    if not has_header:
        raise TrajectoryError("the file is empty", fix="upload a CSV with a header row and data rows")
    if not has_rows:
        raise TrajectoryError("there are no data rows", row=2, fix="add data rows below the header")


def _is_number(s: str) -> bool:
    try:
        float(s)
    except ValueError:
        return False
    return True


def read_trajectory(
    path: str | os.PathLike[str],
    mapping: str | Mapping[str, object] | None = None,
    *,
    name: str | None = None,
) -> Trajectory:
    """Read a trajectory file.

    Parameters
    ----------
    path : canonical CSV, or a foreign log when ``mapping`` is given.
    mapping : None for canonical CSV; a preset name (``"jsbsim"``, ``"flightgear"``), a path to a
        mapping JSON, or a mapping dict (see :mod:`motioncore.importers`).
    """
    p = Path(path)
    try:
        size = p.stat().st_size
    except OSError as e:
        raise TrajectoryError(f"cannot read {str(path)!r}: {e.strerror}", fix="check the path") from None
    if size > MAX_BYTES:
        raise TrajectoryError(f"the file is {size / 2**20:.1f} MB, larger than 50 MB", fix="decimate it or split it")
    data = p.read_bytes()
    nm = name or p.stem
    if mapping is not None:
        from .importers import import_log

        return import_log(data, mapping, name=nm)
    return parse_trajectory(data, name=nm)


def trajectory_to_csv(traj: Trajectory, *, units: str = "paper") -> str:
    """Canonical CSV text; ``units="paper"`` writes ft/s^2 and deg/s^2, ``"si"`` m/s^2 and rad/s^2."""
    if units == "paper":
        tf, tu, rf, ru = 1 / 0.3048, "ft/s^2", 180 / math.pi, "deg/s^2"
    elif units == "si":
        tf, tu, rf, ru = 1.0, "m/s^2", 1.0, "rad/s^2"
    else:
        raise ValueError(f"units must be 'paper' or 'si', got {units!r}")
    head = ["time [s]"] + [f"{a} [{tu}]" for a in TRANSLATIONAL] + [f"{a} [{ru}]" for a in ROTATIONAL]
    out = io.StringIO()
    out.write(",".join(head) + "\n")
    scaled = np.column_stack([traj.time, traj.accel[:, :3] * tf, traj.accel[:, 3:] * rf])
    np.savetxt(out, scaled, delimiter=",", fmt="%.10g")
    return out.getvalue()


def write_trajectory(traj: Trajectory, path: str | os.PathLike[str], *, units: str = "paper") -> None:
    """Write ``traj`` as canonical CSV (see :func:`trajectory_to_csv`)."""
    Path(path).write_text(trajectory_to_csv(traj, units=units), encoding="utf-8")
