"""The OMCT runs: the settling time, one compiled call for every run, the fits, the results."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import numpy.typing as npt

from .. import fidelity
from ..drive import _many
from ..drive.config import (
    FLAG_ACCEL,
    FLAG_JERK,
    FLAG_POSITION,
    FLAG_VELOCITY,
    N_SUMS,
    SUM_LEG_ACC,
    SUM_LEG_STROKE,
    SUM_LEG_VEL,
    SUM_MAX,
    pack_config,
)
from ..params import ParameterSet, Simulator
from ..units import AXES, G0
from ..washout import decay_rate
from ._analytic import _fit, _Run, unwrap_deg
from ._criteria import Criteria, _in_band
from ._tests import (
    _BY_NUMBER,
    _INPUT_COLUMN,
    FREQUENCIES_RAD_S,
    KP_INDEX,
    MIN_SETTLE_TIME_CONSTANTS,
    TESTS,
    OmctSettings,
)

FloatArray = npt.NDArray[np.float64]


# ----------------------------------------------------------------------------- results
@dataclass(frozen=True)
class OmctTestResult:
    """One test's response at the twelve frequencies (SI / ``gain_unit``; phase in degrees, lead)."""

    number: int
    name: str
    gain_unit: str
    amplitude: tuple[float, ...]
    amplitude_unit: str
    gain: tuple[float, ...]
    phase_deg: tuple[float, ...]
    nonlinear: tuple[bool, ...]
    nonlinear_reasons: tuple[tuple[str, ...], ...]
    distortion: tuple[float, ...]
    in_band: tuple[bool | None, ...] | None = None
    frequencies_rad_s: tuple[float, ...] = FREQUENCIES_RAD_S

    @property
    def kp(self) -> dict[str, float] | None:
        """K (gain) and P (phase lead, deg, in (-180, 180]: the unwrapped curve may sit a turn away) at
        1 rad/s for the direct tests 1-6 (domain section 1.2)."""
        if self.number > 6:
            return None
        p = self.phase_deg[KP_INDEX]
        return {"K": self.gain[KP_INDEX], "P": float(-((-p + 180.0) % 360.0 - 180.0))}

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {
            "number": self.number, "name": self.name, "gain_unit": self.gain_unit, "phase_unit": "deg",
            "frequencies_rad_s": list(self.frequencies_rad_s), "gain": list(self.gain),
            "phase_deg": list(self.phase_deg), "nonlinear": list(self.nonlinear),
            "nonlinear_reasons": [list(r) for r in self.nonlinear_reasons],
            "distortion": list(self.distortion),
            "amplitude": list(self.amplitude), "amplitude_unit": self.amplitude_unit,
            "in_band": None if self.in_band is None else list(self.in_band),
        }
        kp = self.kp
        if kp is not None:
            t = _BY_NUMBER[self.number]
            d["kp"] = {**kp, "fidelity": fidelity.classify_kp(kp["K"], kp["P"], t.sinacori_axis or "translation")}
        return d


@dataclass(frozen=True)
class OmctResult:
    """The ten tests, plus what was run."""

    tests: tuple[OmctTestResult, ...]
    params: ParameterSet
    simulator: Simulator
    settings: OmctSettings
    runs: int
    steps: int
    criteria: Criteria | None = None

    def test(self, number: int) -> OmctTestResult:
        return self.tests[number - 1]

    def to_dict(self) -> dict[str, Any]:
        return {
            "tests": [t.to_dict() for t in self.tests],
            "parameters": self.params.name,
            "simulator": self.simulator.name,
            "pure_filter": self.simulator.kinematics == "linear" and self.simulator.limiter_mode == "off",
            "rotational_input": self.settings.rotational_input,
            "criteria": None if self.criteria is None else {
                "name": self.criteria.name, "illustrative": self.criteria.illustrative, "notes": self.criteria.notes,
                "bands": self.criteria.to_dict()["tests"]},
            "runs": self.runs,
            "steps": self.steps,
        }


