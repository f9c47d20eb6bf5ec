"""Foreign flight logs -> :class:`~motioncore.trajectory.Trajectory`, through a column mapping.

A *mapping* tells which log column feeds which channel, in which unit, and whether a
rotational column is an angular acceleration or a rate to be differentiated::

    {
      "time":  {"column": "Time", "unit": "s"},
      "surge": {"column": "Acceleration_X", "unit": "ft/s^2"},
      "sway":  {"column": "Acceleration_Y", "unit": "ft/s^2"},
      "heave": {"column": "Acceleration_Z", "unit": "ft/s^2", "kind": "accel"},
      "roll":  {"column": "Roll_rate",  "unit": "deg/s", "kind": "rate"},
      "pitch": {"column": "Pitch_rate", "unit": "deg/s", "kind": "rate"},
      "yaw":   {"column": "Yaw_rate",   "unit": "deg/s", "kind": "rate"},
      "rate_smoothing_s": 0.05
    }

Per channel: ``column`` (required), ``unit`` (optional: translational units are then inferred
from the 1-g level of heave, rotational ones default to deg/s^2 or deg/s, always with a
warning), ``kind`` (``"accel"``, the default; ``"rate"`` for roll/pitch/yaw; ``"accel+g"`` for
a heave column that reads 0 at rest) and ``scale`` (a multiplier applied before the unit, e.g.
-1 for a log whose z axis points up).  Top level, optional: ``rate_smoothing_s`` (the
Savitzky-Golay window for rates, s, default 0.05), ``resample_hz`` (resample the result to
this rate) and ``description``.

Column names match exactly, or else ignoring case, surrounding blanks, a bracketed unit in the
log's header and JSBSim's ``/fdm/jsbsim/`` property prefix.

The log is read by the shared CSV layer (:mod:`motioncore.csvio`: UTF-8, comma, tab or semicolon
separated, ASCII decimal numbers, vectorised) and finished by the section-3 table rules
(:func:`motioncore.table.from_table`, with the physical bounds).  A header that is a known
preset's while another mapping (or none) was given gets a hint naming the preset
(:func:`recognise_log`, :func:`mapping_hint`).

Rules applied to the log (product spec section 3), each reported as a warning:

- Only mapped columns are read; unmapped columns (text, empty, anything) are ignored.  A mapped
  column that is entirely empty is an error naming it; so is an empty cell in a mapped column.
- Consecutive rows equal in every mapped column are dropped as exact duplicates.  A row that
  repeats the previous row's time with different values (loggers do this at start-up) is
  dropped too, keeping the first row of that time.  Time going backwards is an error.
- Non-uniform sampling is resampled by linear interpolation onto the median interval.
- Rates are differentiated with :func:`motioncore.trajectory.differentiate_rate` (quadratic
  Savitzky-Golay over ``rate_smoothing_s``) after resampling.

Presets (:data:`PRESETS`):

``jsbsim``
    A CSV written by JSBSim's own ``<output type="CSV">`` directive with the properties
    ``accelerations/a-pilot-{x,y,z}-ft_sec2`` and ``accelerations/{p,q,r}dot-rad_sec2``.
    JSBSim writes the header as ``Time,/fdm/jsbsim/accelerations/a-pilot-x-ft_sec2,...``.
    Checked with JSBSim 1.3.3: at rest on the ground a-pilot reads (0, 0, -32.17) ft/s^2, i.e.
    it is already specific force at the eye point in body axes (x fwd, y right, z down), the
    same convention as the core, so no gravity correction is applied.  pdot/qdot/rdot are body
    angular accelerations in rad/s^2.
``flightgear``
    FlightGear-style logs ``Time, Acceleration_X, Acceleration_Y, Acceleration_Z, Roll_rate,
    Pitch_rate, Yaw_rate``.  Assumed: time in s; accelerations are pilot-station specific force
    in body axes x fwd, y right, z down (as FlightGear's ``/accelerations/pilot/*-accel-fps_sec``,
    so Acceleration_Z reads about -1 g at rest) with the unit (ft/s^2 or g) inferred from the
    1-g level of heave; rates are body rates p, q, r in deg/s, differentiated.  A log whose heave
    reads +1 g at rest gets a warning suggesting ``"scale": -1``.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np
import numpy.typing as npt

from .csvio import (
    Header,
    Layout,
    Source,
    TrajectoryError,
    delimiter_name,
    drop_consecutive_duplicates,
    read_table,
)
from .table import (
    MAX_ACCEL_G,
    MAX_ANGULAR_ACCEL_DEG_S2,
    Trajectory,
    duration_problems,
    from_table,
    header_problems,
)
from .units import AXES, G0, ROTATIONAL, normalise_unit, unit_factor

__all__ = ["PRESETS", "ChannelMap", "LogMapping", "load_mapping", "import_log", "recognise_log", "mapping_hint"]

FloatArray = npt.NDArray[np.float64]

_CHANNELS = ("time", *AXES)
_TOP_KEYS = {"rate_smoothing_s", "resample_hz", "description", "comment", "name"}
_ENTRY_KEYS = {"column", "unit", "kind", "scale"}
_JSBSIM_PREFIX = "/fdm/jsbsim/"

PRESETS: dict[str, dict[str, object]] = {
    "jsbsim": {
        "description": "JSBSim <output type=\"CSV\"> log: a-pilot specific force (ft/s^2) and pdot/qdot/rdot (rad/s^2)",
        "time": {"column": "Time", "unit": "s"},
        "surge": {"column": "accelerations/a-pilot-x-ft_sec2", "unit": "ft/s^2", "kind": "accel"},
        "sway": {"column": "accelerations/a-pilot-y-ft_sec2", "unit": "ft/s^2", "kind": "accel"},
        "heave": {"column": "accelerations/a-pilot-z-ft_sec2", "unit": "ft/s^2", "kind": "accel"},
        "roll": {"column": "accelerations/pdot-rad_sec2", "unit": "rad/s^2", "kind": "accel"},
        "pitch": {"column": "accelerations/qdot-rad_sec2", "unit": "rad/s^2", "kind": "accel"},
        "yaw": {"column": "accelerations/rdot-rad_sec2", "unit": "rad/s^2", "kind": "accel"},
    },
    "flightgear": {
        "description": "FlightGear-style log: body specific force (unit inferred, z down) and body rates in deg/s",
        "time": {"column": "Time", "unit": "s"},
        "surge": {"column": "Acceleration_X", "kind": "accel"},
        "sway": {"column": "Acceleration_Y", "kind": "accel"},
        "heave": {"column": "Acceleration_Z", "kind": "accel"},
        "roll": {"column": "Roll_rate", "unit": "deg/s", "kind": "rate"},
        "pitch": {"column": "Pitch_rate", "unit": "deg/s", "kind": "rate"},
        "yaw": {"column": "Yaw_rate", "unit": "deg/s", "kind": "rate"},
        "rate_smoothing_s": 0.05,
    },
}
"""Shipped mappings by name; see the module docstring for each preset's assumptions."""


