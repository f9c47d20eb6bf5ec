"""Trajectories: desired pilot-station accelerations on a uniform time grid, and the canonical CSV.

Canonical CSV (product spec section 3)::

    time [s],surge [ft/s^2],sway [ft/s^2],heave [ft/s^2],roll [deg/s^2],pitch [deg/s^2],yaw [deg/s^2]

Inside the core every trajectory is SI: ``accel[:, 0:3]`` is specific force at the pilot station
in m/s^2 (body axes x forward, y right, z down; heave reads -g level at rest) and
``accel[:, 3:6]`` is body angular acceleration in rad/s^2.

All malformed input raises :class:`TrajectoryError`, whose message names the row (1-based line
number in the file, the header being line 1), the column and how to fix it; every problem found
before the reader has to stop is in the one message.

This module is the readers' front door: :func:`parse_trajectory` (content or a binary file
object) and :func:`read_trajectory` (a path, streamed), both with an optional ``mapping`` for
foreign logs (:mod:`motioncore.importers`).  The CSV itself is read by :mod:`motioncore.csvio`;
the :class:`Trajectory` type and the section-3 table rules live in :mod:`motioncore.table` and
are re-exported here.

Limits are keyword arguments, off by default in the library: ``max_bytes`` and ``max_rows``
(the server passes :data:`MAX_BYTES` and :data:`MAX_ROWS`, the product's upload limits), and the
physical bounds ``max_accel_g`` (default 100 g) and ``max_angular_accel_deg_s2`` (default
10,000 deg/s^2), which are on by default.
"""

from __future__ import annotations

import io
import math
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Literal

import numpy as np

from .csvio import (
    UPLOAD_MAX_BYTES,
    UPLOAD_MAX_ROWS,
    Header,
    Layout,
    Source,
    TrajectoryError,
    delimiter_name,
    read_table,
)
from .importers import LogMapping, import_log, mapping_hint, recognise_log
from .table import (
    JITTER_TOL,
    MAX_ACCEL_G,
    MAX_ANGULAR_ACCEL_DEG_S2,
    MAX_DURATION_S,
    MIN_DURATION_S,
    Trajectory,
    differentiate_rate,
    from_table,
    header_problems,
)
from .units import ROTATIONAL, TRANSLATIONAL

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
    "MAX_ACCEL_G",
    "MAX_ANGULAR_ACCEL_DEG_S2",
    "JITTER_TOL",
]

MAX_BYTES = UPLOAD_MAX_BYTES
"""The product's upload limit, 50 MB: the server passes it as ``max_bytes``; the library has none."""
MAX_ROWS = UPLOAD_MAX_ROWS
"""The product's row limit for uploads, 2 million: the server passes it as ``max_rows``."""

MappingSpec = str | os.PathLike[str] | Mapping[str, object] | LogMapping


def _hint(header: Header) -> str | None:
    preset = recognise_log(header.cells)
    return mapping_hint(preset) if preset is not None else None


def _preset_first(err: TrajectoryError, header: Header | None) -> TrajectoryError:
    """``err`` led by "not a canonical trajectory: read it with the preset" when the header is that
    of a known log (:func:`recognise_log`): that is the fix, and the cell problems that follow are
    only what reading a log as a trajectory gives."""
    hint = _hint(header) if header is not None else None
    if header is None or hint is None:
        return err
    lead = TrajectoryError("the file is not a canonical trajectory CSV", row=header.line, column=None, fix=hint)
    rest = [p if p.fix != hint else TrajectoryError(p.problem, row=p.row, column=p.column, fix="the preset reads them")
            for p in err.problems]
    return TrajectoryError.combine([lead, *rest])