# ----------------------------------------------------------------------------- the runs
def settle_time(params: ParameterSet, sim: Simulator, settings: OmctSettings) -> float:
    """Settling time after the fade-in, s (before rounding up to whole periods).

    ``settle_time_constants / sigma`` of the slowest pole, trimmed to ``max_settle_s`` but never below
    ``5 / sigma`` (:data:`MIN_SETTLE_TIME_CONSTANTS`): when the rule itself exceeds ``max_settle_s``
    this raises a ValueError naming the parameter of that pole (``sim`` is the simulator the set
    runs on, i.e. with the set's tilt applied).
    """
    poles: list[tuple[float, str]] = []
    for ax, w in zip(AXES, params.washouts, strict=True):
        poles.append((decay_rate(w, sim.damping), f"axes.{ax}.washout = {w:g} rad/s (damping {sim.damping:g})"))
    for tc, ax in ((sim.tilt_surge, "surge"), (sim.tilt_sway, "sway")):
        if tc.enabled:
            poles.append((decay_rate(tc.lowpass_omega_rad_s, tc.lowpass_damping),
                          f"tilt.{ax}.lowpass_omega_rad_s = {tc.lowpass_omega_rad_s:g} rad/s "
                          f"(damping {tc.lowpass_damping:g})"))
    sigma, what = min(poles, key=lambda p: p[0])
    if not math.isfinite(sigma):
        return 0.0
    rule = MIN_SETTLE_TIME_CONSTANTS / sigma
    if rule > settings.max_settle_s:
        raise ValueError(
            f"{what}: the OMCT must settle {MIN_SETTLE_TIME_CONSTANTS:g}/sigma = {rule:.0f} s (sigma = {sigma:.3g} 1/s, "
            f"the slowest pole's decay rate) before its analysis, more than max_settle_s = "
            f"{settings.max_settle_s:g} s; raise the washout (or OmctSettings.max_settle_s, up to 36000 s)")
    return min(settings.max_settle_s, settings.settle_time_constants / sigma)


def omct(params: ParameterSet, sim: Simulator, *, settings: OmctSettings | None = None,
         criteria: Criteria | None = None) -> OmctResult:
    """The ten OMCT responses of ``params`` on ``sim`` (pass ``sim.pure_filter()`` for pure-filter mode)."""
    st = settings or OmctSettings()
    sim = replace(params.apply(sim), settling_tail_s=0.0)  # the tail is irrelevant to a frequency response
    dt = 1.0 / sim.rate_hz
    t_settle = settle_time(params, sim, st)

    # distinct runs: (input kind, frequency index, amplitude) -> run index
    key_of: dict[tuple[str, int, float], int] = {}
    runs: list[_Run] = []
    for t in TESTS:
        for k, om in enumerate(FREQUENCIES_RAD_S):
            key = (t.input_kind, k, st.amplitude(t.number, k))
            if key in key_of:
                continue
            period = 2.0 * math.pi / om
            n_settle = max(st.min_settle_periods, math.ceil(t_settle / period - 1e-9))
            w0 = math.ceil((st.fade_periods + n_settle) * period / dt)
            w1 = w0 + round(st.analysis_periods * period / dt)
            key_of[key] = len(runs)
            runs.append(_Run(t.input_kind, k, key[2], w1, w0, w1))
    nr = len(runs)
    fit = np.empty((nr, 13, 4))
    flags = np.zeros((nr, 6), dtype=np.int64)
    tilt = np.zeros((nr, 4))
    sums = np.zeros((nr, N_SUMS))
    umax = np.zeros((nr, 6))
    gsum = np.zeros((nr, 5))
    omegas = np.array([FREQUENCIES_RAD_S[r.k] for r in runs])
    # one compiled call: every run builds its own input (motioncore.drive._many.fill_sine, the twin of
    # input_history below) and drives it in a parallel loop
    _many.run_sines(np.array([_INPUT_COLUMN[r.kind] for r in runs], dtype=np.int64),
                    np.array([r.amplitude for r in runs]), omegas,
                    np.array([r.n for r in runs], dtype=np.int64), np.array([r.w0 for r in runs], dtype=np.int64),
                    np.array([r.w1 for r in runs], dtype=np.int64),
                    st.fade_periods * 2.0 * math.pi / omegas, st.rotational_input == "gravity",
                    np.asarray(params.gains, dtype=np.float64), np.asarray(params.washouts, dtype=np.float64),
                    pack_config(sim), fit, flags, tilt, sums, umax, gsum)

    # per run: the Gram matrix of (1, sin, cos) over its window, the input's first harmonic, and
    # why it is non-linear (if it is)
    grams: list[FloatArray] = []
    inputs: list[complex] = []
    reasons: list[tuple[str, ...]] = []
    for i, r in enumerate(runs):
        ss, cs, s2, sc, c2 = gsum[i]
        gram = np.array([[float(r.w1 - r.w0), ss, cs], [ss, s2, sc], [cs, sc, c2]])
        grams.append(gram)
        inputs.append(_fit(fit[i, 12], gram)[0])
        reasons.append(_reasons(flags[i], tilt[i], sums[i], umax[i], params, sim, st.tolerance))

    results = []
    for t in TESTS:
        gains, phases, nl, why, dist, amps, inb = [], [], [], [], [], [], []
        for k in range(len(FREQUENCIES_RAD_S)):
            i = key_of[(t.input_kind, k, st.amplitude(t.number, k))]
            y, rms = _fit(fit[i, t.output_channel], grams[i])
            h = (y / t.out_scale) / (inputs[i] / t.in_scale)
            gains.append(abs(h))
            phases.append(math.degrees(math.atan2(h.imag, h.real)))
            ay = abs(y)
            dist.append(float(rms / (ay / math.sqrt(2.0))) if ay > 0 else 0.0)
            nl.append(bool(reasons[i]))
            why.append(reasons[i])
            amps.append(runs[i].amplitude)
        ph = unwrap_deg(phases)
        if criteria is not None:
            inb = [_in_band(criteria.point(t.number, k), gains[k], float(ph[k])) for k in range(len(gains))]
        results.append(OmctTestResult(
            t.number, t.name, t.gain_unit, tuple(amps), "rad" if t.rotational_input else "m/s^2",
            tuple(float(g) for g in gains), tuple(float(p) for p in ph), tuple(nl), tuple(why), tuple(dist),
            tuple(inb) if criteria is not None else None))
    return OmctResult(tuple(results), params, sim, st, nr, int(sum(r.n for r in runs)), criteria)


