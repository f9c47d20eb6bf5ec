"""LiveSession as a server would own it, in process: start, snapshot while running, a parameter switch,
park.  Real UDP on 127.0.0.1 to a real emulator (in a thread), a replayed trajectory as input."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import numpy as np
from mt_testutil import timeout_factor

import motioncore as mc
from motioncore.live import AxisMap
from server.live.emulator import Emulator
from server.live.io import MoogOutput, ReplayInput
from server.live.session import LiveSession, SessionConfig


def test_session_start_snapshot_switch_and_park(tmp_path: Path) -> None:
    t = np.arange(3000) / 100.0
    acc = np.zeros((3000, 6))
    acc[:, 2] = -mc.G0
    acc[:, 0] = 0.5 * np.sin(2 * np.pi * t / 4.0)
    mc.write_trajectory(mc.Trajectory(t, acc), tmp_path / "in.csv", units="si")
    sim = mc.load_simulator("vms")
    emu = Emulator("127.0.0.1", 0, "mbe", sim, log_path=str(tmp_path / "emu.csv"))
    th = threading.Thread(target=emu.run, args=(120.0,), daemon=True)
    th.start()
    a, b = mc.ParameterSet.uniform(0.4, 1.0), mc.ParameterSet.uniform(0.6, 0.8)
    out = MoogOutput("mbe", "127.0.0.1", emu.port, 100, AxisMap())
    s = LiveSession(a, sim, ReplayInput(str(tmp_path / "in.csv")), out, SessionConfig(rate_hz=100, record=None))
    s.start()
    end = time.monotonic() + 300 * timeout_factor()
    while s.safety.state != "running" and time.monotonic() < end:
        time.sleep(0.05)
    # 100 packets (1 s at 100 Hz) waited for, not a fixed 2 s: a loaded machine may send them later
    while s.snapshot()["packets_out"] <= 100 and time.monotonic() < end:
        time.sleep(0.05)
    snap = s.snapshot()
    assert snap["state"] == "running" and snap["packets_out"] > 100 and set(snap["pose"]) == set(mc.AXES)
    s.switch_params(b)
    while s.params is not b and time.monotonic() < end:   # taken at the next tick
        time.sleep(0.01)
    assert s.params is b                      # taken at a tick
    s.park()
    assert s.join(120 * timeout_factor())
    emu._stop = True
    th.join(10)
    summ = s.summary()
    assert [x["to"] for x in summ["states"]] == ["engaging", "running", "returning", "parked"]
    assert summ["states"][2]["reason"] == "park requested" and summ["guard_events"] == []
    assert emu.fault_reason == "" and [x["to"] for x in emu.transitions][-2:] == ["parking", "ready"]


def test_session_falls_back_quietly_when_sched_fifo_is_refused(tmp_path: Path, monkeypatch: object) -> None:
    """A machine that refuses SCHED_FIFO (no root, no rtprio limit): the session runs anyway on the normal
    scheduler, says so in summary()["realtime"], and still parks; the messages reach ``log`` in order."""
    import os

    import pytest

    t = np.arange(300) / 100.0
    acc = np.zeros((300, 6))
    acc[:, 2] = -mc.G0
    mc.write_trajectory(mc.Trajectory(t, acc), tmp_path / "in.csv", units="si")
    sim = mc.load_simulator("vms")
    emu = Emulator("127.0.0.1", 0, "mbe", sim)
    th = threading.Thread(target=emu.run, args=(120.0,), daemon=True)
    th.start()

    def refuse(*_a: object) -> None:
        raise PermissionError(1, "Operation not permitted")

    assert isinstance(monkeypatch, pytest.MonkeyPatch)
    monkeypatch.setattr(os, "sched_setscheduler", refuse)
    msgs: list[str] = []
    out = MoogOutput("mbe", "127.0.0.1", emu.port, 100, AxisMap())
    s = LiveSession(mc.ParameterSet.uniform(0.4, 1.0), sim, ReplayInput(str(tmp_path / "in.csv")), out,
                    SessionConfig(rate_hz=100, spin_s=2e-4, cpu=0), log=msgs.append)
    s.start()
    assert s.join(300)
    emu._stop = True
    th.join(10)
    summ = s.summary()
    rt = summ["realtime"]
    assert rt["policy"] == "SCHED_OTHER (SCHED_FIFO refused: Operation not permitted)"
    assert rt["spin_us"] == 200.0 and rt["cpu"] == 0
    assert summ["final_state"] == "parked" and summ["error"] is None
    assert [m.split(" at ")[0] for m in msgs] == ["state parked -> engaging", "state engaging -> running",
                                                  "state running -> returning", "state returning -> parked"]
