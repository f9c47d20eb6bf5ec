"""The per-base axis and sign map: our pose (x forward, y right, z down; roll, pitch, yaw) -> the base's.

A map is six entries, one per base channel in the base's message order (for the MB-E: roll, pitch,
yaw, x, y, heave), each naming one of our axes with an optional sign: ``"roll,pitch,yaw,x,y,z"`` is
the MB-E identity (our frame is the MB-E's); ``"roll,-pitch,-yaw,x,-y,-z"`` is a z-up, y-left base.
A scale per entry is allowed too (``"0.5*x"``); every one of our axes must appear exactly once.
"""

from __future__ import annotations

import re

import numpy as np
import numpy.typing as npt

__all__ = ["AxisMap", "OUR_AXES", "MBE_IDENTITY"]

OUR_AXES = ("x", "y", "z", "roll", "pitch", "yaw")
MBE_IDENTITY = "roll,pitch,yaw,x,y,z"
_ALIASES = {"surge": "x", "sway": "y", "heave": "z"}
_ENTRY = re.compile(r"^\s*([+-]?)\s*(?:([0-9.]+(?:e[+-]?\d+)?)\s*\*\s*)?([a-z]+)\s*$")


class AxisMap:
    """``apply(pose6, out6)``: out[k] = sign_k * scale_k * pose[index_k]; pose in our order x..yaw."""

    def __init__(self, spec: str = MBE_IDENTITY) -> None:
        parts = spec.split(",")
        if len(parts) != 6:
            raise ValueError(f"axis map {spec!r}: expected 6 comma-separated entries (one per base channel), "
                             f"got {len(parts)}; e.g. {MBE_IDENTITY!r}")
        idx, gain = [], []
        for p in parts:
            m = _ENTRY.match(p.lower())
            if not m:
                raise ValueError(f"axis map entry {p!r}: write [-][SCALE*]AXIS with AXIS one of {', '.join(OUR_AXES)}")
            name = _ALIASES.get(m.group(3), m.group(3))
            if name not in OUR_AXES:
                raise ValueError(f"axis map entry {p!r}: unknown axis {m.group(3)!r}; use one of {', '.join(OUR_AXES)}")
            scale = float(m.group(2)) if m.group(2) else 1.0
            if not 0.0 < scale <= 10.0:
                raise ValueError(f"axis map entry {p!r}: scale must be in (0, 10]")
            idx.append(OUR_AXES.index(name))
            gain.append(-scale if m.group(1) == "-" else scale)
        if sorted(idx) != list(range(6)):
            raise ValueError(f"axis map {spec!r}: each of {', '.join(OUR_AXES)} must appear exactly once")
        self.spec = spec
        self.index = np.array(idx, dtype=np.int64)
        self.gain = np.array(gain)

    def apply(self, pose: npt.NDArray[np.float64], out: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        np.take(pose, self.index, out=out)     # no temporary: the live loop calls this every tick
        out *= self.gain
        return out

    def invert(self, base: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """Our pose from a base-order pose (feedback)."""
        ours = np.empty(6)
        ours[self.index] = base / self.gain
        return ours
