"""Fidelity regions: check values from domain reference 1.2-1.4 (computed there by complex
arithmetic and the paper's procedure), a randomised (G, Omega) vs (K, P) cross-check, round trips."""

from __future__ import annotations

import cmath
import math

import numpy as np
import pytest

from motioncore import fidelity as fd


def test_gain_phase_matches_complex_arithmetic() -> None:
    # domain 1.2: G = 1, Omega = 0.5 -> K = 0.97474, P = 43.025 deg
    k, p = fd.gain_phase(1.0, 0.5)
    h = 1.0 * (1j) ** 2 / ((1j) ** 2 + 2 * 0.7 * 0.5 * 1j + 0.25)
    assert k == pytest.approx(abs(h), rel=1e-12)
    assert p == pytest.approx(math.degrees(cmath.phase(h)), abs=1e-9)
    assert k == pytest.approx(0.97474, abs=1e-5)
    assert p == pytest.approx(43.025, abs=1e-3)


@pytest.mark.parametrize(
    "axis,level,g0,wmax,g_at_wmax,w_g1,w_g075",
    [
        ("translation", "high", 0.600, 0.4143, 1.0112, 0.4142, 0.3269),
        ("translation", "medium", 0.400, 0.6744, 1.0903, 0.6689, 0.5986),
        ("rotation", "high", 0.400, 0.4143, 1.0112, 0.4142, 0.3778),
        ("rotation", "medium", 0.200, 0.6744, 1.0903, 0.6713, 0.6304),
    ],
)
def test_boundary_check_values(axis: str, level: str, g0: float, wmax: float, g_at_wmax: float,
                               w_g1: float, w_g075: float) -> None:
    from scipy.optimize import brentq

    assert fd.boundary_gain(0.0, axis, level) == pytest.approx(g0, abs=5e-4)
    assert fd.omega_max(axis, level) == pytest.approx(wmax, abs=5e-5)
    assert fd.boundary_gain(fd.omega_max(axis, level) * (1 - 1e-12), axis, level) == pytest.approx(g_at_wmax, abs=5e-4)
    assert fd.boundary_gain(fd.omega_max(axis, level) * (1 + 1e-6), axis, level) is None

    def at(gain: float) -> float:
        return brentq(lambda w: (fd.boundary_gain(w, axis, level) or math.inf) - gain, 0.0,
                      fd.omega_max(axis, level) * (1 - 1e-12))

    assert at(1.0) == pytest.approx(w_g1, abs=5e-4)
    assert at(0.75) == pytest.approx(w_g075, abs=5e-4)


@pytest.mark.parametrize(
    "axis,level,samples",
    [
        ("translation", "high", {0.1: 0.611, 0.2: 0.646, 0.3: 0.719, 0.35: 0.783, 0.4: 0.900}),
        ("translation", "medium", {0.1: 0.405, 0.2: 0.422, 0.3: 0.455, 0.4: 0.508, 0.5: 0.597, 0.6: 0.753, 0.65: 0.897}),
        ("rotation", "high", {0.1: 0.416, 0.2: 0.469, 0.3: 0.577, 0.4: 0.845}),
        ("rotation", "medium", {0.1: 0.207, 0.2: 0.230, 0.3: 0.272, 0.4: 0.341, 0.5: 0.454, 0.6: 0.652, 0.65: 0.836}),
    ],
)
def test_boundary_sample_points(axis: str, level: str, samples: dict[float, float]) -> None:
    for w, g in samples.items():
        assert fd.boundary_gain(w, axis, level) == pytest.approx(g, abs=6e-4)


def test_paper_illustrative_set_is_high() -> None:
    # paper: G = 0.75, Omega = 0.3 lies inside the high-fidelity boundaries (K = 0.748, P = 24.8 deg)
    k, p = fd.gain_phase(0.75, 0.3)
    assert k == pytest.approx(0.748, abs=1e-3) and p == pytest.approx(24.8, abs=0.05)
    assert fd.classify(0.75, 0.3, "translation") == "high"
    assert fd.classify(0.75, 0.3, "rotation") == "high"
    # the paper's remark: high translational fidelity needs G > 0.6 and Omega < 0.41
    assert fd.classify(0.59, 0.01, "translation") != "high"
    assert fd.classify(1.0, 0.42, "translation") != "high"


def test_classification_agrees_in_both_spaces() -> None:
    rng = np.random.default_rng(20150622)
    g = rng.uniform(0, 1, 60_000)
    w = rng.uniform(0, 2, 60_000)
    mismatches = 0
    for axis in ("translation", "rotation"):
        for gi, wi in zip(g, w, strict=True):
            k, p = fd.gain_phase(float(gi), float(wi))
            if fd.classify(float(gi), float(wi), axis) != fd.classify_kp(k, p, axis):
                mismatches += 1
    assert mismatches == 0


def test_round_trip_boundary_lies_on_ellipse() -> None:
    for (axis, level), (a, b) in fd.ELLIPSES.items():
        for w in np.linspace(0.0, fd.omega_max(axis, level) * 0.999, 50):
            gb = fd.boundary_gain(float(w), axis, level)
            assert gb is not None
            k, p = fd.gain_phase(gb, float(w))
            assert ((k - 1) / a) ** 2 + (p / b) ** 2 == pytest.approx(1.0, abs=1e-12)


def test_regions_for_plotting_are_clipped_at_one() -> None:
    r = fd.regions()
    for axis in ("translation", "rotation"):
        for level in ("high", "medium"):
            g = np.array(r[axis][level]["gain"])
            om = np.array(r[axis][level]["omega"])
            assert g.max() == pytest.approx(1.0) and np.all(g <= 1.0 + 1e-12)
            assert np.all(np.diff(om) > 0)


def test_bad_arguments_raise_value_error() -> None:
    with pytest.raises(ValueError, match="omega"):
        fd.boundary_gain(-1.0)
    with pytest.raises(ValueError, match="axis"):
        fd.classify(0.5, 0.5, axis="lateral")
