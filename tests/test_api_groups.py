"""Trajectory groups against a real server (uvicorn subprocess, SQLite file in a temp dir, httpx):
seeding of a family from its manifest, CRUD with validation, the per-member evaluation checked
against /api/drive, the 409 on deleting a member, and a data dir of the previous version opened intact."""

from __future__ import annotations

import shutil
import sqlite3
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
from mt_server import ServerProcess, csv_bytes
from mt_testutil import timeout_factor

DATA = Path(__file__).resolve().parent / "data"
FAMILY = DATA / "families" / "test_pulses"
AXES = ["surge", "sway", "heave", "roll", "pitch", "yaw"]


def samples_with_family(base: Path) -> Path:
    """A samples dir holding only the 3-member test family (no CSVs at the top: a fast seed)."""
    d = base / "samples"
    shutil.copytree(FAMILY, d / "families" / "test_pulses")
    return d


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[ServerProcess]:
    base = tmp_path_factory.mktemp("mt-groups")
    srv = ServerProcess(base / "data", env={"MOTIONTUNE_SAMPLES_DIR": str(samples_with_family(base))}).start()
    try:
        yield srv
    finally:
        srv.stop()


@pytest.fixture(scope="module")
def client(server: ServerProcess) -> Iterator[httpx.Client]:
    with httpx.Client(base_url=server.url, timeout=60.0) as c:
        yield c


def upload(client: httpx.Client, name: str, amp: float = 3.0, duration_s: float = 8.0) -> str:
    r = client.post("/api/trajectories", files={"file": (f"{name}.csv", csv_bytes(duration_s, 50.0, amp), "text/csv")})
    assert r.status_code == 201, r.text
    return str(r.json()["id"])


def test_family_seeded_as_a_group(client: httpx.Client) -> None:
    groups = client.get("/api/groups").json()
    g = next(g for g in groups if g["name"] == "test pulses")
    assert g["origin"] == "seed" and g["description"].startswith("tests only")
    assert [m["filename"] for m in g["members"]] == ["pulse_a.csv", "pulse_b.csv", "pulse_c.csv"]
    assert [m["held_out"] for m in g["members"]] == [False, False, True]
    assert g["n_tuning"] == 2 and g["n_held_out"] == 1
    tids = {t["id"] for t in client.get("/api/trajectories").json()}
    assert {m["trajectory"] for m in g["members"]} <= tids
    assert client.get(f"/api/groups/{g['id']}").json() == g


