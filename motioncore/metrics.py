"""The paper's motion-cue error metric E_MC, per-axis RMS error, travel used and feasibility.

E_MC = sum_i w_i * sum_t (A_i - A*_i)^2 / max(sum_t (A*_i)^2, N * floor_i^2)     (paper Eq. 5)

Heave is taken as A + g on both sides (the difference is unchanged; the denominator uses
A*_heave + g so gravity does not dominate).  The denominator's floor is N times the square of
a perception threshold (paper, quoting Rolfe & Staples: otoliths 0.07 ft/s^2, semicircular
canals 0.1 deg/s^2): a channel whose demand stays below threshold (sway, yaw on the Shuttle) is
normalised by the threshold instead of by ~0, so its normalised error cannot blow up.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from .drive import FLAG_POSITION, BatchSums, DriveResult
from .params import Simulator, parse_weights
from .units import AXES, DEG, FT, G0, ROTATIONAL

__all__ = ["Metrics", "evaluate", "denominators", "metrics_from_sums", "emc_of", "constraints_of",
           "DEFAULT_FLOORS", "SCHEMA_VERSION", "neutral_tolerance_of", "sums_of", "CONSTRAINT_NAMES", "metrics_units"]

FloatArray = npt.NDArray[np.float64]

SCHEMA_VERSION = 2
"""Version of the JSON shape of metrics and optimiser results (docs/api.md, 'Metrics')."""

DEFAULT_FLOORS: tuple[float, ...] = (0.07 * FT,) * 3 + (0.1 * DEG,) * 3
"""Per-axis denominator floors (RMS level), SI: 0.07 ft/s^2 and 0.1 deg/s^2."""

CONSTRAINT_NAMES: tuple[str, ...] = (tuple(f"travel.{a}" for a in AXES) + tuple(f"travel_tail.{a}" for a in AXES)
                                     + tuple(f"final_offset.{a}" for a in AXES))
"""The feasibility constraints, in the column order of :func:`constraints_of` (each <= 0 is feasible)."""


def metrics_units() -> dict[str, object]:
    """The ``units`` object of a metrics JSON: the unit of each quantity (values stay plain floats)."""
    return {
        "emc": "1 (weighted sum of normalised squared errors)",
        "normalized": "1",
        "rms": {a: ("rad/s^2" if a in ROTATIONAL else "m/s^2") for a in AXES},
        "travel": "fraction of the position limit (max |position| over the run; rotations by total angle)",
        "travel_tail": "fraction of the position limit (max |position| over the settling tail)",
        "final_offset": "fraction of the position limit (|position| at the end of the tail)",
        "margin": "fraction of the position limit",
        "neutral_tolerance": "fraction of the position limit",
        "settling_tail_s": "s",
    }


@dataclass(frozen=True)
class Metrics:
    """E_MC and per-axis RMS over the run; travel over the run and over the settling tail; final offset.

    emc : paper Eq. 5 over the trajectory itself (the tail is not charged)
    rms : per-axis RMS error, SI (m/s^2, rad/s^2)
    normalized : per-axis normalised squared error (before weighting)
    travel, travel_tail : max |position| / limit over the run and over the settling tail
    final_offset : |position| / limit at the end of the tail (the cab should be back near neutral)
    feasible : travel and travel_tail <= margin, final_offset <= neutral_tolerance on every axis
        (and, in operational limiter mode, position limiting never acted)
    violations : one readable line per violated constraint (empty when feasible)
    """

    emc: float
    rms: dict[str, float]
    normalized: dict[str, float]
    travel: dict[str, float]
    feasible: bool
    margin: float = 1.0
    position_limited: dict[str, bool] = field(default_factory=dict)
    travel_tail: dict[str, float] = field(default_factory=dict)
    final_offset: dict[str, float] = field(default_factory=dict)
    neutral_tolerance: float = 0.05
    settling_tail_s: float = 0.0
    violations: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, object]:
        return {"schema_version": SCHEMA_VERSION, "emc": self.emc, "rms": dict(self.rms),
                "normalized": dict(self.normalized), "travel": dict(self.travel),
                "travel_tail": dict(self.travel_tail), "final_offset": dict(self.final_offset),
                "feasible": self.feasible, "violations": list(self.violations), "margin": self.margin,
                "neutral_tolerance": self.neutral_tolerance if math.isfinite(self.neutral_tolerance) else None,
                "settling_tail_s": self.settling_tail_s,
                "position_limited": dict(self.position_limited), "units": metrics_units()}


def neutral_tolerance_of(sim: Simulator) -> float:
    """The simulator's neutral tolerance, or inf (no end-of-tail check) when it has no settling tail."""
    return sim.neutral_tolerance if sim.settling_tail_s > 0 else math.inf


def denominators(desired: FloatArray, floors: tuple[float, ...] = DEFAULT_FLOORS) -> FloatArray:
    """(6,) sum of squared desired signal per axis (heave as A*+g), floored at N * floor^2."""
    d = desired.copy()
    d[:, 2] += G0
    n = d.shape[0]
    return np.asarray(np.maximum(np.sum(d * d, axis=0), n * np.asarray(floors) ** 2), dtype=np.float64)


def emc_of(sums: BatchSums, denom: FloatArray, weights: FloatArray) -> FloatArray:
    """(M,) E_MC of a batch: sum_i w_i sq_error_i / denom_i (paper Eq. 5).  The one place it is computed."""
    return np.asarray(np.sum(weights * (sums.sq_error / denom), axis=1), dtype=np.float64)


