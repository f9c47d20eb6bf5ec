"""Pydantic models of the HTTP API, one per role (request bodies, public responses).

Values are SI; names carry units where a value has one.  Parameter sets and simulators are
validated by the core (:mod:`motioncore.params`), whose ``ValueError`` message becomes the 422
detail, so the API and the CLI report the same wording.
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

__all__ = [
    "Health",
    "TrajectoryPublic",
    "TrajectoryDetail",
    "AxisParams",
    "ParameterSetBody",
    "DocPublic",
    "DriveRequest",
    "JobCreate",
    "JobPublic",
    "ViewerInfo",
    "ViewerScene",
    "ViewerTime",
    "ViewerState",
    "Created",
]

AXIS_NAMES = ("surge", "sway", "heave", "roll", "pitch", "yaw")
Ref = str | dict[str, Any]
"""A stored id (``"standard"``), ``{"id": "standard"}`` or a full object."""


class Health(BaseModel):
    status: Literal["ok"] = "ok"
    version: str
    trajectories: int


class TrajectoryPublic(BaseModel):
    id: str
    name: str
    filename: str
    created: float
    duration_s: float
    rate_hz: float
    n: int
    channels: list[str]
    warnings: list[str]


class TrajectoryDetail(TrajectoryPublic):
    series: dict[str, list[float]] = Field(
        description="time [s]; surge, sway [m/s^2]; heave_plus_g [m/s^2, 0 at rest]; roll, pitch, yaw [rad/s^2]")
    units: dict[str, str]


class AxisParams(BaseModel):
    model_config = ConfigDict(extra="forbid")
    gain: float = Field(description="attenuation gain G (0 < G <= 1)")
    washout: float = Field(description="washout frequency Omega, rad/s")


class ParameterSetBody(BaseModel):
    """Product spec section 4 parameter set."""

    model_config = ConfigDict(extra="forbid", json_schema_extra={"example": {
        "name": "standard",
        "axes": {a: {"gain": 0.6, "washout": 0.5} for a in AXIS_NAMES},
        "notes": "free text"}})
    name: str = Field(default="parameters", max_length=200)
    axes: dict[str, AxisParams]
    notes: str = Field(default="", max_length=10_000)
    allow_gain_above_one: bool = False

    def core_dict(self) -> dict[str, Any]:
        d = self.model_dump()
        if not d["allow_gain_above_one"]:
            d.pop("allow_gain_above_one")
        return d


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
    weights: dict[str, float] | None = None
    margin: float = Field(default=1.0, gt=0.0, le=1.0)
    max_points: int = Field(default=1500, ge=10, le=200_000)


class JobCreate(BaseModel):
    model_config = ConfigDict(extra="forbid")
    kind: str = Field(default="optimize", description="'optimize'")
    trajectory: str | None = None
    start: Ref | None = None
    simulator: Ref | None = "vms"
    weights: dict[str, float] | None = None
    margin: float = Field(default=1.0, gt=0.0, le=1.0)
    seed: int = Field(default=0, ge=0, le=2**31 - 1)
    extended: bool = False
    name: str | None = Field(default=None, max_length=200, description="name of the saved result parameter set")
    duration_s: float | None = Field(default=None, ge=0.0, le=600.0, description="test jobs only")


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


class ViewerState(BaseModel):
    t: float
    playing: bool
    duration: float
    loaded: bool = False