@dataclass(frozen=True)
class ChannelMap:
    """Where one channel comes from: log ``column``, ``unit`` (None = infer), ``kind``, ``scale``."""

    column: str
    unit: str | None
    kind: str
    scale: float = 1.0


@dataclass(frozen=True)
class LogMapping:
    """A validated mapping: ``channels`` holds ``time`` and the six axes."""

    channels: dict[str, ChannelMap]
    rate_smoothing_s: float = 0.05
    resample_hz: float | None = None
    description: str = ""
    extra: dict[str, object] = field(default_factory=dict)

    def to_dict(self) -> dict[str, object]:
        """The mapping as JSON-ready dict (the form :func:`load_mapping` accepts)."""
        out: dict[str, object] = {}
        if self.description:
            out["description"] = self.description
        for ch, m in self.channels.items():
            entry: dict[str, object] = {"column": m.column}
            if m.unit is not None:
                entry["unit"] = m.unit
            if ch != "time":
                entry["kind"] = m.kind
            if m.scale != 1.0:
                entry["scale"] = m.scale
            out[ch] = entry
        out["rate_smoothing_s"] = self.rate_smoothing_s
        if self.resample_hz is not None:
            out["resample_hz"] = self.resample_hz
        return out


# --------------------------------------------------------------------------------------------
# mapping


