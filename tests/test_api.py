"""HTTP API against a real server (uvicorn subprocess, SQLite file in a temp dir, httpx)."""

from __future__ import annotations

import json
import re

import httpx
import numpy as np
import pytest
from mt_server import HEADER, ServerProcess, csv_bytes, viewer_relay_first_message

AXES = ["surge", "sway", "heave", "roll", "pitch", "yaw"]


@pytest.fixture(scope="module")
def client(api_server: ServerProcess) -> httpx.Client:
    with httpx.Client(base_url=api_server.url, timeout=30.0) as c:
        yield c


@pytest.fixture(scope="module")
def traj_id(client: httpx.Client) -> str:
    r = client.post("/api/trajectories", files={"file": ("api_test.csv", csv_bytes(20.0), "text/csv")})
    assert r.status_code == 201, r.text
    return str(r.json()["id"])


def count(client: httpx.Client) -> int:
    return len(client.get("/api/trajectories").json())


def test_health(client: httpx.Client) -> None:
    r = client.get("/api/health")
    assert r.status_code == 200
    body = r.json()
    assert body["status"] == "ok" and isinstance(body["version"], str) and body["trajectories"] >= 0
    assert isinstance(body["jobs_ready"], bool)


def test_seeded_at_first_start(client: httpx.Client) -> None:
    sims = {s["id"] for s in client.get("/api/simulators").json()}
    assert {"vms", "hexapod", "hexapod-ffs"} <= sims
    ps = {p["id"]: p for p in client.get("/api/parameter-sets").json()}
    pi = ps["paper-illustrative"]["body"]["axes"]
    assert all(pi[a] == {"gain": 0.75, "washout": 0.3} for a in AXES)


def test_a_hexapod_simulator_carries_its_expanded_geometry(client: httpx.Client) -> None:
    body = client.get("/api/simulators/hexapod").json()["body"]
    h = body["hexapod"]
    assert np.array(h["base_joints_m"]).shape == (6, 3) and np.array(h["platform_joints_m"]).shape == (6, 3)
    assert len(h["neutral_position_m"]) == 3 and h["leg_length_limits_m"][0] < h["leg_length_limits_m"][1]
    assert "hexapod" not in client.get("/api/simulators/vms").json()["body"]
    # a geometry that puts a leg out of stroke at neutral is refused, naming the field
    bad = dict(body, name="bad-hexapod", hexapod=dict(h, leg_length_limits_m=[2.0, 3.0]))
    r = client.post("/api/simulators", json=bad)
    assert r.status_code == 422 and "hexapod.leg_length_limits_m" in r.text, r.text


def test_upload_good_then_get_and_delete(client: httpx.Client) -> None:
    r = client.post("/api/trajectories", files={"file": ("good.csv", csv_bytes(12.0), "text/csv")},
                    data={"name": "Good One"})
    assert r.status_code == 201, r.text
    m = r.json()
    assert m["name"] == "Good One" and m["id"] == "good-one"
    assert m["channels"] == AXES and m["n"] == 1200 and abs(m["rate_hz"] - 100) < 1e-6
    assert abs(m["duration_s"] - 11.99) < 1e-6 and m["warnings"] == []
    assert any(t["id"] == m["id"] for t in client.get("/api/trajectories").json())
    d = client.get(f"/api/trajectories/{m['id']}", params={"max_points": 100}).json()
    s = d["series"]
    assert set(s) == {"time", "surge", "sway", "heave_plus_g", "roll", "pitch", "yaw"}
    assert len(s["time"]) <= 100 and all(len(v) == len(s["time"]) for v in s.values())
    # heave is given as A + g: about 0 on average for this file (it oscillates around -1 g)
    assert abs(np.mean(s["heave_plus_g"])) < 0.5
    full = client.get(f"/api/trajectories/{m['id']}", params={"max_points": 100000}).json()["series"]
    assert len(full["time"]) == 1200
    # min/max decimation keeps the peaks exactly
    for k in ("surge", "roll"):
        assert max(s[k]) == pytest.approx(max(full[k]), abs=1e-6)
        assert min(s[k]) == pytest.approx(min(full[k]), abs=1e-6)
    assert client.delete(f"/api/trajectories/{m['id']}").status_code == 204
    assert client.get(f"/api/trajectories/{m['id']}").status_code == 404


