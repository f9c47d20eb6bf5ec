"""Parameter sets (six gains G and six washout frequencies Omega) and simulator configs.

JSON forms follow product spec section 4.  Field names carry their units; values are SI.
Parsing is strict: an unknown key, a missing key or a value out of range raises
``ValueError`` naming the field and the bound (no silent fallbacks).

The package's private modules, by concept (import from ``motioncore.params``, not from them):
``_common`` (checked numbers, vectors and keys; the E_MC weights), ``_set`` (:class:`ParameterSet`)
and ``_simulator`` (:class:`Simulator`, its limits, tilt channel, actuators and hexapod geometry;
the shipped simulators).
"""

from __future__ import annotations

from ..hexapod import HexapodGeometry
from ._common import (
    DEFAULT_WEIGHTS,
    LIMITER_MODES,
    FloatArray,
    parse_weights,
)
from ._set import PARAMS_SCHEMA_VERSION, TILT_TUNABLE, ParameterSet, load_parameter_set
from ._simulator import (
    ActuatorAxis,
    AxisLimits,
    BaseModel,
    Simulator,
    TiltChannel,
    load_simulator,
    shipped_simulators,
)

__all__ = [
    "ParameterSet",
    "AxisLimits",
    "TiltChannel",
    "Simulator",
    "HexapodGeometry",
    "BaseModel",
    "ActuatorAxis",
    "DEFAULT_WEIGHTS",
    "LIMITER_MODES",
    "load_parameter_set",
    "load_simulator",
    "parse_weights",
    "shipped_simulators",
    "PARAMS_SCHEMA_VERSION",
    "TILT_TUNABLE",
    "FloatArray",
]