def _mapping_error(problem: str, key: str | None, fix: str) -> TrajectoryError:
    return TrajectoryError(f"mapping: {problem}", column=key, fix=fix)


def _number(value: object, key: str, *, positive: bool) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise _mapping_error(f"{key} must be a number, got {value!r}", key, f"write {key} as a number")
    v = float(value)
    if not math.isfinite(v) or (positive and v <= 0) or v == 0:
        want = "a positive finite number" if positive else "a finite non-zero number"
        raise _mapping_error(f"{key} must be {want}, got {value!r}", key, f"give {key} as {want}")
    return v


def _entry(channel: str, raw: object) -> ChannelMap:
    example = '{"column": "<log column>", "unit": "..."}'
    if isinstance(raw, str):  # shorthand: just the column name
        raw = {"column": raw}
    if not isinstance(raw, Mapping):
        raise _mapping_error(f"the entry for {channel} must be an object, got {type(raw).__name__}", channel,
                             f"write \"{channel}\": {example}")
    unknown = sorted(str(k) for k in raw if k not in _ENTRY_KEYS)
    if unknown:
        raise _mapping_error(f"unknown key(s) {', '.join(unknown)} in the entry for {channel}", channel,
                             f"use only {', '.join(sorted(_ENTRY_KEYS))}")
    column = raw.get("column")
    if not isinstance(column, str) or not column.strip():
        raise _mapping_error(f"the entry for {channel} has no column name", channel,
                             f"add \"column\": \"<log column>\" to \"{channel}\"")
    unit = raw.get("unit")
    if unit is not None and (not isinstance(unit, str) or not unit.strip()):
        raise _mapping_error(f"the unit for {channel} must be a string, got {unit!r}", channel,
                             "write the unit as a string such as \"ft/s^2\", or leave it out to infer it")
    kinds: tuple[str, ...]
    if channel == "time":
        kinds, default = ("time",), "time"
    elif channel in ROTATIONAL:
        kinds, default = ("accel", "angacc", "rate"), "accel"
    elif channel == "heave":
        kinds, default = ("accel", "accel+g"), "accel"
    else:
        kinds, default = ("accel",), "accel"
    kind_raw = raw.get("kind", default)
    kind = kind_raw.strip().lower() if isinstance(kind_raw, str) else kind_raw
    if kind not in kinds:
        raise _mapping_error(f"kind {kind_raw!r} is not allowed for {channel}", channel,
                             f"use one of {', '.join(repr(k) for k in kinds)}")
    assert isinstance(kind, str)
    kind = "accel" if kind == "angacc" else kind
    scale = _number(raw["scale"], f"{channel}.scale", positive=False) if "scale" in raw else 1.0
    if unit is not None:
        quantity = {"time": "time", "rate": "rate"}.get(kind, "angacc" if channel in ROTATIONAL else "accel")
        try:
            unit_factor(unit, quantity)
        except ValueError as e:
            raise _mapping_error(f"{channel}: {e}", channel, "correct the unit in the mapping") from None
    return ChannelMap(column.strip(), None if unit is None else unit.strip(), kind, scale)


def _validate(raw: Mapping[str, object]) -> LogMapping:
    unknown = sorted(str(k) for k in raw if k not in _CHANNELS and k not in _TOP_KEYS)
    if unknown:
        raise _mapping_error(f"unknown key(s) {', '.join(unknown)}", unknown[0],
                             f"use the channels {', '.join(_CHANNELS)} and optionally "
                             f"{', '.join(sorted(_TOP_KEYS))}")
    channels: dict[str, ChannelMap] = {}
    for ch in _CHANNELS:
        if ch not in raw:
            raise _mapping_error(f"there is no entry for channel {ch}", ch,
                                 f"add \"{ch}\": {{\"column\": \"<log column>\", \"unit\": \"...\"}}")
        channels[ch] = _entry(ch, raw[ch])
    window = _number(raw["rate_smoothing_s"], "rate_smoothing_s", positive=True) if "rate_smoothing_s" in raw else 0.05
    resample = _number(raw["resample_hz"], "resample_hz", positive=True) if raw.get("resample_hz") is not None else None
    desc = raw.get("description", "")
    return LogMapping(channels, window, resample, desc if isinstance(desc, str) else str(desc))


