"""Optimisation results in words (issue 26, item 7): an optimise job's result on a real server
carries user-facing labels for every internal parameter and constraint name it uses, a summary line
without internal names, and its progress says the worst constraint in words."""

from __future__ import annotations

import re
import time
from collections.abc import Iterator
from typing import Any

import httpx
import pytest
from mt_server import ServerProcess, csv_bytes

from motioncore.labels import constraint_label, parameter_label, worst_constraint_text

CEILING_S = 300.0  # last-resort bound on waiting for a job (loaded machine); never a speed budget


@pytest.fixture(scope="module")
def client(tmp_path_factory: pytest.TempPathFactory) -> Iterator[httpx.Client]:
    s = ServerProcess(tmp_path_factory.mktemp("mt-labels") / "data").start()
    try:
        with httpx.Client(base_url=s.url, timeout=60.0) as c:
            yield c
    finally:
        s.stop()


def test_labels_of_the_internal_names() -> None:
    assert parameter_label("tilt.surge.max_tilt_rad") == "surge tilt: largest tilt angle (rad)"
    assert parameter_label("pitch.washout") == "pitch washout frequency \u03a9 (rad/s)"
    assert constraint_label("leg_stroke.leg3") == "leg 3 stroke during the run"
    assert constraint_label("travel_tail.heave") == "heave travel during the settling tail"
    assert worst_constraint_text(-0.0262) == "every limit met; the tightest has 2.6 % to spare"
    assert worst_constraint_text(0.15, "travel.surge") == "a limit (surge travel during the run) is exceeded by 15.0 %"
    assert worst_constraint_text(float("nan")) is None


def _narrow_vms(client: httpx.Client) -> dict[str, Any]:
    """The vms simulator with a 0.1 mm surge rail: no parameter set can be feasible on it."""
    vms = client.get("/api/simulators/vms").json()["body"]
    lim = dict(vms["limits"], surge=dict(vms["limits"]["surge"], position_m=1e-4))
    return dict(vms, name="vms-narrow", limits=lim)


def test_an_optimise_result_names_things_for_a_person(client: httpx.Client) -> None:
    r = client.post("/api/trajectories", files={"file": ("labels.csv", csv_bytes(4.0, 50.0), "text/csv")})
    assert r.status_code == 201, r.text
    r = client.post("/api/jobs", json={"kind": "optimize", "trajectory": r.json()["id"], "method": "local",
                                       "simulator": _narrow_vms(client), "start": "paper-illustrative"})
    assert r.status_code in (200, 201, 202), r.text
    jid = r.json()["id"]
    deadline = time.monotonic() + CEILING_S
    while (job := client.get(f"/api/jobs/{jid}").json())["status"] in ("queued", "running"):
        assert time.monotonic() < deadline, job
        time.sleep(0.5)
    res = job["result"]
    assert res is not None and res["status"] == "infeasible", job
    labels = res["labels"]
    for name in res["rules"]["parameters"]:
        assert labels["parameters"][name] == parameter_label(name) != name, name
    for name in res["rules"]["constraints"]:
        assert labels["constraints"][name] == constraint_label(name) != name, name
    assert labels["at_bounds"] == [parameter_label(p) for p in res["at_bounds"]]
    # the summary says what the message says, without internal names or a bare constraint value
    assert "worst constraint" in res["message"] and "worst constraint" not in res["summary"], res["summary"]
    assert re.search(r"a limit is exceeded by \d+\.\d %", res["summary"]), res["summary"]
    internal = set(res["rules"]["parameters"]) | set(res["rules"]["constraints"])
    assert not [w for w in re.findall(r"[a-z_]+(?:\.[a-z0-9_]+)+", res["summary"]) if w in internal], res["summary"]
    assert "surge travel during the run" in res["summary"], res["summary"]
    # progress: the worst constraint in words beside its value
    prog = job["progress"]
    if prog.get("worst_constraint") is not None:
        assert prog["worst_constraint_text"] == worst_constraint_text(prog["worst_constraint"]), prog
