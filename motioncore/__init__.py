"""motioncore — the numerics of motiontune: motion drive, fidelity regions, error metric, optimiser.

Pure numerics: imports numpy, scipy and numba only; no web, no plotting.  SI everywhere
(m, s, rad); axis order surge, sway, heave, roll, pitch, yaw (see docs/conventions.md).
"""

from __future__ import annotations

from . import fidelity, units, washout
from .drive import DriveBuffers, DriveResult, DriveStream, drive
from .metrics import Metrics, evaluate
from .params import (
    DEFAULT_WEIGHTS,
    AxisLimits,
    ParameterSet,
    Simulator,
    TiltChannel,
    load_parameter_set,
    load_simulator,
    parse_weights,
    shipped_simulators,
)
from .trajectory import Trajectory, TrajectoryError, parse_trajectory, read_trajectory, write_trajectory
from .units import AXES, G0

__all__ = [
    "AXES",
    "G0",
    "DEFAULT_WEIGHTS",
    "AxisLimits",
    "DriveBuffers",
    "DriveResult",
    "Metrics",
    "ParameterSet",
    "Simulator",
    "TiltChannel",
    "Trajectory",
    "TrajectoryError",
    "drive",
    "DriveStream",
    "evaluate",
    "fidelity",
    "load_parameter_set",
    "load_simulator",
    "parse_trajectory",
    "parse_weights",
    "read_trajectory",
    "shipped_simulators",
    "units",
    "washout",
    "write_trajectory",
]

from .optimize import Bounds, OptimizationResult, optimize  # noqa: E402
from .options import OptimizeOptions  # noqa: E402

__all__ += ["Bounds", "OptimizationResult", "OptimizeOptions", "optimize"]
