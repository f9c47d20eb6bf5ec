"""The OMCT tests: frequencies, the ten test definitions, amplitudes and settings (docs/omct.md)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from ..table import MAX_ACCEL_G, MAX_ANGULAR_ACCEL_DEG_S2
from ..units import DEG, G0

FloatArray = npt.NDArray[np.float64]


FREQUENCIES_RAD_S: tuple[float, ...] = tuple(float(0.1 * 10.0 ** (0.2 * k)) for k in range(12))
"""The twelve OMCT frequencies, rad/s: 0.100, 0.158, 0.251, ..., 10.000, 15.849 [R: ICAO 9625]."""
KP_INDEX = 5
"""Index of 1 rad/s in :data:`FREQUENCIES_RAD_S` (the fidelity link: K and P of tests 1-6)."""
MIN_SETTLE_TIME_CONSTANTS = 5.0
"""The issue's rule: settle at least 5 / (zeta Omega_min) after the fade-in (:func:`settle_time`)."""


@dataclass(frozen=True)
class OmctTest:
    """One OMCT test: which input is driven and which output is read.

    input_kind : ``"pitch"``, ``"roll"``, ``"yaw"`` (aircraft attitude, rad) or ``"surge"``, ``"sway"``,
        ``"heave"`` (aircraft specific force increment, m/s^2)
    output_channel : 0..5 produced specific force (heave as f_z + g) / angular acceleration,
        6..11 cab position (x, y, z, roll, pitch, yaw; rotations are total angles)
    in_scale, out_scale : the gain is (Y / out_scale) / (U / in_scale): g for tests 7-10
    """

    number: int
    name: str
    input_kind: str
    output_channel: int
    gain_unit: str
    in_scale: float = 1.0
    out_scale: float = 1.0
    sinacori_axis: str | None = None

    @property
    def direct(self) -> bool:
        return self.number <= 6

    @property
    def rotational_input(self) -> bool:
        return self.input_kind in ("roll", "pitch", "yaw")


TESTS: tuple[OmctTest, ...] = (
    OmctTest(1, "pitch", "pitch", 6 + 4, "rad/rad", sinacori_axis="rotation"),
    OmctTest(2, "roll", "roll", 6 + 3, "rad/rad", sinacori_axis="rotation"),
    OmctTest(3, "yaw", "yaw", 6 + 5, "rad/rad", sinacori_axis="rotation"),
    OmctTest(4, "surge", "surge", 0, "(m/s^2)/(m/s^2)", sinacori_axis="translation"),
    OmctTest(5, "sway", "sway", 1, "(m/s^2)/(m/s^2)", sinacori_axis="translation"),
    OmctTest(6, "heave", "heave", 2, "(m/s^2)/(m/s^2)", sinacori_axis="translation"),
    OmctTest(7, "pitch to surge", "pitch", 0, "g/rad", out_scale=G0),
    OmctTest(8, "roll to sway", "roll", 1, "g/rad", out_scale=G0),
    OmctTest(9, "surge to pitch", "surge", 6 + 4, "rad/g", in_scale=G0),
    OmctTest(10, "sway to roll", "sway", 6 + 3, "rad/g", in_scale=G0),
)
_BY_NUMBER = {t.number: t for t in TESTS}
_INPUT_COLUMN = {"surge": 0, "sway": 1, "heave": 2, "roll": 3, "pitch": 4, "yaw": 5}


def default_amplitude(test: int, omega: float) -> float:
    """The default input amplitude of a test at a frequency [D], SI (rad for tests 1-3, 7-8;
    m/s^2 of specific force for tests 4-6, 9-10).

    Rotational: ``min(1 deg, (10 deg/s^2) / w^2)`` — 1 deg up to 3.16 rad/s, then a constant peak
    angular acceleration of 10 deg/s^2 (0.04 deg at 15.85 rad/s).  Translational:
    ``0.05 g * min(1, (w / 2 rad/s)^2)`` — 0.05 g from 2 rad/s up, less below, so that the washout's
    travel at low frequency stays small (about 0.1 m for G = 0.75, Omega = 0.3).  Both keep the
    shipped simulators' limiters inactive for ordinary sets; any point where a limit acts anyway is
    flagged ``nonlinear``.  ICAO tabulates its own amplitudes (not retrieved here): give them with
    ``OmctSettings(amplitudes=...)``.
    """
    t = _BY_NUMBER[test]
    if t.rotational_input:
        return min(1.0 * DEG, 10.0 * DEG / (omega * omega))
    return 0.05 * G0 * min(1.0, (omega / 2.0) ** 2)


