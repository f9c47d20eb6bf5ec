"""The optimiser's options: one frozen, validated object for :func:`motioncore.optimize`, the margin
sweep (:func:`motioncore.tradeoff.tradeoff`), robust tuning over a family and batch tuning
(:func:`motioncore.distributed.optimize_many`).

The defaults live here and nowhere else: the CLI builds an :class:`OptimizeOptions` from its
arguments, the jobs API (``JobCreate``) from the request JSON, and a job's worker receives
``options.to_dict()`` and rebuilds it with :meth:`OptimizeOptions.from_dict`.  Every bad value
raises ``ValueError`` naming the field and what it accepts.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, fields, replace
from typing import TYPE_CHECKING, Any

from .units import AXES

if TYPE_CHECKING:
    from .perception import PerceptionConfig

__all__ = ["OptimizeOptions", "METHODS", "OBJECTIVES", "ROBUST_MODES", "FIDELITY_LEVELS"]

METHODS = ("global", "local")
OBJECTIVES = ("emc", "perceived")
ROBUST_MODES = ("mean", "worst", "cvar")
FIDELITY_LEVELS = ("high", "medium", "low")


def _num(name: str, v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ValueError(f"{name} must be a finite number, got {v!r}")
    return float(v)


def _int(name: str, v: Any, lo: int, hi: int) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or not (lo <= v <= hi):
        raise ValueError(f"{name} must be an integer in [{lo}, {hi}], got {v!r}")
    return int(v)


def _flag(name: str, v: Any) -> bool:
    if not isinstance(v, bool):
        raise ValueError(f"{name} must be true or false, got {v!r}")
    return v


@dataclass(frozen=True)
class OptimizeOptions:
    """What an optimisation searches, under which rules, and when it stops (docs/optimizer.md).

    margin : fraction of each travel limit allowed, in (0, 1] (1.0 the paper, 0.85 in practice)
    seed : random seed, 0..2^31-1 (same seed, same answer)
    method : "global" (differential evolution to convergence, then a polish) or "local"
        (trust-constr from the start set, the paper's kind of method)
    population : DE population, 8..400
    generations : the DE's generation cap, 1..5000.  The search stops by its convergence
        criterion (``tol``, ``stall_generations``) well before it on the shipped samples; a run
        that reaches it ends with status ``max_iterations``
    tol : relative convergence tolerance of the DE, in (0, 0.1]: it stops when the best feasible
        E_MC has improved by no more than ``tol`` x |E_MC| over the last ``stall_generations``
        generations, or when the feasible population's E_MC spread is within ``tol`` x |E_MC|
    stall_generations : k of the criterion above, 2..500
    polish : after the DE, polish the best distinct candidates locally (SLSQP to KKT tolerance,
        then a compass search) and keep the best
    polish_starts : how many distinct candidates of the final population are polished, 1..16
    tune_tilt : also tune each horizontal axis' residual-tilt low-pass frequency and maximum tilt
    tune_initial_position : also tune the cab's initial position per translational axis
    no_worse : the per-axis rule "RMS no worse than the start set": None = on when the start set
        is feasible at ``margin`` (default), True / False = on / off, or a tuple of axis names
    no_worse_tolerance : each axis' RMS may reach (1 + this) x the start set's, in [0, 10]
    min_fidelity : per axis the least fidelity class of its (G, Omega) point, e.g. {"surge": "medium"}
    objective : "emc" (the paper's E_MC) or "perceived" (motioncore.perception)
    keep_cues : per axis, the result's Sinacori gain K = |H(j1)| is at least ``cue_floor`` x the
        start set's K (on by default; the start set always meets it)
    cue_floor : in (0, 1], default 0.5
    robust, cvar_level : how a family's members combine ("mean", "worst", "cvar"; the CVaR level
        in (0, 1)); ignored for one trajectory
    perception : the vestibular models of ``objective="perceived"`` (motioncore.perception): None (the
        default, :data:`~motioncore.perception.DEFAULT_PERCEPTION`, Young-Meiry otolith), an otolith
        model's name (``"young_meiry"``, ``"telban_cardullo"``), a JSON object as
        :meth:`PerceptionConfig.from_dict` reads it, or a :class:`PerceptionConfig`.  Stored as a
        ``PerceptionConfig`` (None stays None); ``to_dict`` writes its JSON form.  Ignored for "emc"
    """

    margin: float = 1.0
    seed: int = 0
    method: str = "global"
    population: int = 40
    generations: int = 400
    tol: float = 1e-4
    stall_generations: int = 20
    polish: bool = True
    polish_starts: int = 3
    tune_tilt: bool = True
    tune_initial_position: bool = False
    no_worse: bool | tuple[str, ...] | None = None
    no_worse_tolerance: float = 0.0
    min_fidelity: tuple[tuple[str, str], ...] | Mapping[str, str] = ()  # a tuple of pairs once built
    objective: str = "emc"
    keep_cues: bool = True
    cue_floor: float = 0.5
    robust: str = "mean"
    cvar_level: float = 0.8
    perception: PerceptionConfig | str | Mapping[str, Any] | None = None

    def __post_init__(self) -> None:
        m = _num("margin", self.margin)
        if not (0 < m <= 1.0):
            raise ValueError(f"margin must be in (0, 1] (a fraction of each travel limit), got {self.margin!r}")
        set_ = object.__setattr__
        set_(self, "margin", m)
        set_(self, "seed", _int("seed", self.seed, 0, 2**31 - 1))
        if self.method not in METHODS:
            raise ValueError(f"method must be one of {METHODS}, got {self.method!r}")
        set_(self, "population", _int("population", self.population, 8, 400))
        set_(self, "generations", _int("generations", self.generations, 1, 5000))
        tol = _num("tol", self.tol)
        if not (0 < tol <= 0.1):
            raise ValueError(f"tol must be in (0, 0.1] (a relative E_MC change), got {self.tol!r}")
        set_(self, "tol", tol)
        set_(self, "stall_generations", _int("stall_generations", self.stall_generations, 2, 500))
        set_(self, "polish_starts", _int("polish_starts", self.polish_starts, 1, 16))
        for name in ("polish", "tune_tilt", "tune_initial_position", "keep_cues"):
            _flag(name, getattr(self, name))
        nw = self.no_worse
        if nw is not None and not isinstance(nw, bool):
            if isinstance(nw, str) or not isinstance(nw, Sequence):
                raise ValueError(f"no_worse must be null, true, false or a list of axis names, got {nw!r}")
            axes = tuple(str(a) for a in nw)
            for a in axes:
                if a not in AXES:
                    raise ValueError(f"no_worse: unknown axis {a!r}; axes are {', '.join(AXES)}")
            set_(self, "no_worse", axes)
        t = _num("no_worse_tolerance", self.no_worse_tolerance)
        if not (0 <= t <= 10):
            raise ValueError(f"no_worse_tolerance must be in [0, 10], got {self.no_worse_tolerance!r}")
        set_(self, "no_worse_tolerance", t)
        mf = self.min_fidelity
        items = mf.items() if isinstance(mf, Mapping) else mf
        levels: dict[str, str] = {}
        for pair in items:
            if not (isinstance(pair, (tuple, list)) and len(pair) == 2):
                raise ValueError(f"min_fidelity must map axis names to levels, got {mf!r}")
            a, lev = pair
            if a not in AXES:
                raise ValueError(f"min_fidelity: unknown axis {a!r}; axes are {', '.join(AXES)}")
            if lev not in FIDELITY_LEVELS:
                raise ValueError(f"min_fidelity.{a} must be one of {FIDELITY_LEVELS}, got {lev!r}")
            levels[str(a)] = str(lev)
        set_(self, "min_fidelity", tuple(sorted(levels.items(), key=lambda kv: AXES.index(kv[0]))))
        if self.objective not in OBJECTIVES:
            raise ValueError(f"objective must be one of {OBJECTIVES}, got {self.objective!r}")
        cf = _num("cue_floor", self.cue_floor)
        if not (0 < cf <= 1):
            raise ValueError(f"cue_floor must be in (0, 1] (a fraction of the start set's Sinacori gain K), "
                             f"got {self.cue_floor!r}")
        set_(self, "cue_floor", cf)
        if self.robust not in ROBUST_MODES:
            raise ValueError(f"robust must be one of {ROBUST_MODES}, got {self.robust!r}")
        cv = _num("cvar_level", self.cvar_level)
        if not (0 < cv < 1):
            raise ValueError(f"cvar_level must be in (0, 1) (e.g. 0.8: the mean of the worst 20 %), "
                             f"got {self.cvar_level!r}")
        set_(self, "cvar_level", cv)
        set_(self, "perception", _perception_of(self.perception))

    @property
    def perception_config(self) -> PerceptionConfig:
        """The perception configuration in force (the default when ``perception`` is None)."""
        from .perception import DEFAULT_PERCEPTION, PerceptionConfig

        return self.perception if isinstance(self.perception, PerceptionConfig) else DEFAULT_PERCEPTION

    @property
    def min_fidelity_map(self) -> dict[str, str]:
        return dict(self.min_fidelity)

    def replace(self, **changes: Any) -> OptimizeOptions:
        """A copy with ``changes`` (validated); an unknown name is a ValueError naming it."""
        known = {f.name for f in fields(self)}
        bad = sorted(set(changes) - known)
        if bad:
            raise ValueError(f"unknown option(s) {bad}; the options are {sorted(known)}")
        return replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """JSON form (a job's payload, the result's ``options``): every field, lists for tuples."""
        d = asdict(self)
        d["min_fidelity"] = dict(self.min_fidelity)
        if isinstance(self.no_worse, tuple):
            d["no_worse"] = list(self.no_worse)
        d["perception"] = None if self.perception is None else self.perception_config.to_dict()
        return d

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> OptimizeOptions:
        """The inverse of :meth:`to_dict`; missing fields take their defaults, unknown ones are refused."""
        if not isinstance(d, Mapping):
            raise ValueError(f"options must be a JSON object, got {type(d).__name__}")
        return cls().replace(**dict(d))


def _perception_of(v: Any) -> PerceptionConfig | None:
    """``OptimizeOptions.perception`` validated: None, or a :class:`PerceptionConfig` (from a model
    name, a JSON object or itself); a clear ValueError otherwise."""
    from .perception import OTOLITH_MODELS, PerceptionConfig

    if v is None or isinstance(v, PerceptionConfig):
        return v
    if isinstance(v, str):
        key = v.replace("-", "_")
        if key not in OTOLITH_MODELS:
            raise ValueError(f"perception must be an otolith model name, one of {sorted(OTOLITH_MODELS)}, "
                             f"or a perception object, got {v!r}")
        return PerceptionConfig().with_otolith(key)
    if isinstance(v, Mapping):
        try:
            return PerceptionConfig.from_dict(v)
        except (TypeError, ValueError) as e:
            raise ValueError(f"perception: {e}") from None
    raise ValueError(f"perception must be null, an otolith model name ({sorted(OTOLITH_MODELS)}) or an object, "
                     f"got {type(v).__name__}")