def test_crud_and_validation(client: httpx.Client) -> None:
    a, b, c = upload(client, "crud a"), upload(client, "crud b", 4.0), upload(client, "crud c", 5.0)
    before = client.get("/api/groups").json()
    r = client.post("/api/groups", json={"name": "crud", "description": "three", "members": [
        {"trajectory": a}, {"trajectory": b, "weight": 2.0}, {"trajectory": c, "held_out": True}]})
    assert r.status_code == 201, r.text
    g = r.json()
    assert g["name"] == "crud" and [m["trajectory"] for m in g["members"]] == [a, b, c]
    assert [m["weight"] for m in g["members"]] == [1.0, 2.0, 1.0] and g["members"][2]["held_out"] is True
    gid = g["id"]
    bad = [
        ({"name": "crud", "members": [{"trajectory": a}]}, 409, "name: a group named 'crud' already exists"),
        ({"name": "x", "members": []}, 422, "members: at least one member"),
        ({"name": "x", "members": [{"trajectory": a}, {"trajectory": "no-such"}]}, 422,
         "members[1].trajectory: no trajectory 'no-such'"),
        ({"name": "x", "members": [{"trajectory": a, "held_out": True}]}, 422, "at least one member must not be held out"),
        ({"name": "x", "members": [{"trajectory": a}, {"trajectory": a}]}, 422, "members[1].trajectory"),
        ({"name": "x", "members": [{"trajectory": a, "weight": 0}]}, 422, "members.0.weight"),
        ({"name": " ", "members": [{"trajectory": a}]}, 422, "name: required"),
        ({"members": [{"trajectory": a}]}, 422, "name"),
    ]
    for body, status, text in bad:
        r = client.post("/api/groups", json=body)
        assert r.status_code == status and text in r.json()["detail"], (body, r.status_code, r.text)
    assert len(client.get("/api/groups").json()) == len(before) + 1  # nothing stored by the refusals
    # PUT: rename and reorder, validated the same way; a refused PUT leaves the group as it was
    r = client.put(f"/api/groups/{gid}", json={"name": "crud renamed", "members": [{"trajectory": b}, {"trajectory": a}]})
    assert r.status_code == 200, r.text
    assert r.json()["name"] == "crud renamed" and [m["trajectory"] for m in r.json()["members"]] == [b, a]
    r = client.put(f"/api/groups/{gid}", json={"name": "test pulses", "members": [{"trajectory": a}]})
    assert r.status_code == 409 and "name" in r.json()["detail"]
    r = client.put(f"/api/groups/{gid}", json={"name": "crud renamed", "members": []})
    assert r.status_code == 422
    assert [m["trajectory"] for m in client.get(f"/api/groups/{gid}").json()["members"]] == [b, a]
    assert client.get("/api/groups/nope").status_code == 404
    assert client.put("/api/groups/nope", json={"name": "n", "members": [{"trajectory": a}]}).status_code == 404
    # a member cannot be deleted while in a group (409 naming it); c left the group and can
    r = client.delete(f"/api/trajectories/{a}")
    assert r.status_code == 409 and "'crud renamed'" in r.json()["detail"], r.text
    assert client.get(f"/api/trajectories/{a}").status_code == 200
    assert client.delete(f"/api/trajectories/{c}").status_code == 204
    # deleting the group keeps its trajectories; then they can go
    assert client.delete(f"/api/groups/{gid}").status_code == 204
    assert client.get(f"/api/groups/{gid}").status_code == 404
    assert client.delete(f"/api/groups/{gid}").status_code == 404
    assert client.delete(f"/api/trajectories/{a}").status_code == 204
    # ?with_trajectories=true also deletes the members that are in no other group
    d, e = upload(client, "crud d"), upload(client, "crud e")
    g1 = client.post("/api/groups", json={"name": "g1", "members": [{"trajectory": d}, {"trajectory": e}]}).json()
    g2 = client.post("/api/groups", json={"name": "g2", "members": [{"trajectory": e}]}).json()
    r = client.delete(f"/api/trajectories/{e}")
    assert r.status_code == 409 and "groups 'g1', 'g2'" in r.json()["detail"], r.text
    assert client.delete(f"/api/groups/{g1['id']}", params={"with_trajectories": "true"}).status_code == 204
    assert client.get(f"/api/trajectories/{d}").status_code == 404
    assert client.get(f"/api/trajectories/{e}").status_code == 200  # still in g2
    assert client.delete(f"/api/groups/{g2['id']}").status_code == 204


