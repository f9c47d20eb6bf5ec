"""POST /api/omct and the OMCT CLI, against a real server and the real command line."""

from __future__ import annotations

import csv
import json

import httpx
import pytest
from mt_server import ServerProcess

from server.cli import main


@pytest.fixture(scope="module")
def client(api_server: ServerProcess) -> httpx.Client:
    with httpx.Client(base_url=api_server.url, timeout=60.0) as c:
        yield c


def test_omct_a_and_b_with_the_example_criteria(client: httpx.Client) -> None:
    r = client.post("/api/omct", json={"params": "shuttle-standard", "compare": "shuttle-optimised",
                                       "simulator": "vms", "criteria": "example-illustrative"})
    assert r.status_code == 200, r.text
    d = r.json()
    assert [t["number"] for t in d["tests"]] == list(range(1, 11))
    t1 = d["tests"][0]
    assert t1["name"] == "pitch" and len(t1["gain"]) == 12 and len(t1["phase_deg"]) == 12
    assert t1["gain_unit"] == "rad/rad" and d["tests"][6]["gain_unit"] == "g/rad"
    assert any(x is not None for x in t1["in_band"])       # the example has bands for test 1
    assert d["tests"][7]["in_band"] == [None] * 12           # ... and none for test 8
    assert d["criteria"]["illustrative"] is True
    assert set(t1["kp"]) == {"K", "P", "fidelity"}
    assert d["compare"]["params"]["name"] and len(d["compare"]["tests"]) == 10
    assert d["compare"]["tests"][0]["gain"] != t1["gain"]  # B is another set


def test_omct_pure_filter_and_inline_set(client: httpx.Client) -> None:
    ps = {"name": "u", "axes": {a: {"gain": 0.75, "washout": 0.3} for a in
                                ("surge", "sway", "heave", "roll", "pitch", "yaw")}}
    d = client.post("/api/omct", json={"params": ps, "pure_filter": True}).json()
    assert d["pure_filter"] is True
    assert d["tests"][0]["kp"]["K"] == pytest.approx(0.748, abs=0.01)   # domain 1.4: K = 0.748, P = 24.8
    assert d["tests"][0]["kp"]["P"] == pytest.approx(24.8, abs=0.3)
    assert max(d["tests"][6]["gain"]) < 1e-9


@pytest.mark.parametrize("body,status,pattern", [
    ({"params": "nope"}, 404, "parameter set 'nope' not found"),
    ({"params": "shuttle-standard", "criteria": "/etc/passwd"}, 404, "criteria '/etc/passwd' not found"),
    ({"params": "shuttle-standard", "criteria": {"tests": {"11": [{"frequency_rad_s": 1.0,
                                                                   "gain": {"lower": 0, "upper": 1}}]}}},
     422, "criteria.tests.11: unknown test number"),
    ({"params": "shuttle-standard", "criteria": {"tests": {"1": [{"frequency_rad_s": 1.0,
                                                                  "gain": {"lower": 2, "upper": 1}}]}}},
     422, r"criteria.tests.1\[0\].gain: lower 2 > upper 1"),
    ({"params": "shuttle-standard", "amplitudes": {"3": [0.01]}}, 422, "amplitudes.3 must be 12"),
    ({"params": "shuttle-standard", "rotational_input": "sideways"}, 422, "rotational_input"),
    ({"params": "shuttle-standard", "extra": 1}, 422, "extra"),
])
def test_omct_bad_input(client: httpx.Client, body: dict, status: int, pattern: str) -> None:  # type: ignore[type-arg]
    r = client.post("/api/omct", json=body)
    assert r.status_code == status, r.text
    import re
    assert re.search(pattern, r.text), r.text


def test_omct_criteria_list(client: httpx.Client) -> None:
    d = client.get("/api/omct/criteria").json()
    assert [c["name"] for c in d["shipped"]] == ["example-illustrative"]


def test_cli_omct(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    out = tmp_path / "omct.csv"
    rc = main(["omct", "--params", "sample_trajectories/shuttle_standard.json", "--simulator", "vms",
               "--criteria", "example-illustrative", "--out", str(out)])
    assert rc == 0
    d = json.loads(capsys.readouterr().out)
    assert [t["number"] for t in d["tests"]] == list(range(1, 11))
    for t in d["tests"]:
        for key in ("name", "frequencies_rad_s", "gain", "phase_deg", "nonlinear", "in_band", "gain_unit"):
            assert key in t
    assert d["tests"][0]["amplitude_unit"] == "deg" and d["tests"][0]["amplitude"][0] == pytest.approx(1.0)
    rows = list(csv.reader(out.open()))
    assert rows[0][:3] == ["test", "name", "frequency [rad/s]"] and len(rows) == 1 + 120
    rc = main(["omct", "--params", "sample_trajectories/shuttle_standard.json", "--pure-filter", "--units", "si"])
    d = json.loads(capsys.readouterr().out)
    assert rc == 0 and d["pure_filter"] and d["tests"][0]["amplitude_unit"] == "rad"
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"tests": {"2": [{"frequency_rad_s": 0.3, "gain": {"lower": 0, "upper": 1}}]}}))
    assert main(["omct", "--params", "sample_trajectories/shuttle_standard.json", "--criteria", str(bad)]) == 2
    assert "is not an OMCT frequency" in capsys.readouterr().err
