"""Small signal builders shared by the tests (SI)."""

from __future__ import annotations

import numpy as np

import motioncore as mc


def rest(t: np.ndarray) -> np.ndarray:
    """(N, 6) desired accelerations of a cab at rest: heave -g, everything else 0."""
    a = np.zeros((t.size, 6))
    a[:, 2] = -mc.G0
    return a


def smooth_noise(rng: np.random.Generator, n: int, scale: np.ndarray, width: int = 25) -> np.ndarray:
    k = np.ones(width) / width
    x = rng.normal(size=(n + width, 6))
    y = np.column_stack([np.convolve(x[:, j], k, "same") for j in range(6)])[:n]
    return np.asarray(y * scale * np.sqrt(width))