def parse_trajectory(
    data: Source,
    *,
    name: str = "trajectory",
    mapping: MappingSpec | None = None,
    max_bytes: int | None = None,
    max_rows: int | None = None,
    max_accel_g: float | None = MAX_ACCEL_G,
    max_angular_accel_deg_s2: float | None = MAX_ANGULAR_ACCEL_DEG_S2,
    reader: Literal["fast", "reference"] = "fast",
) -> Trajectory:
    """Parse canonical CSV content into a :class:`Trajectory`.

    Parameters
    ----------
    data : bytes, text, or a binary file object (read in blocks, e.g. an upload's spooled file).
    name : the trajectory's name.
    mapping : None for canonical CSV; otherwise the content is a foreign log read through this
        mapping (see :func:`motioncore.importers.import_log`).
    max_bytes : refuse content larger than this (None: no limit; the server passes :data:`MAX_BYTES`).
    max_rows : refuse more data rows than this (None: no limit; the server passes :data:`MAX_ROWS`).
    max_accel_g, max_angular_accel_deg_s2 : physical bounds on |specific force| (g) and
        |angular acceleration| (deg/s^2); a cell beyond one is refused with its row and column.
        None switches a bound off.
    reader : ``"fast"`` (vectorised) or ``"reference"`` (row by row), see :mod:`motioncore.csvio`.

    Raises :class:`TrajectoryError` for every malformed input of product section 3.
    """
    if mapping is not None:
        return import_log(data, mapping, name=name, max_bytes=max_bytes, max_rows=max_rows, max_accel_g=max_accel_g,
                          max_angular_accel_deg_s2=max_angular_accel_deg_s2, reader=reader)
    seen: list[Header] = []

    def layout(h: Header) -> Layout:
        seen.append(h)
        return Layout(tuple(range(len(h.cells))), exact_width=True, empty_ok=False)

    combined: TrajectoryError | None = None
    try:
        table = read_table(data, layout, max_bytes=max_bytes, max_rows=max_rows, reader=reader)
    except TrajectoryError as e:
        probs = header_problems(seen[0].cells, header_row=seen[0].line, missing_fix=_hint(seen[0])) if seen else []
        if not probs:
            raise
        combined = TrajectoryError.combine([*probs, e])  # what is wrong with the header too, in one message
    if combined is not None:  # raised outside the handler: no __context__ keeping the reader's frames
        raise _preset_first(combined, seen[0] if seen else None)
    head = table.header
    warn = [] if head.delimiter == "," else [f"columns are separated by {delimiter_name(head.delimiter)}, not commas"]
    failed: TrajectoryError | None = None
    try:
        return from_table(list(head.cells), table.values, name=name, line_numbers=table.lines, warnings=warn,
                          header_row=head.line, max_accel_g=max_accel_g,
                          max_angular_accel_deg_s2=max_angular_accel_deg_s2, missing_fix=_hint(head), consume=True)
    except TrajectoryError as e:
        failed = e
    raise _preset_first(failed, head)


def read_trajectory(
    path: str | os.PathLike[str],
    mapping: MappingSpec | None = None,
    *,
    name: str | None = None,
    max_bytes: int | None = None,
    max_rows: int | None = None,
    max_accel_g: float | None = MAX_ACCEL_G,
    max_angular_accel_deg_s2: float | None = MAX_ANGULAR_ACCEL_DEG_S2,
    reader: Literal["fast", "reference"] = "fast",
) -> Trajectory:
    """Read a trajectory file, streamed in blocks (no size limit unless ``max_bytes`` is given).

    Parameters
    ----------
    path : canonical CSV, or a foreign log when ``mapping`` is given.
    mapping : None for canonical CSV; a preset name (``"jsbsim"``, ``"flightgear"``), a path to a
        mapping JSON, or a mapping dict (see :mod:`motioncore.importers`).
    name : the trajectory's name (default: the file's stem).
    max_bytes, max_rows, max_accel_g, max_angular_accel_deg_s2, reader : as for :func:`parse_trajectory`.
    """
    p = Path(path)
    try:
        f = open(p, "rb")
    except OSError as e:
        raise TrajectoryError(f"cannot read {str(path)!r}: {e.strerror}", fix="check the path") from None
    with f:
        return parse_trajectory(f, name=name or p.stem, mapping=mapping, max_bytes=max_bytes, max_rows=max_rows,
                                max_accel_g=max_accel_g, max_angular_accel_deg_s2=max_angular_accel_deg_s2,
                                reader=reader)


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
