"""Hexapod geometry as configuration, inverse/forward kinematics, workspace (docs/hexapod.md)."""

from __future__ import annotations

import copy
import json
import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import motioncore as mc
from motioncore import hexapod as hx

D = math.pi / 180
HEX = mc.load_simulator("hexapod")
FFS = mc.load_simulator("hexapod-ffs")
GEO = HEX.hexapod
assert GEO is not None


def generic(cor: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> hx.HexapodGeometry:
    """Domain section 9.3's generic geometry (r_B 1.6, r_P 1.2, pairs 20 / 100 deg, h0 2.0, +-0.2 m)."""
    c = (0.0, 120 * D, 240 * D)
    b = hx.pair_layout(1.6, 20 * D, c)
    p = hx.pair_layout(1.2, 100 * D, c)
    l0 = float(np.linalg.norm(np.array([0, 0, -2.0]) + p[0] - b[0]))
    return hx.HexapodGeometry(b, p, np.array([0.0, 0.0, -2.0]), (l0 - 0.2, l0 + 0.2), 0.5, 5.0,
                              np.array([0.0, 0.0, -1.0]), np.array(cor))


# ---------------------------------------------------------------------------------------------
# configuration
def test_domain_generic_geometry_reproduces_its_check_values() -> None:
    g = generic()
    assert g.neutral_lengths == pytest.approx(np.full(6, 2.249), abs=5e-4)
    e = hx.single_axis_excursions(g)   # [negative, positive]; heave negative = up (z down)
    assert e[0] == pytest.approx([0.455, 0.405], abs=2e-3)
    assert e[1] == pytest.approx([0.388, 0.388], abs=2e-3)
    assert e[2] == pytest.approx([0.223, 0.228], abs=2e-3)
    assert np.degrees(e[3]) == pytest.approx([11.2, 11.2], abs=0.1)
    assert np.degrees(e[4]) == pytest.approx([10.9, 11.0], abs=0.15)
    assert np.degrees(e[5]) == pytest.approx([18.6, 18.6], abs=0.1)
    # the coupling example: at 0.36 m of surge the pitch limit (one side) drops to 7.9 deg
    t = hx._bisect_rays(g, np.array([[0, 0, 0, 0, -1.0, 0]]), np.array([0.36, 0, 0, 0, 0, 0]), 1.0, 1.0, 1e-9)
    assert math.degrees(t[0]) == pytest.approx(7.9, abs=0.1)


def test_shipped_hexapod_reproduces_the_6dof2000e_class_within_10_percent() -> None:
    e = hx.single_axis_excursions(GEO)
    vendor = np.array([[0.241, 0.259], [0.259, 0.259], [0.178, 0.178],
                       [21 * D, 21 * D], [22 * D, 22 * D], [22 * D, 22 * D]])
    # surge +0.259/-0.241: our positive surge is forward, as the vendor's
    rel = np.abs(e - vendor) / vendor
    assert np.max(rel) <= 0.10, np.round(rel, 3)
    # the per-axis limits in the file are the geometry's single-axis excursions (smaller side), for reference
    for sim in (HEX, FFS):
        assert sim.hexapod is not None
        ex = np.min(hx.single_axis_excursions(sim.hexapod), axis=1)
        assert sim.position_limits() == pytest.approx(ex, rel=0.01)
        assert np.all(sim.position_limits() <= ex + 1e-9)
        assert sim.limiter_mode == "optimizer"


def test_to_dict_carries_the_expanded_geometry_and_round_trips() -> None:
    d = HEX.to_dict()
    h = d["hexapod"]
    assert np.array(h["base_joints_m"]).shape == (6, 3) and np.array(h["platform_joints_m"]).shape == (6, 3)
    assert h["neutral_position_m"] == [0.0, 0.0, -0.836]
    assert h["leg_length_limits_m"] == [0.938, 1.23]
    # anyone can check a leg from the published geometry
    a, b, p0 = (np.array(h[k]) for k in ("base_joints_m", "platform_joints_m", "neutral_position_m"))
    assert np.linalg.norm(p0 + b - a, axis=1) == pytest.approx(h["neutral_leg_lengths_m"], abs=1e-12)
    back = mc.Simulator.from_dict(json.loads(json.dumps(d)))
    assert back == HEX and back.hexapod == HEX.hexapod
    assert "hexapod" not in mc.load_simulator("vms").to_dict()
    # the centre of rotation and the pilot point give the drive's pilot offset
    assert FFS.pilot_offset_m == pytest.approx((0.9, -0.5, -0.6))


def _hexdict() -> dict[str, object]:
    return copy.deepcopy(HEX.to_dict())


@pytest.mark.parametrize(("edit", "message"), [
    (lambda h: h.update(leg_length_limits_m=[1.1, 1.3]), "leg 1 at the neutral pose"),
    (lambda h: h.update(leg_length_limits_m=[1.2, 1.0]), "0 < min < max"),
    (lambda h: h.update(base_joints_m=[[0.5, 0.0, 0.0]] * 6), "base_joints_m: degenerate layout, joints 1 and 2"),
    (lambda h: h.update(base_joints_m=[[0.5, 0.0]] * 6), "base_joints_m[0]"),
    (lambda h: h.update(platform_joints_m=[[0.3 * math.cos(t), 0.3 * math.sin(t), 0.0] for t in
                                            np.arange(6) * math.pi / 3],
                        base_joints_m=[[0.6 * math.cos(t), 0.6 * math.sin(t), 0.0] for t in
                                       np.arange(6) * math.pi / 3], leg_length_limits_m=[0.8, 1.0]),
     "Jacobian at the neutral pose is singular"),
    (lambda h: h.update(leg_velocity_m_s=0), "hexapod.leg_velocity_m_s must be a positive"),
    (lambda h: h.pop("leg_acceleration_m_s2"), "missing field 'leg_acceleration_m_s2'"),
    (lambda h: h.update(stroke_m=0.1), "exactly one of 'leg_length_limits_m'"),
    (lambda h: h.update(base={"radius_m": 1.0, "pair_angle_rad": 0.3}), "exactly one of 'base_joints_m'"),
    (lambda h: h.update(bogus=1), "unknown field(s) ['bogus']"),
    (lambda h: h.update(neutral_leg_lengths_m=[1, 1, 1, 1, 1, 1]), "neutral_leg_lengths_m disagrees"),
])
def test_bad_geometries_give_errors_naming_the_field(edit, message) -> None:  # type: ignore[no-untyped-def]
    d = _hexdict()
    edit(d["hexapod"])
    with pytest.raises(ValueError) as ei:
        mc.Simulator.from_dict(d)
    assert message in str(ei.value), str(ei.value)


def test_layout_form_and_stroke_shorthand_expand_to_the_same_geometry() -> None:
    text = json.loads((__import__("importlib").resources.files("motioncore") / "data" / "hexapod.sim.json")
                      .read_text())
    h = text["hexapod"]
    assert "base" in h and "platform" in h   # the shipped file uses radii + pair angles
    sim = mc.Simulator.from_dict(text)
    assert sim.hexapod == GEO
    l0 = GEO.neutral_lengths[0]
    h2 = {k: v for k, v in h.items() if k != "leg_length_limits_m"}
    h2["stroke_m"] = 0.1
    g2 = mc.Simulator.from_dict(dict(text, hexapod=h2)).hexapod
    assert g2 is not None and g2.leg_length_limits_m == pytest.approx((l0 - 0.1, l0 + 0.1))
    # pilot_offset_m given and inconsistent with the geometry is an error naming both
    with pytest.raises(ValueError, match="pilot_offset_m .* disagrees with the hexapod geometry"):
        mc.Simulator.from_dict(dict(text, pilot_offset_m=[0.0, 0.0, -0.5]))


# ---------------------------------------------------------------------------------------------
# kinematics
def _random_poses(rng: np.random.Generator, n: int) -> np.ndarray:
    return np.column_stack([rng.uniform(-0.1, 0.1, (n, 3)), rng.uniform(-0.2, 0.2, (n, 3))])


def _ik_loop(g: hx.HexapodGeometry, pose: np.ndarray) -> np.ndarray:
    """Independent IK: scipy's rotation (intrinsic z-y'-x''), centroid placed explicitly, plain loop."""
    out = np.empty((pose.shape[0], 6))
    c = g.centre_of_rotation_m
    for k, q in enumerate(pose):
        rot = Rotation.from_euler("ZYX", [q[5], q[4], q[3]]).as_matrix()
        centroid = g.neutral_position_m + c + q[:3] - rot @ c
        for i in range(6):
            out[k, i] = math.dist(centroid + rot @ g.platform_joints_m[i], g.base_joints_m[i])
    return out


@pytest.mark.parametrize("g", [GEO, generic((0.1, -0.05, -0.7)), FFS.hexapod])
def test_ik_matches_an_independent_computation(g: hx.HexapodGeometry) -> None:
    rng = np.random.default_rng(1)
    pose = _random_poses(rng, 50)
    got = hx.leg_lengths(g, pose)
    np.testing.assert_allclose(got, _ik_loop(g, pose), rtol=0, atol=1e-12)
    kin = hx.leg_kinematics(g, pose, np.zeros_like(pose), np.zeros_like(pose))
    np.testing.assert_allclose(kin.length, got, atol=0)


@pytest.mark.parametrize("g", [GEO, generic((0.1, -0.05, -0.7))])
def test_fk_inverts_ik(g: hx.HexapodGeometry) -> None:
    rng = np.random.default_rng(2)
    pose = _random_poses(rng, 40)
    back = hx.forward_kinematics(g, hx.leg_lengths(g, pose))
    np.testing.assert_allclose(back, pose, rtol=0, atol=1e-9)
    one = hx.forward_kinematics(g, hx.leg_lengths(g, pose[3])[0], guess=pose[3] * 0.9)
    np.testing.assert_allclose(one, pose[3], atol=1e-9)
    with pytest.raises(ValueError, match="did not converge|diverged|singular"):
        hx.forward_kinematics(g, np.array([0.01, 10.0, 1.0, 1.0, 1.0, 1.0]))  # breaks the triangle inequality


def test_leg_rates_and_accelerations_match_finite_differences() -> None:
    g = generic((0.1, -0.05, -0.7))
    rng = np.random.default_rng(3)
    amp = np.r_[rng.uniform(0.02, 0.1, 3), rng.uniform(0.05, 0.2, 3)]
    w = rng.uniform(0.5, 3.0, 6)
    ph = rng.uniform(0, 2 * math.pi, 6)
    t = np.linspace(0.0, 4.0, 41)

    def pose(tt: np.ndarray) -> np.ndarray:
        return np.asarray(amp * np.sin(w * tt[:, None] + ph))

    vel = amp * w * np.cos(w * t[:, None] + ph)
    acc = -amp * w * w * np.sin(w * t[:, None] + ph)
    kin = hx.leg_kinematics(g, pose(t), vel, acc)
    h = 1e-3   # 4th-order central differences of l(t)
    lf = [hx.leg_lengths(g, pose(t + k * h)) for k in (-2, -1, 0, 1, 2)]
    d1 = (lf[0] - 8 * lf[1] + 8 * lf[3] - lf[4]) / (12 * h)
    d2 = (-lf[0] + 16 * lf[1] - 30 * lf[2] + 16 * lf[3] - lf[4]) / (12 * h * h)
    assert np.max(np.abs(kin.rate - d1)) / np.max(np.abs(d1)) <= 1e-5
    assert np.max(np.abs(kin.acceleration - d2)) / np.max(np.abs(d2)) <= 1e-5


def test_a_pose_inside_every_single_axis_limit_can_overdrive_a_leg_and_the_reverse() -> None:
    lim = HEX.position_limits()
    # surge and pitch each at 80 % of their single-axis limit, together: some leg beyond its stroke
    pose = np.array([0.8 * lim[0], 0, 0, 0, -0.8 * lim[4], 0])
    assert np.all(np.abs(pose) <= lim)
    use = hx.stroke_use(GEO, hx.leg_lengths(GEO, pose))
    assert np.max(use) > 1.0
    m, pct, leg = hx.stroke_margin(GEO, hx.leg_lengths(GEO, pose))
    assert m[0] < 0 and pct[0] < 0 and 0 <= leg[0] < 6
    # the reverse: surge beyond its single-axis limit, made reachable by pitching the other way
    pose2 = np.array([1.1 * lim[0], 0, 0, 0, 0.12, 0])
    assert abs(pose2[0]) > lim[0]
    assert np.max(hx.stroke_use(GEO, hx.leg_lengths(GEO, pose2))) < 1.0


def test_stroke_margin_and_envelope() -> None:
    l0 = GEO.neutral_lengths
    lo, hi = GEO.leg_length_limits_m
    m, pct, leg = hx.stroke_margin(GEO, np.vstack([l0, np.r_[l0[:2], hi - 0.01, l0[3:]]]))
    assert m[0] == pytest.approx(min(l0[0] - lo, hi - l0[0]))
    assert m[1] == pytest.approx(0.01) and leg[1] == 2 and pct[1] == pytest.approx(1.0 / (hi - lo))
    env = hx.translational_envelope(GEO, 12, 6)
    assert env.points.shape == (7, 13, 3)
    # every envelope point is on the boundary: inside at 99.9 %, out at 100.1 %
    pts = env.points.reshape(-1, 3)
    poses = np.hstack([pts, np.zeros_like(pts)])
    assert np.all(hx.stroke_use(GEO, hx.leg_lengths(GEO, 0.999 * poses)).max(axis=1) <= 1.0)
    assert np.all(hx.stroke_use(GEO, hx.leg_lengths(GEO, 1.001 * poses)).max(axis=1) > 1.0)
    # the poles are the heave excursions
    e = hx.single_axis_excursions(GEO)
    assert env.radius[0, 0] == pytest.approx(e[2, 0], abs=1e-4) and env.radius[-1, 0] == pytest.approx(e[2, 1], abs=1e-4)


def test_centroid_displacement_about_another_centre_of_rotation() -> None:
    g = generic((0.0, 0.0, -1.0))
    pose = np.array([[0.0, 0.0, 0.0, 0.0, 0.1, 0.0]])
    out = hx.centroid_displacement(g, pose)
    # pitching nose-up 0.1 rad about a point 1 m above the centroid swings the centroid forward by
    # sin(0.1) and up (z down) by 1 - cos(0.1)
    assert out[0, :3] == pytest.approx([math.sin(0.1), 0.0, math.cos(0.1) - 1], abs=1e-12)
    # and the leg lengths agree either way
    a = hx.leg_lengths(g, pose)
    g0 = generic()
    b = hx.leg_lengths(g0, out)
    np.testing.assert_allclose(a, b, atol=1e-12)


# ---------------------------------------------------------------------------------------------
# drive, metrics and the batch path in leg space
B737 = "sample_trajectories/b737_crosswind_takeoff.csv"


def test_drive_carries_leg_histories_that_match_the_pose() -> None:
    tr = mc.read_trajectory(B737)
    res = mc.drive(tr, mc.ParameterSet.uniform(0.4, 1.2), HEX)
    assert res.leg_length.shape == (res.time.size, 6) and res.tail_leg_length.shape == (res.tail_time.size, 6)
    for pos, vel, acc, ln, lr, la in ((res.position, res.velocity, res.acceleration, res.leg_length, res.leg_rate,
                                       res.leg_acceleration),):
        kin = hx.leg_kinematics(GEO, pos, vel, acc)
        np.testing.assert_allclose(ln, kin.length, atol=1e-12)
        np.testing.assert_allclose(lr, kin.rate, atol=1e-12)
        np.testing.assert_allclose(la, kin.acceleration, atol=1e-9)
    np.testing.assert_allclose(res.tail_leg_length, hx.leg_lengths(GEO, res.tail_position), atol=1e-12)
    # FK of the legs gives the pose back
    k = res.time.size // 2
    np.testing.assert_allclose(hx.forward_kinematics(GEO, res.leg_length[k]), res.position[k], atol=1e-9)
    assert mc.drive(tr, mc.ParameterSet.uniform(0.4, 1.2), mc.load_simulator("vms")).leg_length.shape == (0, 6)


@pytest.mark.parametrize("seed", range(3))
def test_batch_leg_sums_equal_evaluate_of_the_full_drive(seed: int) -> None:
    from motioncore.drive import drive_batch
    from motioncore.metrics import constraints_of, leg_limits_of, neutral_tolerance_of

    rng = np.random.default_rng(seed)
    tr = mc.read_trajectory(B737)
    sim = FFS if seed == 2 else HEX
    vectors = np.column_stack([rng.uniform(0.05, 1.0, (4, 6)), np.exp(rng.uniform(np.log(0.05), np.log(3.0), (4, 6)))])
    s = drive_batch(tr, vectors, sim)
    legs = leg_limits_of(sim)
    assert legs is not None
    cons = constraints_of(s, sim.position_limits(), 0.9, neutral_tolerance_of(sim), False, legs)
    assert cons.shape == (4, 30)
    for j, v in enumerate(vectors):
        res = mc.drive(tr, mc.ParameterSet.from_vector(v), sim)
        full = mc.evaluate(res, margin=0.9)
        use = hx.stroke_use(sim.hexapod, res.leg_length).max(axis=0)
        np.testing.assert_allclose(s.leg_stroke[j], use, rtol=1e-9)
        np.testing.assert_allclose(s.tail_leg_stroke[j], hx.stroke_use(sim.hexapod, res.tail_leg_length).max(axis=0),
                                   rtol=1e-9)
        vmax = np.abs(np.vstack([res.leg_rate, res.tail_leg_rate])).max(axis=0)
        np.testing.assert_allclose(s.leg_velocity[j], vmax, rtol=1e-9)
        assert [full.travel[leg] for leg in mc.metrics.LEGS] == pytest.approx(list(use), rel=1e-9)
        np.testing.assert_allclose(cons[j, :6], use / 0.9 - 1, rtol=1e-9, atol=1e-12)
        assert bool(np.all(cons[j] <= 1e-12)) == full.feasible
        assert full.legs is not None and full.legs["binding"]["leg"] in mc.metrics.LEGS


def test_metrics_name_the_binding_leg_and_when() -> None:
    """Leg use in the metrics: the binding leg, its quantity and time; the box version has no legs."""
    tr = mc.read_trajectory(B737)
    ps = mc.ParameterSet((0.6, 0.5, 0.3, 0.5, 0.5, 0.5), (1.2, 1.0, 1.0, 1.0, 1.0, 1.0),
                         tilt={"surge": {"max_tilt_rad": 0.26}})
    res = mc.drive(tr, ps, HEX)
    m = mc.evaluate(res)
    box = mc.evaluate(mc.drive(tr, ps, replace_geo(HEX, None)))
    assert box.legs is None and set(box.travel) == set(mc.AXES)
    assert m.legs is not None
    b = m.legs["binding"]
    assert b["time_s"] is not None and 0 <= b["time_s"] <= res.tail_time[-1]
    # the binding leg and quantity really are the largest use
    assert b["use"] == pytest.approx(max(max(m.legs["stroke"].values()), max(m.legs["stroke_tail"].values()),
                                         max(m.legs["velocity"].values()), max(m.legs["acceleration"].values())))
    d = m.to_dict()
    assert "legs" in d and "leg1" in d["travel"]  # type: ignore[operator]


def replace_geo(sim: mc.Simulator, geo: hx.HexapodGeometry | None) -> mc.Simulator:
    from dataclasses import replace

    return replace(sim, hexapod=geo)


@pytest.mark.slow   # a global optimisation with the legs (in the full suite, not --fast)
def test_the_optimiser_result_on_a_hexapod_stays_inside_every_leg_limit_when_re_driven() -> None:
    tr = mc.read_trajectory(B737)
    r = mc.optimize(tr, HEX, start=mc.ParameterSet.uniform(0.3, 1.5), seed=1, population=12, generations=8)
    assert r.rules["constraints"][:2] == ["leg_stroke.leg1", "leg_stroke.leg2"]
    assert r.feasible and HEX.settling_tail_s == 30.0
    res = mc.drive(tr, r.params, HEX)
    use = np.max(hx.stroke_use(GEO, np.vstack([res.leg_length, res.tail_leg_length])))
    assert 0.9 < use <= 1.0   # the leg constraint is (nearly) binding: the check is not trivially met
    assert np.max(np.abs(np.vstack([res.leg_rate, res.tail_leg_rate]))) <= GEO.leg_velocity_m_s
    assert np.max(np.abs(np.vstack([res.leg_acceleration, res.tail_leg_acceleration]))) <= GEO.leg_acceleration_m_s2


def test_the_box_optimum_overdrives_a_leg_where_the_leg_optimum_fits() -> None:
    """The two sets examples/03_hexapod.py found on the B737 take-off (docs/hexapod.md)."""
    from dataclasses import replace

    tr = mc.read_trajectory(B737)
    box_set = mc.load_parameter_set("sample_trajectories/b737_crosswind_takeoff_hexapod_box.json")
    leg_set = mc.load_parameter_set("sample_trajectories/b737_crosswind_takeoff_hexapod_legs.json")
    box_sim = replace(HEX, hexapod=None)
    assert mc.evaluate(mc.drive(tr, box_set, box_sim)).feasible        # inside every single-axis limit
    on_legs = mc.evaluate(mc.drive(tr, box_set, HEX))
    assert not on_legs.feasible and on_legs.legs is not None
    assert max(on_legs.legs["stroke"].values()) > 1.1                  # ... but a leg beyond its end stop
    assert all(v <= 1.0 for a, v in on_legs.travel.items() if a in mc.AXES)
    assert mc.evaluate(mc.drive(tr, leg_set, HEX)).feasible


def test_docs_excursion_table_is_what_the_code_gives() -> None:
    """docs/hexapod.md's excursion table is the output of examples/03_hexapod.py --excursions (computed from
    the shipped geometry, not hand-typed)."""
    import importlib.util
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    spec = importlib.util.spec_from_file_location("hexapod_example", root / "examples" / "03_hexapod.py")
    assert spec is not None and spec.loader is not None
    ex = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(ex)
    doc = [ln.strip() for ln in (root / "docs" / "hexapod.md").read_text(encoding="utf-8").splitlines()]
    table = ex.excursion_table().splitlines()
    i = doc.index(table[0])
    assert doc[i:i + len(table)] == table
    # and the errors it prints are the relative errors of the excursions against the vendor class
    e = hx.single_axis_excursions(GEO)
    worst = [float(row.split("|")[4].strip().rstrip(" %")) for row in table[2:]]
    vendor = np.array([ex.VENDOR_CLASS[a] for a in mc.AXES]) * np.array([1, 1, 1, D, D, D])[:, None]
    assert worst == pytest.approx(np.max(np.abs(e - vendor) / vendor, axis=1) * 100, abs=0.05)


def test_docs_figures_are_the_saved_benchmark() -> None:
    """docs/hexapod.md 'Figures' is bench_hexapod.table() of bench/results/hexapod.json (re-run the benchmark,
    then `bench/bench_hexapod.py --write-docs`)."""
    import importlib.util
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    spec = importlib.util.spec_from_file_location("bench_hexapod", root / "bench" / "bench_hexapod.py")
    assert spec is not None and spec.loader is not None
    b = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(b)
    text = (root / "docs" / "hexapod.md").read_text(encoding="utf-8")
    block = text[text.index(b.BEGIN) + len(b.BEGIN):text.index(b.END)].strip()
    saved = json.loads((root / "bench" / "results" / "hexapod.json").read_text())
    assert block == b.table(saved)
    assert f"{saved['drive_10k_steps']['ratio_kernel_legs_min']:.2f} ×" in block