def test_evaluate_matches_the_drive_of_each_member(client: httpx.Client) -> None:
    g = next(g for g in client.get("/api/groups").json() if g["name"] == "test pulses")
    # weight the second tuning member twice: the mean must follow the stored weights
    members = [{"trajectory": m["trajectory"], "held_out": m["held_out"], "weight": 2.0 if k == 1 else 1.0}
               for k, m in enumerate(g["members"])]
    gw = client.post("/api/groups", json={"name": "weighted pulses", "members": members}).json()
    body = {"params": "paper-illustrative", "simulator": "vms", "margin": 0.85,
            "weights": {"surge": 10, "sway": 1, "heave": 10, "roll": 1, "pitch": 5, "yaw": 1}}
    r = client.post(f"/api/groups/{gw['id']}/evaluate", json=body)
    assert r.status_code == 200, r.text
    ev = r.json()
    assert [m["trajectory"] for m in ev["members"]] == [m["trajectory"] for m in members]
    for m, want in zip(ev["members"], members, strict=True):
        d = client.post("/api/drive", json={"trajectory": m["trajectory"], **body, "max_points": 100})
        assert d.status_code == 200, d.text
        dm = d.json()["metrics"]
        assert m["emc"] == pytest.approx(dm["emc"], rel=1e-12)
        assert m["feasible"] == dm["feasible"] and m["held_out"] == want["held_out"]
        for a in AXES:
            assert m["rms"][a] == pytest.approx(dm["rms"][a], rel=1e-12, abs=1e-15)
            assert m["travel"][a] == pytest.approx(dm["travel"][a], rel=1e-12, abs=1e-15)
            assert m["travel_tail"][a] == pytest.approx(dm["travel_tail"][a], rel=1e-12, abs=1e-15)
        assert m["max_travel"] == pytest.approx(max([*dm["travel"].values(), *dm["travel_tail"].values()]))
    t0, t1, held = ev["members"]
    assert ev["mean"]["emc"] == pytest.approx((t0["emc"] + 2 * t1["emc"]) / 3, rel=1e-12)
    assert ev["mean"]["rms"]["surge"] == pytest.approx((t0["rms"]["surge"] + 2 * t1["rms"]["surge"]) / 3, rel=1e-12)
    assert ev["worst_emc"] == max(t0["emc"], t1["emc"])  # the held-out member is reported, not averaged
    assert ev["feasible"] == (t0["feasible"] and t1["feasible"]) and ev["held_out_feasible"] == held["feasible"]
    # the members differ (amplitudes 1, 2 and 1.5 ft/s^2): the surge travel follows the amplitude
    assert t0["travel"]["surge"] < held["travel"]["surge"] < t1["travel"]["surge"]
    bad = client.post(f"/api/groups/{gw['id']}/evaluate", json={"params": "no-such-set"})
    assert bad.status_code == 404 and "params" in bad.json()["detail"]
    bad = client.post(f"/api/groups/{gw['id']}/evaluate", json={"params": "paper-illustrative", "margin": 1.5})
    assert bad.status_code == 422 and "margin" in bad.json()["detail"]
    assert client.post("/api/groups/nope/evaluate", json={"params": "paper-illustrative"}).status_code == 404
    assert client.delete(f"/api/groups/{gw['id']}").status_code == 204


def test_a_data_dir_of_the_previous_version_opens_intact(tmp_path: Path) -> None:
    """``tests/data/store_v1`` was written by the store before groups existed (commit 41cf37f: seeded
    with simulators and paper-illustrative, one upload "old upload", a parameter set "old set", one done
    job).  A server of this version must serve all of it, gain the groups tables, and seed the family
    once (it shipped after that data dir was seeded)."""
    data = tmp_path / "data"
    shutil.copytree(DATA / "store_v1", data)
    with sqlite3.connect(data / "motiontune.sqlite3") as con:
        tables = {r[0] for r in con.execute("SELECT name FROM sqlite_master WHERE type='table'")}
    assert "groups" not in tables and "trajectories" in tables  # really the old schema
    samples = samples_with_family(tmp_path)
    for round_ in range(2):
        srv = ServerProcess(data, env={"MOTIONTUNE_SAMPLES_DIR": str(samples)}).start()
        try:
            with httpx.Client(base_url=srv.url, timeout=30.0) as c:
                ts = {t["id"]: t for t in c.get("/api/trajectories").json()}
                assert ts["old-upload"]["n"] == 100 and ts["old-upload"]["filename"] == "old_upload.csv"
                series = c.get("/api/trajectories/old-upload").json()["series"]
                assert len(series["time"]) == 100
                ps = {p["name"] for p in c.get("/api/parameter-sets").json()}
                assert {"old set", "paper-illustrative"} <= ps
                assert {"vms", "hexapod"} <= {s["id"] for s in c.get("/api/simulators").json()}
                job = c.get("/api/jobs/1").json()
                assert job["status"] == "done" and job["result"] == {"x": 1}
                groups = c.get("/api/groups").json()
                assert [g["name"] for g in groups] == ["test pulses"], (round_, groups)  # once, not per start
                assert len(groups[0]["members"]) == 3
                r = c.post("/api/groups", json={"name": f"old and new {round_}", "members": [{"trajectory": "old-upload"}]})
                assert r.status_code == 201, r.text
                assert c.delete(f"/api/groups/{r.json()['id']}").status_code == 204
        finally:
            srv.stop()
    with sqlite3.connect(data / "motiontune.sqlite3") as con:
        assert con.execute("SELECT value FROM meta WHERE key='schema_version'").fetchone() == ("2",)


