"""Pydantic models of the HTTP API, one per role (request bodies, public responses).

Values are SI; names carry units where a value has one.  Parameter sets and simulators are
validated by the core (:mod:`motioncore.params`), whose ``ValueError`` message becomes the 422
detail, so the API and the CLI report the same wording.
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

from pydantic import (
    AfterValidator,
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    PlainSerializer,
    StrictBool,
)

from motioncore.options import OptimizeOptions

from .errors import name_problem

__all__ = [
    "Health",
    "TrajectoryPublic",
    "TrajectoryDetail",
    "AxisParams",
    "ParameterSetBody",
    "DocPublic",
    "DriveRequest",
    "JobCreate",
    "GroupMemberIn",
    "GroupBody",
    "GroupPublic",
    "GroupEvaluate",
    "JobPublic",
    "ViewerInfo",
    "ViewerScene",
    "ViewerTime",
    "ViewerState",
    "Created",
]

AXIS_NAMES = ("surge", "sway", "heave", "roll", "pitch", "yaw")


def _not_nan(v: Any) -> Any:
    if isinstance(v, float) and math.isnan(v):
        raise ValueError("not a number (NaN)")
    return v


def _plain_name(v: str) -> str:
    why = name_problem(v)
    if why is not None:
        raise ValueError(f"{v[:60]!r} {why} (fix: plain text only)")
    return v


def shown_figure(v: float) -> float:
    return float(f"{v:.10g}") if math.isfinite(v) else v


Figure = Annotated[float, PlainSerializer(shown_figure, return_type=float)]
"""A measured float answered to 10 significant digits: a duration or rate computed from samples
(``852.7000000001939`` s, ``9.999999999997726`` Hz) reads ``852.7`` and ``10.0``; what is stored keeps
every digit."""
Number = Annotated[float, BeforeValidator(_not_nan)]
"""A float whose NaN is refused as "not a number" before any bound is checked."""
Name = Annotated[str, AfterValidator(_plain_name)]
"""A stored object's name: no control, line-separator or bidirectional-control characters."""
Ref = str | dict[str, Any]
"""A stored id (``"standard"``), ``{"id": "standard"}`` or a full object."""


class Health(BaseModel):
    status: Literal["ok"] = "ok"
    version: str
    trajectories: int
    jobs_ready: bool = Field(default=False, description="the job workers are started and warm (numba caches "
                                                         "loaded): an optimisation starts at once")
    dask_scheduler: bool = Field(default=False, description="a Dask scheduler is configured (--dask-scheduler): "
                                                            "group optimise jobs evaluate their members there")


class TrajectoryPublic(BaseModel):
    id: str
    name: str
    filename: str
    created: float
    duration_s: Figure
    rate_hz: Figure
    n: int
    channels: list[str]
    warnings: list[str]


class TrajectoryDetail(TrajectoryPublic):
    series: dict[str, list[float]] = Field(
        description="time [s]; surge, sway [m/s^2]; heave_plus_g [m/s^2, 0 at rest]; roll, pitch, yaw [rad/s^2]")
    units: dict[str, str]


class AxisParams(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True)  # "0.5" and true refused, as the core does
    gain: float = Field(description="attenuation gain G (0 < G <= 1)")
    washout: float = Field(description="washout frequency Omega, rad/s")


class ParameterSetBody(BaseModel):
    """Product spec section 4 parameter set (optionally with tilt, initial position, and an
    optimiser's schema_version and provenance).  Strict, as the core's reader and ``/api/drive``
    are: a number given as a string or a boolean is refused, not converted."""

    model_config = ConfigDict(extra="forbid", strict=True, json_schema_extra={"example": {
        "name": "standard",
        "axes": {a: {"gain": 0.6, "washout": 0.5} for a in AXIS_NAMES},
        "notes": "free text"}})
    name: Name = Field(default="parameters", max_length=200)
    axes: dict[str, AxisParams]
    notes: str = Field(default="", max_length=10_000)
    allow_gain_above_one: bool = False
    tilt: dict[str, dict[str, float]] | None = Field(
        default=None, description='residual tilt over the simulator\'s: {"surge": {"lowpass_omega_rad_s": 1.2, '
                                  '"max_tilt_rad": 0.2}, "sway": {...}}')
    initial_position_m: dict[str, float] | list[float] | None = Field(
        default=None, description='cab start position, m: {"surge": 0, "sway": 0, "heave": 0}')
    schema_version: int | None = Field(default=None, description="an optimiser's output: its schema version")
    provenance: dict[str, Any] | None = Field(
        default=None, description="an optimiser's output: command, seed, version, trajectory hash, simulator")

    def core_dict(self) -> dict[str, Any]:
        """The part the core validates (``ParameterSet.from_dict``)."""
        d = self.model_dump(exclude={"schema_version", "provenance"})
        if not d["allow_gain_above_one"]:
            d.pop("allow_gain_above_one")
        for k in ("tilt", "initial_position_m"):
            if d[k] is None:
                d.pop(k)
        return d

    def meta(self) -> dict[str, Any]:
        """schema_version / provenance, kept next to the set when given."""
        return {k: v for k, v in (("schema_version", self.schema_version), ("provenance", self.provenance))
                if v is not None}