def load_mapping(spec: str | os.PathLike[str] | Mapping[str, object] | LogMapping) -> LogMapping:
    """A validated :class:`LogMapping` from a preset name, a JSON file path, JSON text or a dict.

    Raises :class:`TrajectoryError` (column = the offending mapping key) when it is invalid.
    """
    if isinstance(spec, LogMapping):
        return spec
    if isinstance(spec, Mapping):
        return _validate(spec)
    if isinstance(spec, os.PathLike):
        spec = os.fspath(spec)
    if not isinstance(spec, str):
        raise _mapping_error(f"expected a preset name, a path or a dict, got {type(spec).__name__}", None,
                             f"use one of {', '.join(PRESETS)}, a mapping JSON file or a dict")
    key = spec.strip()
    if key.lower() in PRESETS:
        return _validate(PRESETS[key.lower()])
    if key.startswith("{"):
        text, origin = key, "the mapping text"
    else:
        p = Path(key)
        if not p.is_file():
            raise _mapping_error(f"{key[:80]!r} is neither a preset nor a mapping file", None,
                                 f"use one of {', '.join(PRESETS)} or the path of a mapping JSON file")
        try:
            text = p.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as e:
            raise _mapping_error(f"cannot read {key!r}: {e}", None, "give a readable UTF-8 JSON file") from None
        origin = key
    try:
        obj = json.loads(text)
    except json.JSONDecodeError as e:
        raise TrajectoryError(f"mapping: {origin} is not valid JSON ({e.msg})", row=e.lineno,
                              fix="fix the JSON syntax (quotes, commas, braces)") from None
    if not isinstance(obj, dict):
        raise _mapping_error(f"{origin} must hold a JSON object", None,
                             "write {\"time\": {...}, \"surge\": {...}, ...}")
    return _validate(obj)


# --------------------------------------------------------------------------------------------
# log reading


def _match_key(name: str) -> str:
    k = name.strip().lower()
    if k.startswith(_JSBSIM_PREFIX):
        k = k[len(_JSBSIM_PREFIX):]
    if "[" in k and k.endswith("]"):
        k = k[: k.index("[")].strip()
    return k


def _header_unit(cell: str) -> str | None:
    cell = cell.strip()
    if "[" in cell and cell.endswith("]"):
        return cell[cell.index("[") + 1 : -1].strip() or None
    return None


def _find_column(header: Sequence[str], channel: str, column: str, row: int = 1) -> int:
    if column in header:
        return list(header).index(column)
    want = _match_key(column)
    hits = [i for i, h in enumerate(header) if _match_key(h) == want]
    if len(hits) == 1:
        return hits[0]
    if len(hits) > 1:
        raise TrajectoryError(f"several columns match {column!r} (mapped to {channel})", row=row, column=column,
                              fix="rename the columns so the mapped one is unique")
    shown = ", ".join(header[:12]) + (", ..." if len(header) > 12 else "")
    raise TrajectoryError(f"the column mapped to {channel} is not in the log (its header has: {shown})",
                          row=row, column=column, fix="correct the column name in the mapping or choose another preset")


_PRESET_LABELS = {"jsbsim": "JSBSim", "flightgear": "FlightGear-style"}


def recognise_log(header: Sequence[str]) -> str | None:
    """The preset whose log this header is (its time column and at least 4 of its 6 channel
    columns are there, matched as mappings match), or None."""
    keys = {_match_key(h) for h in header}
    for name, raw in PRESETS.items():
        m = _validate(raw)
        hits = sum(_match_key(m.channels[ch].column) in keys for ch in AXES)
        if hits >= 4 and _match_key(m.channels["time"].column) in keys:
            return name
    return None


