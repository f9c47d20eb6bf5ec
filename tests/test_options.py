"""OptimizeOptions (issue 22 item 1): one frozen, validated options object, to_dict / from_dict."""

from __future__ import annotations

import dataclasses
import json

import pytest

import motioncore as mc
from motioncore.options import OptimizeOptions


def test_defaults_are_the_documented_ones() -> None:
    o = OptimizeOptions()
    assert (o.margin, o.seed, o.method, o.keep_cues, o.cue_floor) == (1.0, 0, "global", True, 0.5)
    assert o.no_worse is None and o.min_fidelity == () and o.objective == "emc" and o.robust == "mean"


def test_frozen() -> None:
    with pytest.raises(dataclasses.FrozenInstanceError):
        OptimizeOptions().margin = 0.5  # type: ignore[misc]


def test_round_trip_through_json_keeps_every_field() -> None:
    o = OptimizeOptions(margin=0.85, seed=3, method="local", population=24, generations=50, tol=1e-3,
                        stall_generations=7, polish=False, polish_starts=2, tune_tilt=False,
                        tune_initial_position=True, no_worse=("surge", "heave"), no_worse_tolerance=0.05,
                        min_fidelity={"pitch": "high", "surge": "medium"}, objective="perceived",
                        keep_cues=False, cue_floor=0.3, robust="cvar", cvar_level=0.6,
                        perception="telban_cardullo")
    d = json.loads(json.dumps(o.to_dict()))
    assert d["perception"]["otolith_model"] == "telban_cardullo"
    assert d["no_worse"] == ["surge", "heave"] and d["min_fidelity"] == {"surge": "medium", "pitch": "high"}
    back = OptimizeOptions.from_dict(d)
    assert back == o
    for f in dataclasses.fields(OptimizeOptions):  # every field non-default above: none falls back silently
        assert getattr(back, f.name) != getattr(OptimizeOptions(), f.name), f.name


@pytest.mark.parametrize("field,value,needle", [
    ("margin", 0.0, "margin must be in (0, 1]"),
    ("margin", 1.2, "margin must be in (0, 1]"),
    ("margin", float("nan"), "margin must be a finite number"),
    ("seed", -1, "seed must be an integer"),
    ("seed", 1.5, "seed must be an integer"),
    ("method", "newton", "method must be one of"),
    ("population", 4, "population must be an integer in [8, 400]"),
    ("generations", 0, "generations must be an integer"),
    ("tol", 0.0, "tol must be in (0, 0.1]"),
    ("stall_generations", 1, "stall_generations must be an integer"),
    ("polish", "yes", "polish must be true or false"),
    ("keep_cues", 1, "keep_cues must be true or false"),
    ("cue_floor", 0.0, "cue_floor must be in (0, 1]"),
    ("cue_floor", 1.5, "cue_floor must be in (0, 1]"),
    ("no_worse", ["warp"], "no_worse: unknown axis 'warp'"),
    ("no_worse", "surge", "no_worse must be null, true, false or a list"),
    ("no_worse_tolerance", -0.1, "no_worse_tolerance must be in [0, 10]"),
    ("min_fidelity", {"warp": "high"}, "min_fidelity: unknown axis 'warp'"),
    ("min_fidelity", {"surge": "ultra"}, "min_fidelity.surge must be one of"),
    ("objective", "comfort", "objective must be one of"),
    ("robust", "median", "robust must be one of"),
    ("cvar_level", 1.0, "cvar_level must be in (0, 1)"),
    ("perception", "otto", "perception must be an otolith model name"),
    ("perception", {"weber_fraction": 2.0}, "perception: perception.weber_fraction"),
    ("perception", {"vestibule": 1}, "perception: perception: unknown key(s) ['vestibule']"),
    ("perception", 3, "perception must be null, an otolith model name"),
])
def test_a_bad_value_names_its_field(field: str, value: object, needle: str) -> None:
    with pytest.raises(ValueError) as e:
        OptimizeOptions(**{field: value})  # type: ignore[arg-type]
    assert needle in str(e.value)
    with pytest.raises(ValueError) as e2:  # the same through from_dict (the worker's path)
        OptimizeOptions.from_dict({field: value})
    assert needle in str(e2.value)


def test_unknown_names_are_refused_by_name() -> None:
    with pytest.raises(ValueError, match="unknown option.*'extended'"):
        OptimizeOptions.from_dict({"extended": True})
    with pytest.raises(ValueError, match="unknown option.*'extended'"):
        OptimizeOptions().replace(extended=True)
    tr = mc.Trajectory.__new__(mc.Trajectory)  # never reached: the options are checked first
    with pytest.raises(ValueError, match="unknown option.*'extended'"):
        mc.optimize(tr, mc.load_simulator("vms"), extended=False)


def test_keywords_override_the_options_object() -> None:
    """optimize(options=o, seed=2): the keyword wins, the rest of o stays (the result records both)."""
    from motioncore.signals import double_pulse_trajectory

    tr = double_pulse_trajectory("surge", duration_s=6.0)
    o = OptimizeOptions(cue_floor=0.7, population=8, generations=2, polish=False, tune_tilt=False)
    r = mc.optimize(tr, mc.load_simulator("vms"), options=o, seed=2)
    assert r.seed == 2 and r.options["seed"] == 2 and r.options["cue_floor"] == 0.7
    assert r.rules["keep_cues"]["cue_floor"] == 0.7


def test_the_perception_model_reaches_the_perceived_objective() -> None:
    """OptimizeOptions.perception is what the perceived objective senses with: the same search (seed,
    a tiny budget) under the two otolith models finds different objective values; JobCreate's
    otolith_model builds the same options."""
    from motioncore.signals import double_pulse_trajectory
    from server.models import JobCreate

    tr = double_pulse_trajectory("surge", duration_s=8.0)
    kw = dict(objective="perceived", population=8, generations=2, polish=False, tune_tilt=False, seed=1)
    a = mc.optimize(tr, mc.load_simulator("vms"), **kw)
    b = mc.optimize(tr, mc.load_simulator("vms"), perception="telban_cardullo", **kw)
    assert a.rules["perception"] == "young_meiry" and b.rules["perception"] == "telban_cardullo"
    # the start set's perceived error under each model (the history's first best): different models
    assert abs(a.history[0]["best_emc"] - b.history[0]["best_emc"]) > 1e-3 * abs(a.history[0]["best_emc"])
    assert b.options["perception"]["otolith_model"] == "telban_cardullo"
    job = JobCreate(trajectory="t", objective="perceived", otolith_model="telban_cardullo")
    assert job.optimize_options().perception_config.otolith_model == "telban_cardullo"
    assert JobCreate(trajectory="t").optimize_options().perception is None
