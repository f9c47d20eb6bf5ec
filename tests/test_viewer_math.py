"""The viewer's frame conversions (core z down -> viser z up) and the envelope geometry."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from mt_testutil import examples

from server.viewer import core_to_viser_position, core_to_viser_wxyz, envelope_segments, euler321_to_wxyz


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def rx(a: float) -> np.ndarray:
    return np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])


def ry(a: float) -> np.ndarray:
    return np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])


def rz(a: float) -> np.ndarray:
    return np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])


angle = st.floats(-1.5, 1.5)


@settings(max_examples=examples(60), deadline=None)
@given(angle, angle, angle)
def test_euler321_matches_rz_ry_rx(roll: float, pitch: float, yaw: float) -> None:
    q = euler321_to_wxyz(np.array([roll]), np.array([pitch]), np.array([yaw]))[0]
    assert abs(np.linalg.norm(q) - 1) < 1e-12
    np.testing.assert_allclose(quat_to_matrix(q), rz(yaw) @ ry(pitch) @ rx(roll), atol=1e-12)


@settings(max_examples=examples(60), deadline=None)
@given(angle, angle, angle)
def test_viser_quaternion_is_the_same_rotation_in_flipped_axes(roll: float, pitch: float, yaw: float) -> None:
    q = euler321_to_wxyz(np.array([roll]), np.array([pitch]), np.array([yaw]))[0]
    c = np.diag([1.0, -1.0, -1.0])
    np.testing.assert_allclose(quat_to_matrix(core_to_viser_wxyz(q)), c @ quat_to_matrix(q) @ c, atol=1e-12)


def test_position_flip_and_nose_up_pitch() -> None:
    # 1 m down in the core is 1 m below the origin in viser (z up); right (+y) is viser's -y
    np.testing.assert_allclose(core_to_viser_position(np.array([1.0, 2.0, 3.0])), [1.0, -2.0, -3.0])
    # positive pitch (nose up) must lift the cab's nose: body x axis gets a +z (up) component in viser
    q = core_to_viser_wxyz(euler321_to_wxyz(np.array([0.0]), np.array([0.3]), np.array([0.0]))[0])
    nose = quat_to_matrix(q) @ np.array([1.0, 0.0, 0.0])
    assert nose[2] > 0.29


def test_envelope_is_twelve_edges_of_the_limit_box() -> None:
    seg = envelope_segments(np.array([1.0, 2.0, 3.0, 0.1, 0.1, 0.1]))
    assert seg.shape == (12, 2, 3)
    lengths = sorted(np.linalg.norm(seg[:, 1] - seg[:, 0], axis=1).round(9))
    assert lengths == [2.0] * 4 + [4.0] * 4 + [6.0] * 4
    assert np.all(np.abs(seg).max(axis=(0, 1)) == [1.0, 2.0, 3.0])
