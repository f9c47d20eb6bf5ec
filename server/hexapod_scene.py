"""What the 3D viewer draws for a hexapod simulator (pure functions; the viewer wires them in).

Everything is in the viewer's scene frame: core axes (x forward, y right, z down) with the origin at
the drive's centre of rotation at neutral, converted to viser's (x, -y, -z) by the viewer's own
``core_to_viser_position``.  The cab frame of the scene is that centre of rotation, so the envelope
of reachable centre-of-rotation positions is drawn around the origin, and a leg runs from its base
joint (fixed) to its platform joint (moving with the cab).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from motioncore import hexapod as hx

FloatArray = npt.NDArray[np.float64]

__all__ = ["envelope_segments_hexapod", "leg_segments", "leg_colours", "NEAR_LIMIT"]

NEAR_LIMIT = 0.05
"""A leg within this fraction of its full stroke from a length limit is drawn red."""


def envelope_segments_hexapod(geo: hx.HexapodGeometry, n_azimuth: int = 24, n_elevation: int = 8) -> FloatArray:
    """(K, 2, 3) line segments of the translational envelope at neutral attitude (core axes, about the
    centre of rotation at neutral): the latitude and longitude lines of the radial-bisection grid."""
    env = hx.translational_envelope(geo, n_azimuth, n_elevation)
    p = env.points
    seg = [np.stack([p[i, j], p[i, j + 1]]) for i in range(1, p.shape[0] - 1) for j in range(p.shape[1] - 1)]
    seg += [np.stack([p[i, j], p[i + 1, j]]) for i in range(p.shape[0] - 1) for j in range(0, p.shape[1] - 1, 2)]
    return np.asarray(seg, dtype=np.float64)


def leg_segments(geo: hx.HexapodGeometry, pose: FloatArray) -> FloatArray:
    """(N, 6, 2, 3) the six legs (base joint, platform joint) for drive poses (N, 6), core axes about
    the centre of rotation at neutral; each segment's length is the leg length."""
    p = np.atleast_2d(np.asarray(pose, dtype=np.float64))
    rot = hx.rotation_matrices(p[:, 3:])
    top = p[:, None, :3] + np.einsum("nij,kj->nki", rot, geo.joints_about_cor)
    base = np.broadcast_to(geo.base_joints_m - geo.cor_neutral, top.shape)
    return np.asarray(np.stack([base, top], axis=2), dtype=np.float64)


def leg_colours(geo: hx.HexapodGeometry, lengths: FloatArray) -> npt.NDArray[np.uint8]:
    """(N, 6, 3) RGB per leg: grey-blue through amber by stroke use, red within :data:`NEAR_LIMIT` of
    the full stroke from a limit (or beyond it)."""
    use = np.clip(hx.stroke_use(geo, lengths), 0.0, 1.0)
    lo, hi = geo.leg_length_limits_m
    ln = np.atleast_2d(lengths)
    near = np.minimum(ln - lo, hi - ln) <= NEAR_LIMIT * (hi - lo)
    cool, warm = np.array([90, 120, 160.0]), np.array([235, 160, 30.0])
    rgb = cool + use[..., None] * (warm - cool)
    rgb[near] = (220, 30, 30)
    return np.asarray(np.round(rgb), dtype=np.uint8)
