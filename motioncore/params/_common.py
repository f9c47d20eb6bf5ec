"""What parameter sets and simulators share: checked reading of numbers and 3-vectors from JSON objects, unknown keys refused, the E_MC weights parsed."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
import numpy.typing as npt

from ..units import AXES

FloatArray = npt.NDArray[np.float64]

DEFAULT_WEIGHTS: dict[str, float] = {"surge": 10.0, "sway": 1.0, "heave": 10.0, "roll": 1.0, "pitch": 5.0, "yaw": 1.0}
"""The paper's weights (AIAA 2015-2946, section on the error metric)."""
LIMITER_MODES = ("optimizer", "operational", "off")


def _num(obj: Mapping[str, Any], key: str, where: str, *, lo: float = -math.inf, hi: float = math.inf,
         lo_open: bool = False) -> float:
    if key not in obj:
        raise ValueError(f"{where}: missing field {key!r}")
    v = obj[key]
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(float(v)):
        raise ValueError(f"{where}.{key} must be a finite number, got {v!r}")
    x = float(v)
    if x < lo or x > hi or (lo_open and x == lo):
        bound = f"{'(' if lo_open else '['}{lo:g}, {hi:g}]"
        raise ValueError(f"{where}.{key} = {x:g} is outside {bound}")
    return x


def _vec3(v: Any, where: str) -> tuple[float, float, float]:
    """(surge, sway, heave) m from ``{"surge": x, "sway": y, "heave": z}`` (product section 4) or a 3-list."""
    if isinstance(v, Mapping):
        _check_keys(v, set(AXES[:3]), where)
        missing = [a for a in AXES[:3] if a not in v]
        if missing:
            raise ValueError(f"{where}: missing axis/axes {missing} (give surge, sway and heave, m)")
        v = [_num(v, a, where) for a in AXES[:3]]
    if not (isinstance(v, list | tuple) and len(v) == 3
            and all(isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(float(x)) for x in v)):
        raise ValueError(f"{where} must be {{\"surge\": m, \"sway\": m, \"heave\": m}} (or a list of 3 numbers)")
    return (float(v[0]), float(v[1]), float(v[2]))


def _check_keys(obj: Any, allowed: set[str], where: str) -> None:
    if not isinstance(obj, Mapping):
        raise ValueError(f"{where} must be a JSON object")
    extra = set(obj) - allowed
    if extra:
        raise ValueError(f"{where}: unknown field(s) {sorted(extra)}; allowed: {sorted(allowed)}")


def parse_weights(spec: str | Mapping[str, float] | None) -> FloatArray:
    """(6,) weights from None (the paper's), a dict, or ``"surge=10,sway=1,..."`` (missing axes keep defaults)."""
    w = dict(DEFAULT_WEIGHTS)
    if spec is None:
        pass
    elif isinstance(spec, str):
        for part in spec.split(","):
            part = part.strip()
            if not part:
                continue
            if "=" not in part:
                raise ValueError(f"weights: {part!r} is not axis=value (e.g. surge=10)")
            k, v = (x.strip() for x in part.split("=", 1))
            if k not in w:
                raise ValueError(f"weights: unknown axis {k!r}; axes are {', '.join(AXES)}")
            try:
                w[k] = float(v)
            except ValueError:
                raise ValueError(f"weights: {v!r} for {k} is not a number") from None
    else:
        for key, val in spec.items():
            if key not in w:
                raise ValueError(f"weights: unknown axis {key!r}; axes are {', '.join(AXES)}")
            w[key] = float(val)
    for a in AXES:
        if math.isnan(w[a]):
            raise ValueError(f"weights: {a} is not a number (NaN)")
    arr = np.array([w[a] for a in AXES], dtype=np.float64)
    if not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise ValueError("weights must be finite and >= 0")
    return arr
