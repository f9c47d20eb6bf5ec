"""The hexapod parts of the 3D scene: legs whose drawn length is the leg length, colours, envelope."""

from __future__ import annotations

import numpy as np

import motioncore as mc
from motioncore import hexapod as hx
from server.hexapod_scene import NEAR_LIMIT, envelope_segments_hexapod, leg_colours, leg_segments


def test_drawn_legs_have_the_leg_lengths_for_both_shipped_hexapods() -> None:
    rng = np.random.default_rng(0)
    for name in ("hexapod", "hexapod-ffs"):
        geo = mc.load_simulator(name).hexapod
        assert geo is not None
        pose = np.column_stack([rng.uniform(-0.1, 0.1, (20, 3)), rng.uniform(-0.15, 0.15, (20, 3))])
        seg = leg_segments(geo, pose)
        assert seg.shape == (20, 6, 2, 3)
        np.testing.assert_allclose(np.linalg.norm(seg[:, :, 1] - seg[:, :, 0], axis=-1), hx.leg_lengths(geo, pose),
                                   atol=1e-12)
        # base joints do not move
        np.testing.assert_allclose(seg[:, :, 0], np.broadcast_to(seg[0, :, 0], seg[:, :, 0].shape))


def test_leg_colours_red_within_five_percent_of_a_limit() -> None:
    geo = mc.load_simulator("hexapod").hexapod
    assert geo is not None
    lo, hi = geo.leg_length_limits_m
    l0 = geo.neutral_lengths
    span = hi - lo
    ln = np.vstack([l0, np.r_[hi - 0.5 * NEAR_LIMIT * span, l0[1:]], np.r_[lo + 2 * NEAR_LIMIT * span, l0[1:]]])
    c = leg_colours(geo, ln)
    assert c.shape == (3, 6, 3) and c.dtype == np.uint8
    assert tuple(c[1, 0]) == (220, 30, 30)
    assert tuple(c[2, 0]) != (220, 30, 30) and c[2, 0, 0] > c[0, 0, 0]   # warmer than at neutral
    assert tuple(c[0, 1]) == (90, 120, 160)


def test_envelope_segments_lie_on_the_workspace_boundary() -> None:
    geo = mc.load_simulator("hexapod").hexapod
    assert geo is not None
    seg = envelope_segments_hexapod(geo, 12, 6)
    pts = seg.reshape(-1, 3)
    poses = np.hstack([pts, np.zeros_like(pts)])
    use = hx.stroke_use(geo, hx.leg_lengths(geo, poses)).max(axis=1)
    assert np.all(np.abs(use - 1.0) < 1e-3)