def _bad(client: httpx.Client, content: bytes, pattern: str, status: int = 422) -> str:
    before = count(client)
    r = client.post("/api/trajectories", files={"file": ("bad.csv", content, "text/csv")})
    assert r.status_code == status, r.text
    detail = r.json()["detail"]
    assert isinstance(detail, str) and "\n" not in detail
    assert re.search(pattern, detail, re.I), detail
    assert count(client) == before, "nothing may be stored on failure"
    return detail


def test_upload_non_numeric_cell(client: httpx.Client) -> None:
    body = csv_bytes(5.0).decode().splitlines(keepends=True)
    cells = body[7].split(",")
    cells[3] = "abc"
    body[7] = ",".join(cells)
    d = _bad(client, "".join(body).encode(), r"row 8.*heave.*not a number")
    assert "fix" in d


def test_upload_missing_channel(client: httpx.Client) -> None:
    text = csv_bytes(5.0).decode().splitlines()
    cut = "\n".join(",".join(line.split(",")[:6]) for line in text) + "\n"  # drop yaw
    _bad(client, cut.encode(), r"yaw")


def test_upload_nan(client: httpx.Client) -> None:
    body = csv_bytes(5.0).decode().splitlines(keepends=True)
    cells = body[20].split(",")
    cells[1] = "nan"
    body[20] = ",".join(cells)
    _bad(client, "".join(body).encode(), r"row 21.*surge.*not finite")


def test_upload_not_utf8(client: httpx.Client) -> None:
    _bad(client, HEADER.encode() + b"0.0,1,2,\xff\xfe,4,5,6\n", r"not UTF-8")


def test_upload_empty_and_garbage(client: httpx.Client) -> None:
    _bad(client, b"", r"empty")
    _bad(client, b"\x00\x01\x02binary", r"NUL|not")


