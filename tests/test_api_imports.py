"""Imports that guide (issue 26, item 4), against a real server: a known log uploaded without its
preset is told so first; the rate-smoothing warning gives the window actually applied; durations and
rates are answered rounded; the same file uploaded twice is named apart."""

from __future__ import annotations

import re
from collections.abc import Iterator
from pathlib import Path

import httpx
import numpy as np
import pytest
from mt_server import HEADER, ServerProcess

DATA = Path(__file__).resolve().parent / "data"


@pytest.fixture(scope="module")
def client(tmp_path_factory: pytest.TempPathFactory) -> Iterator[httpx.Client]:
    s = ServerProcess(tmp_path_factory.mktemp("mt-imports") / "data").start()
    try:
        with httpx.Client(base_url=s.url, timeout=60.0) as c:
            yield c
    finally:
        s.stop()


def _upload(client: httpx.Client, filename: str, data: bytes, **form: str) -> httpx.Response:
    return client.post("/api/trajectories", files={"file": (filename, data, "text/csv")}, data=form)


def test_a_flightgear_log_without_its_preset_is_told_first(client: httpx.Client) -> None:
    n = len(client.get("/api/trajectories").json())
    r = _upload(client, "fg.csv", (DATA / "flightgear_log.csv").read_bytes())
    assert r.status_code == 422, r.text
    d = r.json()["detail"]
    first = d.split("; also ")[0]
    assert first.startswith("row 1: the file is not a canonical trajectory CSV"), d
    assert "mapping preset 'flightgear'" in first and "mapping=flightgear on upload" in first, d
    assert d.count("mapping preset 'flightgear'") == 1, d  # said once, not under every problem
    assert len(client.get("/api/trajectories").json()) == n  # nothing stored


def test_the_smoothing_warning_gives_the_window_applied(client: httpx.Client) -> None:
    """The FlightGear sample is 50 Hz: the 0.05 s asked is 5 samples (the least), 0.08 s."""
    r = _upload(client, "fg-mapped.csv", (DATA / "flightgear_log.csv").read_bytes(), mapping="flightgear")
    assert r.status_code == 201, r.text
    w = [x for x in r.json()["warnings"] if "differentiated" in x]
    assert len(w) == 3 and all("0.08 s window: 5 samples; 0.05 s asked" in x for x in w), w
    client.delete(f"/api/trajectories/{r.json()['id']}")


def test_durations_and_rates_are_answered_rounded(client: httpx.Client) -> None:
    """A 10 Hz file whose times are sums of 0.1 (852.7000000001939 s, 9.999999999997726 Hz computed)."""
    t = np.cumsum(np.full(8528, 0.1)) - 0.1
    assert t[-1] != 852.7  # the float noise this test is about
    rows = "".join(f"{float(x)!r},0,0,-32.174,0,0,0\n" for x in t)
    r = _upload(client, "noisy-clock.csv", (HEADER + rows).encode())
    assert r.status_code == 201, r.text
    for body in (r.json(), next(m for m in client.get("/api/trajectories").json() if m["id"] == r.json()["id"]),
                 client.get(f"/api/trajectories/{r.json()['id']}", params={"max_points": 10}).json()):
        assert body["duration_s"] == 852.7 and body["rate_hz"] == 10.0, {k: body[k] for k in ("duration_s", "rate_hz")}
    client.delete(f"/api/trajectories/{r.json()['id']}")


def test_the_same_file_twice_is_named_apart(client: httpx.Client) -> None:
    t = np.arange(0, 5, 0.01)
    data = (HEADER + "".join(f"{x:.2f},0,0,-32.174,0,0,0\n" for x in t)).encode()
    ids = []
    names = []
    for _ in range(3):
        r = _upload(client, "twice.csv", data)
        assert r.status_code == 201, r.text
        ids.append(r.json()["id"])
        names.append(r.json()["name"])
    assert names == ["twice", "twice (2)", "twice (3)"], names
    listed = [m["name"] for m in client.get("/api/trajectories").json()]
    assert len(listed) == len(set(listed)), listed
    assert re.fullmatch(r"twice \(2\)", client.get(f"/api/trajectories/{ids[1]}",
                                                   params={"max_points": 10}).json()["name"])
    for i in ids:
        client.delete(f"/api/trajectories/{i}")