class DocPublic(BaseModel):
    """A stored parameter set or simulator: its id plus its section 4 JSON in ``body``."""

    id: str
    name: str
    origin: str = Field(description="seed | builtin | user | optimizer")
    created: float
    updated: float
    body: dict[str, Any]


class Created(BaseModel):
    id: str
    name: str
    body: dict[str, Any]


class DriveRequest(BaseModel):
    model_config = ConfigDict(extra="forbid")
    trajectory: str
    params: Ref
    compare: Ref | None = None
    simulator: Ref | None = "vms"
    weights: dict[str, Number] | None = None
    margin: Number = Field(default=1.0, gt=0.0, le=1.0)
    max_points: int = Field(default=1500, ge=10, le=200_000)
    otolith_model: Literal["young_meiry", "telban_cardullo"] = Field(
        default="young_meiry", description="otolith model of the perceived error (docs/perception.md)")


class GroupMemberIn(BaseModel):
    model_config = ConfigDict(extra="forbid")
    trajectory: str = Field(max_length=200, description="a stored trajectory's id")
    held_out: StrictBool = Field(default=False, description="reported after tuning, never tuned on")
    weight: Number = Field(default=1.0, gt=0.0, le=1e6, description="weight in the robust mean of the members' E_MC")


class GroupBody(BaseModel):
    """A trajectory group: a unique name, a description and its ordered members."""

    model_config = ConfigDict(extra="forbid", json_schema_extra={"example": {
        "name": "approach, five pilots", "description": "the same approach flown five times",
        "members": [{"trajectory": "approach-1"}, {"trajectory": "approach-2"},
                    {"trajectory": "approach-3", "held_out": True}]}})
    name: Name = Field(max_length=200)
    description: str = Field(default="", max_length=10_000)
    members: list[GroupMemberIn] = Field(description="at least one, not all held out; a trajectory once")


class GroupMemberPublic(BaseModel):
    trajectory: str
    name: str
    filename: str
    held_out: bool
    weight: float
    duration_s: Figure
    rate_hz: Figure
    n: int


class GroupPublic(BaseModel):
    id: str
    name: str
    description: str
    origin: str = Field(description="seed (a shipped family) | user")
    created: float
    updated: float
    members: list[GroupMemberPublic]
    n_tuning: int
    n_held_out: int


class GroupEvaluate(BaseModel):
    model_config = ConfigDict(extra="forbid")
    params: Ref
    simulator: Ref | None = "vms"
    weights: dict[str, Number] | None = None
    margin: Number = Field(default=1.0, gt=0.0, le=1.0)


AxisName = Literal["surge", "sway", "heave", "roll", "pitch", "yaw"]
FidelityLevel = Literal["high", "medium", "low"]


_OPT = OptimizeOptions()
"""The optimiser's defaults (motioncore.options, the one place they are declared)."""