def test_upload_too_large_413(client: httpx.Client) -> None:
    before = count(client)
    big = HEADER.encode() + b"0.0,1,2,3,4,5,6\n" * (51 * 1024 * 1024 // 16 + 10)
    assert len(big) > 50 * 2**20
    r = client.post("/api/trajectories", files={"file": ("big.csv", big, "text/csv")})
    assert r.status_code == 413 and "50 MB" in r.json()["detail"]
    huge = b"x" * (56 * 2**20)
    r = client.post("/api/trajectories", files={"file": ("huge.csv", huge, "text/csv")})
    assert r.status_code == 413 and "detail" in r.json()
    assert count(client) == before
    assert client.get("/api/health").status_code == 200


def test_json_body_limit(client: httpx.Client) -> None:
    r = client.post("/api/parameter-sets", content=b"{" + b" " * (2 * 2**20) + b"}",
                    headers={"content-type": "application/json"})
    assert r.status_code == 413


def test_upload_with_mapping_preset(client: httpx.Client) -> None:
    t = np.arange(0, 6, 0.01)
    rows = ["Time,Acceleration_X,Acceleration_Y,Acceleration_Z,Roll_rate,Pitch_rate,Yaw_rate"]
    rows += [f"{x:.2f},{np.sin(x):.5f},0,{-32.17 + 0.1 * np.sin(2 * x):.5f},{np.sin(x):.5f},0,0" for x in t]
    r = client.post("/api/trajectories", files={"file": ("fg.csv", "\n".join(rows).encode(), "text/csv")},
                    data={"mapping": "flightgear"})
    assert r.status_code == 201, r.text
    assert any("infer" in w.lower() or "ft/s" in w for w in r.json()["warnings"])
    r = client.post("/api/trajectories", files={"file": ("fg.csv", b"a,b\n1,2\n", "text/csv")},
                    data={"mapping": "/etc/passwd"})
    assert r.status_code == 422 and "mapping" in r.json()["detail"]


def test_parameter_set_crud_and_export(client: httpx.Client) -> None:
    body = {"name": "My Set", "axes": {a: {"gain": 0.6, "washout": 0.5} for a in AXES}, "notes": "n"}
    r = client.post("/api/parameter-sets", json=body)
    assert r.status_code == 201, r.text
    pid = r.json()["id"]
    assert r.json()["body"]["axes"]["surge"] == {"gain": 0.6, "washout": 0.5}
    body["axes"]["surge"]["gain"] = 0.8
    r = client.put(f"/api/parameter-sets/{pid}", json=body)
    assert r.status_code == 200 and r.json()["body"]["axes"]["surge"]["gain"] == 0.8
    r = client.get(f"/api/parameter-sets/{pid}/export")
    assert r.status_code == 200 and "attachment" in r.headers["content-disposition"]
    assert json.loads(r.text)["axes"]["surge"]["gain"] == 0.8
    bad = json.loads(json.dumps(body))
    bad["axes"]["roll"]["gain"] = 1.5
    r = client.post("/api/parameter-sets", json=bad)
    assert r.status_code == 422 and "axes.roll.gain" in r.json()["detail"] and "outside" in r.json()["detail"]
    del bad["axes"]["yaw"]
    r = client.post("/api/parameter-sets", json=bad)
    assert r.status_code == 422 and "yaw" in r.json()["detail"]
    assert client.delete(f"/api/parameter-sets/{pid}").status_code == 204
    assert client.get(f"/api/parameter-sets/{pid}").status_code == 404
    assert client.put(f"/api/parameter-sets/{pid}", json=body).status_code == 404


TILTED = {"name": "Tilted", "axes": {a: {"gain": 0.6, "washout": 0.5} for a in AXES},
          "tilt": {"surge": {"lowpass_omega_rad_s": 0.8, "max_tilt_rad": 0.1}, "sway": {"max_tilt_rad": 0.05}},
          "initial_position_m": {"surge": 0.1, "sway": 0.0, "heave": -0.2}}


def test_parameter_set_with_tilt_initial_position_and_provenance(client: httpx.Client, traj_id: str) -> None:
    body = dict(TILTED, schema_version=2, provenance={"command": "motiontune optimize x.csv", "seed": 3})
    r = client.post("/api/parameter-sets", json=body)
    assert r.status_code == 201, r.text
    pid = r.json()["id"]
    got = client.get(f"/api/parameter-sets/{pid}").json()["body"]
    assert got["tilt"] == TILTED["tilt"] and got["initial_position_m"] == TILTED["initial_position_m"]
    assert got["schema_version"] == 2 and got["provenance"]["seed"] == 3
    exported = json.loads(client.get(f"/api/parameter-sets/{pid}/export").text)
    assert exported["provenance"] == body["provenance"] and exported["tilt"] == TILTED["tilt"]
    # the set drives with its own tilt and start position, by id and inline alike
    plain = {"name": "plain", "axes": TILTED["axes"]}
    a = client.post("/api/drive", json={"trajectory": traj_id, "params": pid}).json()
    b = client.post("/api/drive", json={"trajectory": traj_id, "params": got}).json()
    c = client.post("/api/drive", json={"trajectory": traj_id, "params": plain}).json()
    assert a["metrics"] == b["metrics"] and a["params"]["tilt"] == TILTED["tilt"]
    assert a["position"]["surge"][0] == pytest.approx(0.1, abs=1e-3) and c["position"]["surge"][0] == 0
    assert a["metrics"]["emc"] != c["metrics"]["emc"]
    # invalid extras are refused with the core's message, nothing stored
    bad = dict(TILTED, tilt={"heave": {"max_tilt_rad": 0.1}})
    r = client.post("/api/parameter-sets", json=bad)
    assert r.status_code == 422 and "tilt" in r.json()["detail"]
    r = client.post("/api/parameter-sets", json=dict(TILTED, provenance="yesterday"))
    assert r.status_code == 422
    # a start position beyond the simulator's limit: a 422 from the drive, not a 500
    far = dict(TILTED, initial_position_m={"surge": 5.0, "sway": 0.0, "heave": 0.0})
    r = client.post("/api/drive", json={"trajectory": traj_id, "params": far})
    assert r.status_code == 422 and "initial_position_m.surge" in r.json()["detail"]
    assert client.delete(f"/api/parameter-sets/{pid}").status_code == 204


def test_simulator_crud(client: httpx.Client) -> None:
    vms = client.get("/api/simulators/vms").json()["body"]
    assert vms["limits"]["surge"]["position_m"] == pytest.approx(3 * 0.3048)
    mine = dict(vms, name="narrow")
    mine["limits"] = dict(vms["limits"], surge=dict(vms["limits"]["surge"], position_m=0.5))
    r = client.post("/api/simulators", json=mine)
    assert r.status_code == 201, r.text
    sid = r.json()["id"]
    r = client.get(f"/api/simulators/{sid}/export")
    assert r.status_code == 200 and json.loads(r.text)["limits"]["surge"]["position_m"] == 0.5
    r = client.post("/api/simulators", json=dict(vms, limiter_mode="sometimes"))
    assert r.status_code == 422 and "limiter_mode" in r.json()["detail"]
    assert client.delete(f"/api/simulators/{sid}").status_code == 204


def test_drive(client: httpx.Client, traj_id: str) -> None:
    r = client.post("/api/drive", json={"trajectory": traj_id, "params": "paper-illustrative",
                                        "compare": {"id": "paper-illustrative"}, "max_points": 400})
    assert r.status_code == 200, r.text
    d = r.json()
    n = len(d["time"])
    assert 10 < n <= 400
    for grp in ("desired", "produced", "position"):
        assert set(d[grp]) == set(AXES) and all(len(v) == n for v in d[grp].values())
    assert set(d["tilt"]) == {"pitch", "roll"}
    assert d["limits"]["surge"] == pytest.approx(3 * 0.3048)
    m = d["metrics"]
    assert {"emc", "rms", "travel", "feasible", "normalized"} <= set(m) and m["emc"] > 0
    # the metrics shape (docs/api.md 'Metrics'): named keys, the settling tail, units, schema version
    assert {"travel_tail", "final_offset", "violations", "units", "schema_version", "neutral_tolerance",
            "settling_tail_s"} <= set(m)
    assert set(m["travel_tail"]) == set(AXES) and set(m["final_offset"]) == set(AXES)
    assert isinstance(m["violations"], list) and m["feasible"] == (m["violations"] == [])
    assert m["units"]["rms"]["surge"] == "m/s^2" and m["units"]["settling_tail_s"] == "s"
    # the settling tail: positions after the run, decimated like the run, starting where the run ends
    tail = d["tail"]
    assert tail["start_s"] == pytest.approx(d["time"][-1]) and tail["duration_s"] == m["settling_tail_s"] == 30
    nt = len(tail["time"])
    assert 10 <= nt <= 400 and tail["n"] == 3000
    assert tail["time"][0] > tail["start_s"] and tail["time"][-1] == pytest.approx(tail["start_s"] + 30, abs=0.011)
    assert all(b >= a for a, b in zip(tail["time"][:-1], tail["time"][1:], strict=True))
    assert set(tail["position"]) == set(AXES) and all(len(v) == nt for v in tail["position"].values())
    for a in AXES:  # min/max decimation keeps the tail's peak: it is the tail travel of the metrics
        peak = max(abs(v) for v in tail["position"][a])
        assert peak == pytest.approx(m["travel_tail"][a] * d["limits"][a], abs=2e-6), a
        assert abs(tail["final_position"][a]) == pytest.approx(m["final_offset"][a] * d["limits"][a], abs=1e-9)
    assert set(d["compare"]["tail"]["position"]) == set(AXES)
    assert len(d["compare"]["tail"]["position"]["surge"]) == nt
    assert set(d["fidelity"].values()) <= {"high", "medium", "low"}
    # heave as A + g: about 0 around rest
    assert abs(np.mean(d["desired"]["heave"])) < 1.0
    # identical comparison set -> identical metrics
    assert d["compare"]["metrics"]["emc"] == pytest.approx(m["emc"])
    assert len(d["compare"]["produced"]["surge"]) == n
    # inline parameter set and weights, simulator by name
    obj = {"name": "x", "axes": {a: {"gain": 0.5, "washout": 1.0} for a in AXES}}
    d2 = client.post("/api/drive", json={"trajectory": traj_id, "params": obj, "simulator": "hexapod",
                                         "weights": {"surge": 1}, "margin": 0.85}).json()
    assert d2["metrics"]["margin"] == 0.85 and d2["compare"] is None
    assert d2["limits"]["surge"] < d["limits"]["surge"]


def test_drive_on_a_simulator_without_settling_tail(client: httpx.Client, traj_id: str) -> None:
    vms = client.get("/api/simulators/vms").json()["body"]
    r = client.post("/api/drive", json={"trajectory": traj_id, "params": "paper-illustrative",
                                        "compare": "paper-illustrative", "simulator": dict(vms, settling_tail_s=0)})
    assert r.status_code == 200, r.text
    d = r.json()
    assert d["tail"]["n"] == 0 and d["tail"]["time"] == [] and d["tail"]["duration_s"] == 0
    assert all(v == [] for v in d["tail"]["position"].values())
    assert d["metrics"]["neutral_tolerance"] is None and d["metrics"]["settling_tail_s"] == 0


def _stroke_use(lengths: np.ndarray, l0: float, lo: float, hi: float) -> float:
    """Largest fraction of the stroke on either side of the neutral length (independent of the core)."""
    return float(max((lengths.max() - l0) / (hi - l0), (l0 - lengths.min()) / (l0 - lo)))


def test_drive_on_a_hexapod_carries_the_leg_histories(client: httpx.Client, traj_id: str) -> None:
    geo = client.get("/api/simulators/hexapod").json()["body"]["hexapod"]
    req = {"trajectory": traj_id, "params": "paper-illustrative", "compare": "shuttle-standard", "simulator": "hexapod"}
    full = client.post("/api/drive", json=dict(req, max_points=200_000)).json()
    legs = full["legs"]
    assert legs is not None and sorted(legs["length"]) == [f"leg{i}" for i in range(1, 7)]
    lim = legs["limits"]
    assert [lim["min"], lim["max"]] == geo["leg_length_limits_m"]
    assert lim["neutral"] == pytest.approx(geo["neutral_leg_lengths_m"], abs=1e-12)
    assert lim["velocity_m_s"] == geo["leg_velocity_m_s"] and lim["acceleration_m_s2"] == geo["leg_acceleration_m_s2"]
    n, nt = len(full["time"]), len(full["tail"]["time"])
    assert n == full["n"] and nt == full["tail"]["n"] > 0
    for who, ls, m in (("A", legs, full["metrics"]), ("B", full["compare"]["legs"], full["compare"]["metrics"])):
        for k in range(6):
            leg = f"leg{k + 1}"
            run, tail = np.array(ls["length"][leg]), np.array(ls["tail"][leg])
            assert run.shape == (n,) and tail.shape == (nt,), (who, leg)
            # the histories are the ones the metric judged: stroke use from them, by hand
            l0 = lim["neutral"][k]
            assert _stroke_use(run, l0, lim["min"], lim["max"]) == pytest.approx(m["legs"]["stroke"][leg], abs=1e-5), (who, leg)
            assert _stroke_use(tail, l0, lim["min"], lim["max"]) == pytest.approx(m["legs"]["stroke_tail"][leg], abs=1e-5)
    # A and B differ (different sets), so B's legs are not a copy of A's
    assert not np.allclose(full["legs"]["length"]["leg1"], full["compare"]["legs"]["length"]["leg1"])
    # decimated like the other series: same time base, every peak kept
    dec = client.post("/api/drive", json=dict(req, max_points=200)).json()
    nd = len(dec["time"])
    assert nd <= 200 and nd < n
    for ls, fl in ((dec["legs"], legs), (dec["compare"]["legs"], full["compare"]["legs"])):
        for leg, v in ls["length"].items():
            assert len(v) == nd and len(ls["tail"][leg]) == len(dec["tail"]["time"])
            assert max(v) == pytest.approx(max(fl["length"][leg]), abs=1e-6)
            assert min(v) == pytest.approx(min(fl["length"][leg]), abs=1e-6)
    # a per-axis simulator: no legs anywhere
    v = client.post("/api/drive", json=dict(req, simulator="vms", max_points=200)).json()
    assert v["legs"] is None and v["compare"]["legs"] is None


def test_drive_on_a_hexapod_carries_the_smallest_leg_margin(client: httpx.Client, traj_id: str) -> None:
    req = {"trajectory": traj_id, "params": "paper-illustrative", "simulator": "hexapod"}
    full = client.post("/api/drive", json=dict(req, max_points=200_000)).json()
    legs = full["legs"]
    lo, hi = legs["limits"]["min"], legs["limits"]["max"]
    for part, key in (("length", "min_margin"), ("tail", "tail_min_margin")):
        ln = np.column_stack([legs[part][f"leg{k}"] for k in range(1, 7)])
        dist = np.minimum(ln - lo, hi - ln)           # by hand, from the leg histories and the limits
        mm = legs[key]
        np.testing.assert_allclose(mm["m"], dist.min(axis=1), atol=2e-6)
        np.testing.assert_allclose(mm["pct"], 100 * dist.min(axis=1) / (hi - lo), atol=1e-3)
        # the named leg has that smallest margin (the JSON rounds lengths: near-ties may name either leg)
        named = dist[np.arange(dist.shape[0]), np.array(mm["leg"]) - 1]
        np.testing.assert_allclose(named, dist.min(axis=1), atol=2e-6)
        assert np.mean(np.array(mm["leg"]) == np.argmin(dist, axis=1) + 1) > 0.99
    # the overall minimum agrees with the metrics
    mmin = full["metrics"]["legs"]["min_margin"]
    allm = np.r_[legs["min_margin"]["m"], legs["tail_min_margin"]["m"]]
    assert mmin["m"] == pytest.approx(allm.min(), abs=1e-6)
    assert mmin["leg"] == f"leg{np.r_[legs['min_margin']['leg'], legs['tail_min_margin']['leg']][np.argmin(allm)]}"
    # decimated with the other series: same length as time, the minimum kept, and the leg named at a
    # point is the leg that had that margin at full resolution
    dec = client.post("/api/drive", json=dict(req, max_points=200)).json()
    dm = dec["legs"]["min_margin"]
    assert len(dm["m"]) == len(dm["pct"]) == len(dm["leg"]) == len(dec["time"]) < len(full["time"])
    assert len(dec["legs"]["tail_min_margin"]["m"]) == len(dec["tail"]["time"])
    assert min(dm["m"]) == pytest.approx(min(legs["min_margin"]["m"]), abs=1e-6)
    tf = np.array(full["time"])
    ln = np.column_stack([legs["length"][f"leg{k}"] for k in range(1, 7)])
    dist = np.minimum(ln - lo, hi - ln)
    td = dec["time"]
    for j, (m, k) in enumerate(zip(dm["m"], dm["leg"], strict=True)):
        b = j - j % 2                                   # each bucket gives two points, at its first and last time
        inb = np.flatnonzero((tf >= td[b] - 1e-9) & (tf <= td[b + 1] + 1e-9))
        at = inb[np.argmin(np.abs(dist[inb].min(axis=1) - m))]   # the sample of the bucket with that margin
        assert abs(dist[at].min() - m) < 2e-6 and dist[at, k - 1] == pytest.approx(m, abs=2e-6), (j, m, k)
    assert client.post("/api/drive", json=dict(req, simulator="vms")).json()["legs"] is None


def test_drive_errors(client: httpx.Client, traj_id: str) -> None:
    r = client.post("/api/drive", json={"trajectory": "nope", "params": "paper-illustrative"})
    assert r.status_code == 404 and "nope" in r.json()["detail"]
    r = client.post("/api/drive", json={"trajectory": traj_id, "params": "nope"})
    assert r.status_code == 404
    r = client.post("/api/drive", json={"trajectory": traj_id, "params": "paper-illustrative", "simulator": "x"})
    assert r.status_code == 404
    r = client.post("/api/drive", json={"trajectory": traj_id, "params": "paper-illustrative", "margin": 2})
    assert r.status_code == 422 and isinstance(r.json()["detail"], str)
    r = client.post("/api/drive", json={"trajectory": traj_id, "params": "paper-illustrative",
                                        "weights": {"bogus": 1}})
    assert r.status_code == 422 and "bogus" in r.json()["detail"]
    r = client.post("/api/drive", content=b"not json", headers={"content-type": "application/json"})
    assert r.status_code == 422


def test_fidelity_regions(client: httpx.Client) -> None:
    d = client.get("/api/fidelity/regions").json()
    assert d["zeta"] == 0.7
    for axis in ("translation", "rotation"):
        for level in ("high", "medium"):
            c = d[axis][level]
            assert len(c["omega"]) == len(c["gain"]) > 10


def test_fidelity_regions_per_simulator(client: httpx.Client) -> None:
    d = client.get("/api/fidelity/regions", params={"simulator": "hexapod"}).json()
    assert d["simulator"] == "hexapod" and d["zeta"] == 0.7   # the shipped hexapod's washout damping
    assert d["translation"]["high"]["omega"]
    assert client.get("/api/fidelity/regions", params={"simulator": "no-such-sim"}).status_code == 404
    # a simulator with another washout damping gets other curves
    body = client.get("/api/simulators/vms").json()["body"]
    body = {**body, "name": "vms-damped", "damping": 1.0}
    sid = client.post("/api/simulators", json=body).json()["id"]
    try:
        damped = client.get("/api/fidelity/regions", params={"simulator": sid}).json()
        base = client.get("/api/fidelity/regions").json()
        assert damped["zeta"] == 1.0
        assert damped["translation"]["high"]["omega_max"] != base["translation"]["high"]["omega_max"]
    finally:
        client.delete(f"/api/simulators/{sid}")


def test_page_docs_and_plotly(client: httpx.Client) -> None:
    r = client.get("/")
    assert r.status_code == 200 and "<html" in r.text.lower()
    assert client.get("/vendor/plotly.min.js").status_code == 200
    assert client.get("/docs").status_code == 200
    assert "/api/drive" in client.get("/openapi.json").json()["paths"]


def test_viewer(client: httpx.Client, traj_id: str) -> None:
    v = client.get("/api/viewer").json()
    assert v["enabled"] and v["port"] > 0
    # the page is served on the API's own port and relays to viser (which listens on loopback only)
    assert v["url"] == f"{client.base_url}/viewer/".replace("//viewer", "/viewer")
    page = client.get("/viewer/")
    assert page.status_code == 200 and "<title>Viser</title>" in page.text
    assert httpx.get(v["direct_url"], timeout=10).status_code == 200
    assert viewer_relay_first_message(client) > 0
    s = client.post("/api/viewer/scene", json={"trajectory": traj_id, "params": "paper-illustrative"}).json()
    assert s["loaded"] and s["duration"] == pytest.approx(19.99, abs=0.02) and s["t"] == 0
    s = client.post("/api/viewer/time", json={"t": 5.0}).json()
    assert s["t"] == pytest.approx(5.0)
    s = client.post("/api/viewer/time", json={"t": 1e6}).json()
    assert s["t"] == pytest.approx(s["duration"])
    st = client.get("/api/viewer/state").json()
    assert set(st) >= {"t", "playing", "duration"} and st["playing"] is False
    s = client.post("/api/viewer/play", json={"playing": True}).json()
    assert s["playing"] is True
    client.post("/api/viewer/play", json={"playing": False})