def test_a_job_takes_exactly_one_of_trajectory_and_group(client: httpx.Client) -> None:
    g = next(g for g in client.get("/api/groups").json() if g["name"] == "test pulses")
    tid = g["members"][0]["trajectory"]
    for body in ({"kind": "optimize"}, {"kind": "optimize", "trajectory": tid, "group": g["id"]}):
        r = client.post("/api/jobs", json=body)
        assert r.status_code == 422 and "trajectory, group: give exactly one" in r.json()["detail"], r.text
    r = client.post("/api/jobs", json={"kind": "optimize", "group": g["id"], "robust": "median"})
    assert r.status_code == 422 and "robust" in r.json()["detail"]
    r = client.post("/api/jobs", json={"kind": "optimize", "group": g["id"], "cvar_level": 1.0})
    assert r.status_code == 422 and "cvar_level" in r.json()["detail"]
    r = client.post("/api/jobs", json={"kind": "tradeoff", "group": g["id"]})
    assert r.status_code == 422 and "group: only an optimize job tunes a group" in r.json()["detail"], r.text
    r = client.post("/api/jobs", json={"kind": "optimize", "group": "no-such-group"})
    assert r.status_code == 404 and "group 'no-such-group' not found" in r.json()["detail"], r.text


def test_a_group_job_tunes_the_members_and_reports_the_held_out(client: httpx.Client) -> None:
    g = next(g for g in client.get("/api/groups").json() if g["name"] == "test pulses")
    r = client.post("/api/jobs", json={"kind": "optimize", "group": g["id"], "robust": "worst", "margin": 0.9,
                                       "seed": 2, "start": "paper-illustrative"})
    assert r.status_code == 202, r.text
    jid = r.json()["id"]
    t0 = time.monotonic()
    while (job := client.get(f"/api/jobs/{jid}").json())["status"] in ("queued", "running"):
        assert time.monotonic() - t0 < 300 * timeout_factor(), job
        time.sleep(0.2)
    assert job["status"] == "done", job
    assert job["request"]["group"] == g["id"] and job["request"]["robust"] == "worst"
    res = job["result"]
    assert res["group"] == {"id": g["id"], "name": g["name"]} and res["robust"]["mode"] == "worst"
    tuning = [m for m in g["members"] if not m["held_out"]]
    assert [m["trajectory"] for m in res["members"]] == [m["trajectory"] for m in tuning]
    (held,) = res["held_out"]
    assert held["trajectory"] == g["members"][2]["trajectory"]
    body = {"params": res["params"], "simulator": "vms", "margin": 0.9, "max_points": 100}
    for m in [*res["members"], held]:  # every member's figures are the drive of the result on it
        dm = client.post("/api/drive", json={"trajectory": m["trajectory"], **body}).json()["metrics"]
        assert m["emc"] == pytest.approx(dm["emc"], rel=1e-6), m["trajectory"]
        assert m["feasible"] == dm["feasible"]
    assert res["held_out_feasible"] == held["feasible"]
    # the worst case over the tuning members is the objective
    assert res["robust"]["objective"] == pytest.approx(max(m["emc"] for m in res["members"]), rel=1e-6)
    if res["feasible"]:
        ps = client.get(f"/api/parameter-sets/{res['parameter_set_id']}").json()
        assert ps["name"] == f"optimized-{g['id']}-{jid}"