def mapping_hint(preset: str) -> str:
    """The fix for a file that is a known log read without (or with the wrong) mapping."""
    label = _PRESET_LABELS.get(preset, preset)
    return (f"the header is that of a {label} log: read it with the mapping preset '{preset}' "
            f"(--mapping {preset} on the command line, mapping={preset} on upload)")


def _wrong_format_hint(header: Sequence[str], m: LogMapping) -> str | None:
    preset = recognise_log(header)
    if preset is not None and _validate(PRESETS[preset]).channels != m.channels:
        return mapping_hint(preset)
    if not header_problems(header):
        return "the file is a canonical trajectory CSV: read it without a mapping"
    return None


def _dedupe(table: FloatArray, lines: npt.NDArray[np.int64], time_col: str,
            warn: list[str]) -> tuple[FloatArray, npt.NDArray[np.int64]]:
    """Drop consecutive exact duplicates and same-time rows (keeping the first); reject time going back."""
    table, lines, n_dup, first = drop_consecutive_duplicates(table, lines)
    if n_dup:
        warn.append(f"dropped {n_dup} exact duplicate row(s) (first at row {first})")
    if table.shape[0] < 2:
        return table, lines
    t = table[:, 0]
    back = np.nonzero(np.diff(t) < 0)[0]
    if back.size:
        k = int(back[0]) + 1
        raise TrajectoryError(f"time {t[k]:.6g} goes back (previous row has {t[k - 1]:.6g})", row=int(lines[k]),
                              column=time_col, fix="sort the rows by time")
    rep = np.concatenate([[False], np.diff(t) == 0])
    if rep.any():
        warn.append(f"dropped {int(rep.sum())} row(s) that repeat the previous time with different values, "
                    f"keeping the first row of each time (first at row {int(lines[rep][0])})")
        table, lines = table[~rep], lines[~rep]
    return table, lines


