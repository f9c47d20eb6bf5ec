"""Issue 24: in ``operational`` limiter mode the drive keeps the cab inside its travel limits within the
acceleration (and jerk) limits, measured on the commanded positions themselves (their second and third
differences, what a motion base sees), over hard inputs into a translational and a rotational limit."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from mt_testutil import rest, smooth_noise

import motioncore as mc
from motioncore.drive import FLAG_OVERRUN, FLAG_POSITION
from motioncore.drive._kernel import limit_axis
from motioncore.drive.reference import reference_limit

# position: 1e-9 m (rad) past the limit at most: the law keeps exactly inside, up to rounding of
# positions of ~1 m over a few thousand steps (~1e-13); acceleration and jerk from second and third
# differences of positions: 1e-6 relative: a difference of positions of ~1 m divided by dt^2 = 1e-4
# amplifies their rounding (~2e-16) to ~1e-8 m/s^2 of a 3 m/s^2 limit (dt^3: 1e-6 of a jerk of 30).
POS_TOL = 1e-9
ACC_TOL = 1e-6
JERK_TOL = 1e-5


def _sim(name: str, jerk: tuple[float, float] | None) -> mc.Simulator:
    sim = replace(mc.load_simulator(name), limiter_mode="operational")
    if jerk is not None:
        lim = tuple(replace(li, jerk=jerk[0] if i < 3 else jerk[1]) for i, li in enumerate(sim.limits))
        sim = replace(sim, limits=lim)
    return sim


def _hard_input(rng: np.random.Generator, sim: mc.Simulator, kind: str, n_s: float = 12.0) -> mc.Trajectory:
    """Desired accelerations that drive surge, sway and roll, pitch (rotational) into their limits."""
    t = np.arange(0, n_s, 1.0 / sim.rate_hz)
    a = rest(t)
    if kind == "step":        # a sustained step: the washout pulls back only slowly with a small break
        a[:, 0] += rng.uniform(3, 8) * rng.choice([-1, 1]) * (t > 1)
        a[:, 3] += rng.uniform(1, 4) * rng.choice([-1, 1]) * (t > 1)
        a[:, 5] += rng.uniform(1, 4) * rng.choice([-1, 1]) * ((t > 2) & (t < 6))
    elif kind == "ramp":
        a[:, 1] += rng.uniform(1, 3) * t * rng.choice([-1, 1])
        a[:, 4] += rng.uniform(0.3, 1.0) * t * rng.choice([-1, 1])
    else:
        a += smooth_noise(rng, t.size, np.array([8.0, 8.0, 8.0, 3.0, 3.0, 3.0]), width=int(rng.integers(3, 30)))
    return mc.Trajectory(t, a, kind)


def envelope(res: mc.DriveResult, sim: mc.Simulator) -> dict[str, float]:
    """max over axes of: |x|/x_max - 1 (positions, run and tail), max |second difference of positions|/dt^2
    over a_max, and (jerk limits set) max |third difference|/dt^3 over j_max."""
    dt = 1.0 / sim.rate_hz
    x = np.concatenate([res.position, res.tail_position])
    lim = sim.limits
    xm = np.array([li.position for li in lim])
    am = np.array([li.acceleration for li in lim])
    jm = np.array([li.jerk for li in lim])
    d2 = np.diff(x, 2, axis=0) / dt**2
    d3 = np.diff(x, 3, axis=0) / dt**3
    out = {"pos": float(np.max(np.abs(x) / xm - 1)), "acc": float(np.max(np.abs(d2) / am))}
    out["jerk"] = float(np.max(np.abs(d3) / jm)) if np.all(np.isfinite(jm)) else 0.0
    return out


def _params(rng: np.random.Generator) -> mc.ParameterSet:
    # high gains and weak washout (small break frequencies): the cab runs into its stops
    return mc.ParameterSet(tuple(rng.uniform(0.6, 1.0, 6)), tuple(rng.uniform(0.02, 0.3, 6)))


CASES = [(name, jerk, kind, seed) for seed in range(3) for name, jerk in
         (("vms", None), ("vms", (30.0, 15.0)), ("hexapod", None), ("hexapod", (20.0, 10.0)))
         for kind in ("step", "ramp", "noise")]


@pytest.mark.parametrize(("name", "jerk", "kind", "seed"), CASES)
def test_operational_stays_inside_within_limits(name: str, jerk: tuple[float, float] | None, kind: str,
                                                seed: int) -> None:
    rng = np.random.default_rng(1000 + seed)
    sim = _sim(name, jerk)
    res = mc.drive(_hard_input(rng, sim, kind), _params(rng), sim)
    env = envelope(res, sim)
    # the input reaches the stops: position limiting acted
    assert np.any(res.limiter_flags & FLAG_POSITION)
    # every start here is stoppable (at rest inside the limits): the overrun flag never comes up
    assert not np.any(res.limiter_flags & FLAG_OVERRUN)
    assert env["pos"] <= POS_TOL, env
    assert env["acc"] <= 1 + ACC_TOL, env
    assert env["jerk"] <= 1 + JERK_TOL, env


@pytest.mark.parametrize("jerk", [np.inf, 30.0])
def test_impossible_start_is_flagged_and_brakes_hardest(jerk: float) -> None:
    """1 mm from the stop at full speed: nothing allowed stops in time; the limiter says so (flag 16)
    and brakes as hard as the acceleration and jerk limits allow, kernel and twin alike."""
    lim = mc.AxisLimits(position=0.9, velocity=1.2, acceleration=3.0, jerk=jerk)
    dt = 0.01
    jmax = 1e300 if not np.isfinite(jerk) else jerk
    for fn, args in ((limit_axis, (0.899, 1.2, 1.0, 0.5, 0.9, 1.2, 3.0, jmax, 0.8, dt, True)),
                     (reference_limit, (0.899, 1.2, 1.0, 0.5, lim, 0.8, dt, True))):
        a, v, flags = fn(*args)
        assert flags & FLAG_OVERRUN and flags & FLAG_POSITION
        assert v == 1.2                                  # the velocity is never zeroed
        assert a == pytest.approx(-3.0 if not np.isfinite(jerk) else 0.5 - jerk * dt, abs=1e-12)
    # a stoppable state towards the stop is braked without the flag
    x0 = 0.7 if not np.isfinite(jerk) else 0.65        # the jerk ramp lengthens the stop
    a, _, flags = limit_axis(x0, 1.0, 1.0, 0.0, 0.9, 1.2, 3.0, jmax, 0.8, dt, True)
    assert flags & FLAG_POSITION and not flags & FLAG_OVERRUN and a < 1.0