@dataclass(frozen=True)
class OmctSettings:
    """How the OMCT runs are built (docs/omct.md).

    rotational_input : ``"trim"`` (default, domain section 5: a rotational test varies only the
        angular input; the specific force stays at trim, 0, 0, -g) or ``"gravity"`` (the aircraft's
        specific force carries the gravity component its attitude implies: f = (g sin theta,
        -g sin phi, -g cos theta cos phi))
    fade_periods : whole periods of a quintic fade-in of the amplitude (C2: no step in the input)
    settle_time_constants : settling after the fade-in, in time constants 1/sigma of the slowest
        pole of the washouts and tilt low-passes (sigma = zeta Omega, or Omega (zeta - sqrt(zeta^2 - 1))
        when overdamped); at least 5, rounded up to whole periods, at least ``min_settle_periods``
    max_settle_s : cap on that settling time for runaway cost (a washout near 0 rad/s would need
        hours); it trims only the time constants beyond :data:`MIN_SETTLE_TIME_CONSTANTS` (5): when
        even 5/sigma exceeds it, :func:`omct` refuses with a ValueError naming the slowest pole's
        parameter, never settling less than the rule
    analysis_periods : whole periods over which the first harmonic is fitted
    amplitudes : optional ``{test number: 12 amplitudes (SI, as default_amplitude)}`` replacing the
        defaults of those tests
    tolerance : relative margin under a tilt rate/acceleration limit still counted as reaching it
    """

    rotational_input: str = "trim"
    fade_periods: int = 2
    settle_time_constants: float = 8.0
    min_settle_periods: int = 3
    max_settle_s: float = 3600.0
    analysis_periods: int = 4
    amplitudes: Mapping[int, Sequence[float]] = field(default_factory=dict)
    tolerance: float = 1e-6

    def __post_init__(self) -> None:
        if self.rotational_input not in ("trim", "gravity"):
            raise ValueError(f"rotational_input must be 'trim' or 'gravity', got {self.rotational_input!r}")
        for name, lo in (("fade_periods", 1), ("min_settle_periods", 0), ("analysis_periods", 1)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < lo or v > 100:
                raise ValueError(f"{name} must be an integer in [{lo}, 100], got {v!r}")
        lo_tc = MIN_SETTLE_TIME_CONSTANTS
        if not (math.isfinite(self.settle_time_constants) and lo_tc <= self.settle_time_constants <= 50.0):
            raise ValueError(f"settle_time_constants = {self.settle_time_constants} is outside [{lo_tc:g}, 50]")
        if not (math.isfinite(self.max_settle_s) and 0.0 < self.max_settle_s <= 36000.0):
            raise ValueError(f"max_settle_s = {self.max_settle_s} is outside (0, 36000]")
        if not (0.0 <= self.tolerance < 0.1):
            raise ValueError(f"tolerance = {self.tolerance} is outside [0, 0.1)")
        amps: dict[int, tuple[float, ...]] = {}
        for k, v in self.amplitudes.items():
            if k not in _BY_NUMBER:
                raise ValueError(f"amplitudes: unknown test number {k!r} (tests are 1..10)")
            vals = tuple(float(x) for x in v)
            if len(vals) != len(FREQUENCIES_RAD_S) or not all(math.isfinite(x) and x > 0 for x in vals):
                raise ValueError(f"amplitudes.{k} must be 12 positive finite numbers (SI), one per frequency")
            for i, x in enumerate(vals):
                why = amplitude_problem(k, i, x)
                if why is not None:
                    raise ValueError(f"amplitudes.{k}[{i}] = {x:g} {why}")
            amps[k] = vals
        object.__setattr__(self, "amplitudes", amps)

    def amplitude(self, test: int, k: int) -> float:
        if test in self.amplitudes:
            return float(self.amplitudes[test][k])
        return default_amplitude(test, FREQUENCIES_RAD_S[k])


def _test_number(key: object, where: str) -> int:
    """The OMCT test number a JSON key names (``"1"`` .. ``"10"``), or a ValueError naming ``where``."""
    try:
        num = int(str(key))
    except ValueError:
        num = -1
    if num not in _BY_NUMBER or str(num) != str(key).strip():
        raise ValueError(f"{where}: unknown test number {key!r} (tests are 1..10)")
    return num


def amplitude_problem(test: int, k: int, value: float) -> str | None:
    """Why ``value`` cannot be test ``test``'s input amplitude at frequency ``k`` (None if it can): a
    positive finite number whose input stays within the physical bounds of an upload (the drive
    overflows past them: gains of inf / NaN) — a peak specific force of at most ``MAX_ACCEL_G`` g
    (translational tests, the amplitude itself), a peak angular acceleration amplitude x w^2 of at most
    ``MAX_ANGULAR_ACCEL_DEG_S2`` (rotational tests, the amplitude an angle in rad)."""
    if not (math.isfinite(value) and value > 0):
        return "must be a positive finite number"
    w = FREQUENCIES_RAD_S[k]
    if _BY_NUMBER[test].rotational_input:
        peak = value * w * w
        hi = MAX_ANGULAR_ACCEL_DEG_S2 * DEG
        if peak > hi:
            return (f"gives a peak angular acceleration of {peak / DEG:.3g} deg/s^2 at {w:.3f} rad/s, past the "
                    f"{MAX_ANGULAR_ACCEL_DEG_S2:g} deg/s^2 the drive takes (at most {hi / (w * w):.4g} rad here)")
    elif value > MAX_ACCEL_G * G0:
        return (f"is past the {MAX_ACCEL_G:g} g ({MAX_ACCEL_G * G0:.0f} m/s^2) of specific force the drive "
                "takes")
    return None


def amplitudes_from_json(d: Any, where: str = "amplitudes") -> dict[int, tuple[float, ...]]:
    """An amplitude table in the JSON form of the API's ``"amplitudes"``: ``{"<test number 1..10>":
    [12 positive amplitudes, SI: rad for tests 1-3, 7-8; m/s^2 of specific force for 4-6, 9-10]}``,
    one value per OMCT frequency; tests left out keep :func:`default_amplitude`.  Every error names
    the field (``amplitudes.4[3]``)."""
    if not isinstance(d, Mapping):
        raise ValueError(f"{where} must be a JSON object {{\"<test number 1..10>\": [12 amplitudes, SI]}}, "
                         f"got {type(d).__name__}")
    out: dict[int, tuple[float, ...]] = {}
    for key, vals in d.items():
        num = _test_number(key, where)
        fw = f"{where}.{num}"
        if not isinstance(vals, list) or len(vals) != len(FREQUENCIES_RAD_S):
            got = f"{len(vals)} values" if isinstance(vals, list) else type(vals).__name__
            raise ValueError(f"{fw} must be a list of 12 amplitudes (one per OMCT frequency), got {got}")
        unit = "rad" if _BY_NUMBER[num].rotational_input else "m/s^2"
        row = []
        for i, v in enumerate(vals):
            if isinstance(v, bool) or not isinstance(v, int | float) or not (math.isfinite(float(v)) and v > 0):
                raise ValueError(f"{fw}[{i}] = {v!r} must be a positive number ({unit}, at "
                                 f"{FREQUENCIES_RAD_S[i]:.3f} rad/s)")
            why = amplitude_problem(num, i, float(v))
            if why is not None:
                raise ValueError(f"{fw}[{i}] = {float(v):g} {why}")
            row.append(float(v))
        out[num] = tuple(row)
    return out