def import_log(data: Source, mapping: str | os.PathLike[str] | Mapping[str, object] | LogMapping,
               *, name: str = "trajectory", max_bytes: int | None = None, max_rows: int | None = None,
               max_accel_g: float | None = MAX_ACCEL_G,
               max_angular_accel_deg_s2: float | None = MAX_ANGULAR_ACCEL_DEG_S2,
               reader: Literal["fast", "reference"] = "fast") -> Trajectory:
    """Read a foreign log through ``mapping`` into a :class:`Trajectory`.

    Parameters
    ----------
    data : the log's content (bytes or text) or a binary file object; comma, tab or semicolon
        separated, one header row.
    mapping : a preset name (see :data:`PRESETS`), a mapping JSON path or text, a dict or a
        :class:`LogMapping`.
    name : the trajectory's name.
    max_bytes, max_rows : limits (None: none; the server passes its upload limits).
    max_accel_g, max_angular_accel_deg_s2 : physical bounds (see :func:`motioncore.table.from_table`).
    reader : ``"fast"`` or ``"reference"`` (see :mod:`motioncore.csvio`).

    Returns
    -------
    Trajectory in SI on a uniform grid; ``warnings`` lists every dropped row, inference,
    resampling and differentiation.

    Raises
    ------
    TrajectoryError
        For every malformed log or mapping; the message names the row, the column and a fix, and
        holds every problem found before reading had to stop.
    """
    m = load_mapping(mapping)
    idx: dict[str, int] = {}
    header_probs: list[TrajectoryError] = []

    def layout(h: Header) -> Layout:
        for ch in _CHANNELS:
            try:
                idx[ch] = _find_column(h.cells, ch, m.channels[ch].column, h.line)
            except TrajectoryError as e:
                header_probs.append(e)
        if header_probs:
            hint = _wrong_format_hint(h.cells, m)
            if hint:
                p = header_probs[0]
                header_probs[0] = TrajectoryError(p.problem, row=p.row, column=p.column, fix=f"{p.fix}; {hint}")
        return Layout(tuple(idx[ch] for ch in _CHANNELS if ch in idx), exact_width=False, empty_ok=True)

    failed: TrajectoryError | None = None
    try:
        table = read_table(data, layout, max_bytes=max_bytes, max_rows=max_rows, reader=reader)
    except TrajectoryError as e:
        failed = TrajectoryError.combine([*header_probs, e])
    if failed is not None:  # raised outside the handler: no __context__ keeping the reader's frames
        raise failed
    present = [ch for ch in _CHANNELS if ch in idx]
    names = table.names
    values, lines = table.values, table.lines
    problems = list(header_probs)
    holes = np.isnan(values)
    if holes.any():
        empty = np.flatnonzero(holes.all(axis=0))
        for e_col in empty.tolist():
            problems.append(TrajectoryError(f"the column mapped to {present[e_col]} is empty", row=int(lines[0]),
                                            column=names[e_col], fix="map the channel to a column that holds data"))
        if not empty.size:
            h_row, h_col = (int(a[0]) for a in np.nonzero(holes))
            problems.append(TrajectoryError("the cell is empty", row=int(lines[h_row]), column=names[h_col],
                                            fix="fill in the value or remove the row"))
    elif problems and "time" in idx:  # the mapping does not fit: say what else is wrong with the log
        tf = _time_factor(m, names[0])
        t = values[:, 0] * tf if tf is not None else np.empty(0)
        if t.size >= 2 and bool(np.all(np.diff(t) >= 0)):
            problems += duration_problems(float(t[-1] - t[0]))
    del holes
    if problems:
        raise TrajectoryError.combine(problems)
    header = list(table.header.cells)
    source = {ch: header[i] for ch, i in idx.items()}
    warn: list[str] = []
    if table.header.delimiter != ",":
        warn.append(f"columns are separated by {delimiter_name(table.header.delimiter)} (detected from the header)")
    table_v, lines = _dedupe(values, lines, source["time"], warn)

    canon: list[str] = []
    for k, ch in enumerate(_CHANNELS):
        cm = m.channels[ch]
        unit = cm.unit if cm.unit is not None else _header_unit(header[idx[ch]])
        if ch == "time":
            base = "time"
        elif cm.kind == "rate":
            base = f"{ch}_rate"
        elif cm.kind == "accel+g":
            base = "heave_plus_g"
        else:
            base = ch
        canon.append(f"{base} [{normalise_unit(unit)}]" if unit else base)
        if cm.scale != 1.0:
            table_v[:, k] *= cm.scale
            warn.append(f"column {source[ch]!r} multiplied by {cm.scale:g} (mapping scale)")
    rename = dict(zip(canon, (source[ch] for ch in _CHANNELS), strict=True))
    failed = None
    try:
        traj = from_table(canon, table_v, name=name, line_numbers=lines, warnings=warn,
                          rate_window_s=m.rate_smoothing_s, header_row=table.header.line,
                          max_accel_g=max_accel_g, max_angular_accel_deg_s2=max_angular_accel_deg_s2, consume=True)
    except TrajectoryError as e:
        failed = e.with_columns(lambda c: rename.get(c, c))
    if failed is not None:  # as above: the table's arrays are not kept by the error
        del table_v, values, table
        raise failed
    msgs = []
    for w in traj.warnings:
        for c, s in rename.items():
            w = w.replace(f"column {c!r}", f"column {s!r}")
        msgs.append(w)
    if m.channels["heave"].kind == "accel" and float(np.median(traj.accel[:, 2])) > 0.8 * G0:
        msgs.append(f"heave column {source['heave']!r} reads about +1 g at its median; the core expects specific "
                    "force with z down (-1 g at rest): if the log's z axis points up, set \"scale\": -1 on heave")
    out = Trajectory(traj.time, traj.accel, name, tuple(msgs))
    if m.resample_hz is not None and abs(m.resample_hz - out.rate_hz) > 1e-9 * m.resample_hz:
        src = out.rate_hz
        out = out.resampled(m.resample_hz)
        out = Trajectory(out.time, out.accel, name,
                         (*msgs, f"resampled from {src:.6g} Hz to {m.resample_hz:g} Hz by linear interpolation"))
    return out


def _time_factor(m: LogMapping, column: str) -> float | None:
    try:
        return unit_factor(m.channels["time"].unit or _header_unit(column) or "s", "time")
    except ValueError:
        return None
