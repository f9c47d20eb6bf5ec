"""The 3D viewer's scene follows the last request (issue 11: a simulator switch always rebuilds the scene;
two quick switches end on the last one).  A real CabViewer with its viser server on a free port."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator

import pytest
from mt_testutil import timeout_factor

import motioncore as mc
from server import viewer as viewer_mod
from server.viewer import CabViewer

TRAJ = "sample_trajectories/double_pulse_surge.csv"


@pytest.fixture(scope="module")
def cab() -> Iterator[CabViewer]:
    v = CabViewer(services=None, port=0)
    v.start()
    yield v
    v.stop()


def _load(v: CabViewer, name: str, ticket: int | None = None) -> dict[str, object]:
    sim = mc.load_simulator(name)
    return v.load_scene(mc.read_trajectory(TRAJ), mc.ParameterSet.uniform(0.3, 0.3), sim,
                        {"trajectory": "t", "params": "p", "simulator": sim.name}, ticket)


def test_each_switch_rebuilds_the_scene(cab: CabViewer) -> None:
    for name in ("hexapod", "vms", "hexapod-ffs", "hexapod", "vms"):
        sc = _load(cab, name)["scene"]
        assert isinstance(sc, dict) and sc["simulator"] == name
        hexa = name != "vms"
        assert sc["envelope"] == ("hexapod" if hexa else "box") and sc["legs"] is hexa
        assert (sc["envelope_segments"] > 100) if hexa else sc["envelope_segments"] == 12
        # the legs stay (or stay away) when the cab moves
        assert cab.set_time(0.5)["scene"]["legs"] is hexa  # type: ignore[index]


def test_a_load_overtaken_by_a_newer_request_is_not_drawn(cab: CabViewer, monkeypatch: pytest.MonkeyPatch) -> None:
    """Two loads in flight (two heavy threads, or one queued): the older, slower one finishes last but
    must not replace the newer scene."""
    real = mc.drive
    in_ffs_drive = threading.Event()

    def slow_for_ffs(traj, params, sim):  # type: ignore[no-untyped-def]
        if sim.name == "hexapod-ffs":
            in_ffs_drive.set()
            time.sleep(1.0)
        return real(traj, params, sim)

    monkeypatch.setattr(viewer_mod.mc, "drive", slow_for_ffs)
    out: dict[str, object] = {}
    # the ffs load takes its ticket and starts its (slow) drive; the vms request arrives once it is in
    # that drive (waited for, not a fixed 0.2 s: a loaded machine may start the thread later than that)
    th = threading.Thread(target=lambda: out.update(ffs=_load(cab, "hexapod-ffs")))
    th.start()
    assert in_ffs_drive.wait(60 * timeout_factor()), "the ffs load never reached its drive"
    last = _load(cab, "vms")
    th.join(10)
    st = cab.state()
    assert st["simulator"] == "vms" and st["scene"]["simulator"] == "vms", st   # type: ignore[index]
    assert st["scene"]["legs"] is False and st["scene"]["envelope"] == "box"  # type: ignore[index]
    assert last["scene"] == st["scene"]
    # a request that is already overtaken when it starts does no drive at all
    calls: list[str] = []
    monkeypatch.setattr(viewer_mod.mc, "drive", lambda t, p, s: calls.append(s.name) or real(t, p, s))
    old = cab.request_scene()
    cab.request_scene()
    _load(cab, "hexapod", old)
    assert calls == [] and cab.state()["scene"]["simulator"] == "vms"  # type: ignore[index]