def constraints_of(sums: BatchSums, limits: FloatArray, margin: float, neutral_tolerance: float,
                   operational: bool) -> FloatArray:
    """(M, 18) feasibility constraints of a batch, each <= 0 when met (columns: :data:`CONSTRAINT_NAMES`).

    travel / margin - 1 over the run and over the tail; final offset / tolerance - 1.  In
    operational limiter mode, position limiting acting at all (run or tail) is a violation of that
    axis' travel constraint.  The optimiser and :func:`evaluate` both use this function.
    """
    cons = np.concatenate([sums.max_position / (margin * limits) - 1.0,
                           sums.tail_max_position / (margin * limits) - 1.0,
                           sums.final_position / (neutral_tolerance * limits) - 1.0], axis=1)
    if operational:
        hit = (sums.position_limited_steps + sums.tail_position_limited_steps) > 0
        cons[:, :6] = np.maximum(cons[:, :6], np.where(hit, 1e-3, -np.inf))
    return cons


def metrics_from_sums(sums: BatchSums, n: int, denom: FloatArray, weights: FloatArray, limits: FloatArray,
                      margin: float, operational: bool, neutral_tolerance: float = 0.05,
                      settling_tail_s: float = 0.0, row: int = 0) -> Metrics:
    """:class:`Metrics` of row ``row`` of a batch (the batch path and :func:`evaluate` share this)."""
    one = BatchSums(*(getattr(sums, f)[row:row + 1] for f in BatchSums.__dataclass_fields__))
    emc = float(emc_of(one, denom, weights)[0])
    cons = constraints_of(one, limits, margin, neutral_tolerance, operational)[0]
    sq = one.sq_error[0]
    norm = sq / denom
    travel = one.max_position[0] / limits
    tail = one.tail_max_position[0] / limits
    final = one.final_position[0] / limits
    plim = (one.position_limited_steps[0] + one.tail_position_limited_steps[0]) > 0
    violations = []
    for i, a in enumerate(AXES):
        if cons[i] > 1e-12:
            violations.append(f"{a}: travel {travel[i]:.3f} of the limit exceeds the margin {margin:g}"
                              if not (operational and plim[i]) or travel[i] > margin
                              else f"{a}: position limiting acted (operational mode)")
        if cons[6 + i] > 1e-12:
            violations.append(f"{a}: settling-tail travel {tail[i]:.3f} of the limit exceeds the margin {margin:g}")
        if cons[12 + i] > 1e-12:
            violations.append(f"{a}: ends {final[i]:.3f} of the limit from neutral after the "
                              f"{settling_tail_s:g} s tail (tolerance {neutral_tolerance:g})")
    return Metrics(
        emc=emc,
        rms={a: float(math.sqrt(sq[i] / max(n, 1))) for i, a in enumerate(AXES)},
        normalized={a: float(norm[i]) for i, a in enumerate(AXES)},
        travel={a: float(travel[i]) for i, a in enumerate(AXES)},
        feasible=not violations,
        margin=margin,
        position_limited={a: bool(plim[i]) for i, a in enumerate(AXES)},
        travel_tail={a: float(tail[i]) for i, a in enumerate(AXES)},
        final_offset={a: float(final[i]) for i, a in enumerate(AXES)},
        neutral_tolerance=neutral_tolerance,
        settling_tail_s=settling_tail_s,
        violations=tuple(violations),
    )


def sums_of(result: DriveResult) -> BatchSums:
    """The metric's sums computed from a drive result's histories with numpy (independently of the
    kernel's own sums, so that the batch path can be checked against it)."""
    err = result.produced - result.desired
    tail = result.tail_position
    nt = tail.shape[0]

    def row(x: FloatArray) -> FloatArray:
        return np.asarray(x, dtype=np.float64)[None, :]

    return BatchSums(
        sq_error=row(np.sum(err * err, axis=0)),
        max_position=row(np.max(np.abs(result.position), axis=0)),
        position_limited_steps=row(np.sum((result.limiter_flags & FLAG_POSITION) != 0, axis=0)),
        tail_max_position=row(np.max(np.abs(tail), axis=0) if nt else np.zeros(6)),
        final_position=row(np.abs(result.final_position)),
        tail_position_limited_steps=row(np.sum((result.tail_limiter_flags & FLAG_POSITION) != 0, axis=0)),
    )


def evaluate(result: DriveResult, weights: Mapping[str, float] | str | FloatArray | None = None,
             margin: float = 1.0, floors: tuple[float, ...] = DEFAULT_FLOORS) -> Metrics:
    """Metrics of a drive result.

    Parameters
    ----------
    weights : None (the paper's: surge 10, sway 1, heave 10, roll 1, pitch 5, yaw 1), a dict,
        ``"surge=10,..."`` or a (6,) array
    margin : feasible requires travel <= margin on every axis, over the run and the settling tail
        (1.0 as in the paper, 0.85 in practice), and the cab back within the simulator's
        ``neutral_tolerance`` at the end of the tail; in ``operational`` limiter mode it also
        requires that position limiting never acted
    """
    if not (0 < margin <= 1.0):
        raise ValueError(f"margin must be in (0, 1], got {margin}")
    w = np.asarray(weights, dtype=np.float64) if isinstance(weights, np.ndarray) else parse_weights(weights)
    sim = result.simulator
    return metrics_from_sums(sums_of(result), result.time.size, denominators(result.desired, floors), w,
                             sim.position_limits(), margin, sim.limiter_mode == "operational",
                             neutral_tolerance_of(sim), sim.settling_tail_s)
