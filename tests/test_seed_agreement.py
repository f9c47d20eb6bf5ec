"""Issue 21, 'Done when', on the Shuttle: the default optimisation at margins 0.85 and 1.0 keeps every
cue (K >= 1/2 K_start per axis), ends ``converged`` by its criterion (not the generation cap), and
seeds 0, 1, 2 agree within 0.5 % of E_MC.  Six full searches: slow."""

from __future__ import annotations

import pytest

import motioncore as mc

pytestmark = pytest.mark.slow

VMS = mc.load_simulator("vms")
SPREAD = 0.005  # the agreement target


@pytest.fixture(scope="module")
def shuttle() -> tuple[mc.Trajectory, mc.ParameterSet]:
    return (mc.read_trajectory("sample_trajectories/shuttle_approach_landing.csv"),
            mc.load_parameter_set("sample_trajectories/shuttle_standard.json"))


@pytest.mark.parametrize("margin", [0.85, 1.0])
def test_seeds_agree_keep_every_cue_and_converge(shuttle: tuple[mc.Trajectory, mc.ParameterSet],
                                                 margin: float) -> None:
    traj, start = shuttle
    runs = [mc.optimize(traj, VMS, start=start, margin=margin, seed=s) for s in (0, 1, 2)]
    for r in runs:
        assert r.feasible and r.status == "converged", (r.seed, r.status, r.message)
        assert r.convergence["global_stop"] in ("stalled", "collapsed")
        assert r.rules["keep_cues"]["active"] and not r.rules["keep_cues"].get("relaxed", False)
        assert r.cues_lost == ()
        for a, c in r.cues.items():  # K >= cue_floor x K_start, to the rule's own 1e-9 slack
            assert c["k"] >= 0.5 * c["k_start"] * (1 - 1e-9), (r.seed, a, c)
        assert max(r.metrics.travel.values()) <= margin + 1e-9
        assert max(r.metrics.travel_tail.values()) <= margin + 1e-9
        assert r.metrics.emc < r.start_metrics.emc
    emcs = [r.metrics.emc for r in runs]
    assert (max(emcs) - min(emcs)) / min(emcs) <= SPREAD, emcs