_FLAG_NAMES = ((FLAG_ACCEL, "acceleration"), (FLAG_POSITION, "position"), (FLAG_JERK, "jerk"),
               (FLAG_VELOCITY, "velocity"))


def _reasons(flags: npt.NDArray[np.int64], tilt: FloatArray, sums: FloatArray, umax: FloatArray,
             params: ParameterSet, sim: Simulator, tol: float) -> tuple[str, ...]:
    """Why a run is not a linear response (empty when it is): limiter functions that acted, travel
    beyond a position limit (the optimiser-mode limiter does not hold position), a hexapod leg past its
    stroke, rate or acceleration limit, residual-tilt rate or
    acceleration limits reached, and the tilt demand beyond the smooth saturation's knee."""
    out: list[str] = []
    for j, ax in enumerate(AXES):
        for bit, name in _FLAG_NAMES:
            if int(flags[j]) & bit:
                out.append(f"limiter {name} {ax}")
        if sim.limiter_mode != "off" and sums[SUM_MAX + j] > sim.limits[j].position * (1.0 + tol):
            out.append(f"travel {ax}")
    hexa = sim.hexapod
    if hexa is not None:  # a hexapod: a leg past its stroke, rate or acceleration limit
        for i in range(6):
            if sums[SUM_LEG_STROKE + i] > 1.0 + tol:
                out.append(f"leg{i + 1} stroke")
            if sums[SUM_LEG_VEL + i] > hexa.leg_velocity_m_s * (1.0 + tol):
                out.append(f"leg{i + 1} rate")
            if sums[SUM_LEG_ACC + i] > hexa.leg_acceleration_m_s2 * (1.0 + tol):
                out.append(f"leg{i + 1} acceleration")
    for j, (tc, name, col) in enumerate(((sim.tilt_surge, "pitch tilt", 0), (sim.tilt_sway, "roll tilt", 1))):
        if not tc.enabled:
            continue
        if tilt[j] >= tc.rate_limit_rad_s * (1.0 - tol):
            out.append(f"{name} rate limit")
        if tilt[2 + j] >= tc.accel_limit_rad_s2 * (1.0 - tol):
            out.append(f"{name} acceleration limit")
        knee = tc.saturation_knee * G0 * math.sin(tc.max_tilt_rad)
        if params.gains[col] * float(umax[col]) > knee:
            out.append(f"{name} saturation")
    return tuple(out)