class JobCreate(BaseModel):
    """A job request.  Its optimiser fields build a :class:`motioncore.options.OptimizeOptions`
    (:meth:`optimize_options`), whose ``to_dict()`` the worker receives unchanged."""

    model_config = ConfigDict(extra="forbid")
    kind: str = Field(default="optimize", description="'optimize' (one optimisation) or 'tradeoff' (the optimum at "
                                                       "a sweep of travel margins, motioncore.tradeoff)")
    trajectory: str | None = Field(default=None, description="a trajectory id (give this or group)")
    group: str | None = Field(default=None, description="optimize only: a group id, one set tuned for its members "
                                                        "(robust); its held-out members are reported under "
                                                        "result.held_out")
    robust: Literal["mean", "worst", "cvar"] = Field(
        default="mean", description="group only: minimise the weighted mean of the members' E_MC, the worst, "
                                         "or the CVaR (mean of the worst 1 - cvar_level fraction of members)")
    cvar_level: Number = Field(default=_OPT.cvar_level, gt=0.0, lt=1.0, description="group only: the CVaR level")
    start: Ref | None = None
    simulator: Ref | None = "vms"
    weights: dict[str, Number] | None = None
    margin: Number = Field(default=_OPT.margin, gt=0.0, le=1.0)
    seed: int = Field(default=_OPT.seed, ge=0, le=2**31 - 1)
    method: Literal["global", "local"] = Field(
        default="global", description="global: differential evolution to convergence + polish; local: trust-constr "
                                      "from the start set")
    per_axis: bool = Field(
        default=True, description="the per-axis rule 'no axis worse than the start set' as the core decides by "
                                  "default (on when the start set is feasible); false turns it off")
    per_axis_tolerance: Number = Field(default=_OPT.no_worse_tolerance, ge=0.0, le=10.0,
                                      description="each axis' RMS may reach (1 + this) x the start set's")
    min_fidelity: dict[AxisName, FidelityLevel] | None = Field(
        default=None, description="least fidelity class per axis, e.g. {\"surge\": \"medium\"}")
    tune_tilt: bool = Field(default=_OPT.tune_tilt, description="also tune the residual tilt (low-pass, max tilt) "
                                                                "per horizontal axis")
    tune_initial_position: bool = Field(default=_OPT.tune_initial_position,
                                        description="also tune the cab's initial position")
    keep_cues: bool = Field(default=_OPT.keep_cues,
                            description="keep every cue: per axis the result's Sinacori gain K = |H(j1)| is at least "
                                        "cue_floor x the start set's (on by default); off, the result still lists "
                                        "the axes below it in cues_lost")
    cue_floor: Number = Field(default=_OPT.cue_floor, gt=0.0, le=1.0,
                             description="the keep_cues floor, a fraction of the start set's K per axis")
    name: str | None = Field(default=None, max_length=200, description="name of the saved result parameter set")
    objective: Literal["emc", "perceived"] = Field(
        default="emc", description="what is minimised: emc (the paper's E_MC) or perceived (the same form on what the "
                                   "otolith and canal models sense); the constraints are the same")
    otolith_model: Literal["young_meiry", "telban_cardullo"] | None = Field(
        default=None, description="objective perceived: the otolith model (docs/perception.md; default young_meiry)")
    margins: list[float] | str | None = Field(
        default=None, description="tradeoff jobs: the travel margins, a list of fractions or start:stop:step "
                                  "(stop included), e.g. \"0.6:1.0:0.05\" (the default)")
    duration_s: Number | None = Field(default=None, ge=0.0, le=600.0, description="test jobs only")

    def optimize_options(self) -> OptimizeOptions:
        """The request's :class:`OptimizeOptions` (a value the core refuses raises ValueError naming it)."""
        return OptimizeOptions(
            margin=self.margin, seed=self.seed, method=self.method,
            no_worse=None if self.per_axis else False, no_worse_tolerance=self.per_axis_tolerance,
            min_fidelity={str(a): str(v) for a, v in (self.min_fidelity or {}).items()}, tune_tilt=self.tune_tilt,
            tune_initial_position=self.tune_initial_position, objective=self.objective,
            keep_cues=self.keep_cues, cue_floor=self.cue_floor, robust=self.robust, cvar_level=self.cvar_level,
            perception=self.otolith_model)


class JobPublic(BaseModel):
    id: str
    kind: str
    status: Literal["queued", "running", "done", "failed", "cancelled", "interrupted"]
    request: dict[str, Any]
    progress: dict[str, Any]
    result: dict[str, Any] | None
    error: str | None
    created: float
    updated: float


class ViewerInfo(BaseModel):
    url: str | None
    port: int | None
    direct_url: str | None = None
    enabled: bool


class ViewerScene(BaseModel):
    model_config = ConfigDict(extra="forbid")
    trajectory: str
    params: Ref
    simulator: Ref | None = "vms"


class ViewerTime(BaseModel):
    model_config = ConfigDict(extra="forbid")
    t: float = Field(ge=0.0)


class ViewerScene3D(BaseModel):
    """What the 3D view draws now (docs/api.md, '3D viewer')."""

    simulator: str
    envelope: str              # "box" (± position limits) | "hexapod" (reachable workspace)
    envelope_segments: int
    legs: bool                 # the six legs are drawn
    seq: int                   # the scene request it came from (0: the start-up scene)


class ViewerState(BaseModel):
    t: float
    playing: bool
    duration: float
    loaded: bool = False
    trajectory: str | None = None
    params: str | None = None
    simulator: str | None = None
    scene: ViewerScene3D | None = None
    live_poses: int = Field(default=0, description="cab moves to a live session's pose so far (the Live tab)")
