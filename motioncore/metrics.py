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

from .drive import FLAG_POSITION, DriveResult
from .params import parse_weights
from .units import AXES, DEG, FT, G0

__all__ = ["Metrics", "evaluate", "denominators", "metrics_from_sums", "DEFAULT_FLOORS"]

FloatArray = npt.NDArray[np.float64]

DEFAULT_FLOORS: tuple[float, ...] = (0.07 * FT,) * 3 + (0.1 * DEG,) * 3
"""Per-axis denominator floors (RMS level), SI: 0.07 ft/s^2 and 0.1 deg/s^2."""


@dataclass(frozen=True)
class Metrics:
    """emc; per-axis rms (SI), normalised error, travel = max|position|/limit; feasible at ``margin``."""

    emc: float
    rms: dict[str, float]
    normalized: dict[str, float]
    travel: dict[str, float]
    feasible: bool
    margin: float = 1.0
    position_limited: dict[str, bool] = field(default_factory=dict)

    def to_dict(self) -> dict[str, object]:
        return {"emc": self.emc, "rms": dict(self.rms), "travel": dict(self.travel), "feasible": self.feasible,
                "normalized": dict(self.normalized), "margin": self.margin,
                "position_limited": dict(self.position_limited)}


def denominators(desired: FloatArray, floors: tuple[float, ...] = DEFAULT_FLOORS) -> FloatArray:
    """(6,) sum of squared desired signal per axis (heave as A*+g), floored at N * floor^2."""
    d = desired.copy()
    d[:, 2] += G0
    n = d.shape[0]
    return np.asarray(np.maximum(np.sum(d * d, axis=0), n * np.asarray(floors) ** 2), dtype=np.float64)


def metrics_from_sums(sq_error: FloatArray, max_position: FloatArray, pos_limited_steps: FloatArray, n: int,
                      denom: FloatArray, weights: FloatArray, limits: FloatArray, margin: float,
                      operational: bool) -> Metrics:
    """Build :class:`Metrics` from per-axis sums (the batch path and the full path share this)."""
    norm = sq_error / denom
    travel = max_position / limits
    plim = pos_limited_steps > 0
    feasible = bool(np.all(travel <= margin + 1e-12)) and not (operational and bool(np.any(plim)))
    return Metrics(
        emc=float(np.sum(weights * norm)),
        rms={a: float(math.sqrt(sq_error[i] / n)) for i, a in enumerate(AXES)},
        normalized={a: float(norm[i]) for i, a in enumerate(AXES)},
        travel={a: float(travel[i]) for i, a in enumerate(AXES)},
        feasible=feasible,
        margin=margin,
        position_limited={a: bool(plim[i]) for i, a in enumerate(AXES)},
    )


def evaluate(result: DriveResult, weights: Mapping[str, float] | str | FloatArray | None = None,
             margin: float = 1.0, floors: tuple[float, ...] = DEFAULT_FLOORS) -> Metrics:
    """Metrics of a drive result.

    Parameters
    ----------
    weights : None (the paper's: surge 10, sway 1, heave 10, roll 1, pitch 5, yaw 1), a dict,
        ``"surge=10,..."`` or a (6,) array
    margin : feasible requires travel <= margin on every axis (1.0 as in the paper, 0.85 in practice);
        in ``operational`` limiter mode it also requires that position limiting never acted
    """
    if not (0 < margin <= 1.0):
        raise ValueError(f"margin must be in (0, 1], got {margin}")
    w = np.asarray(weights, dtype=np.float64) if isinstance(weights, np.ndarray) else parse_weights(weights)
    err = result.produced - result.desired
    sq = np.sum(err * err, axis=0)
    maxpos = np.max(np.abs(result.position), axis=0)
    plim = np.sum((result.limiter_flags & FLAG_POSITION) != 0, axis=0).astype(np.float64)
    return metrics_from_sums(sq, maxpos, plim, result.time.size, denominators(result.desired, floors), w,
                             result.simulator.position_limits(), margin,
                             result.simulator.limiter_mode == "operational")
