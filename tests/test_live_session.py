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


def test_session_flies_the_operational_limiter_and_stays_inside(tmp_path: Path) -> None:
    """A base flies what no optimisation saw: the session's drive always runs the operational limiter.
    A sustained surge push with gain 1 and a slow washout would carry the optimiser-mode drive far past
    the surge travel (checked offline below); flown live, every command stays inside the limit, the
    envelope guard never trips, and the base parks cleanly (before, the live drive ran the simulator's
    own 'optimizer' mode, with no position stage, and the guard parked a tuned set 2 s into a flight)."""
    import csv
    from dataclasses import replace

    n = 1200
    t = np.arange(n) / 100.0
    acc = np.zeros((n, 6))
    acc[:, 2] = -mc.G0
    acc[:, 0] = 2.5 * (t > 1.0)                # 2.5 m/s^2 from 1 s on
    mc.write_trajectory(mc.Trajectory(t, acc), tmp_path / "in.csv", units="si")
    sim = mc.load_simulator("vms")
    ps = mc.ParameterSet((1.0, 0.5, 0.5, 0.5, 0.5, 0.5), (0.1, 1.0, 1.0, 1.0, 1.0, 1.0))
    xmax = sim.limits[0].position
    free = mc.drive(mc.Trajectory(t, acc), ps, replace(sim, limiter_mode="optimizer"))
    assert np.max(np.abs(free.position[:, 0])) > 1.5 * xmax     # the push is far beyond the travel
    emu = Emulator("127.0.0.1", 0, "mbe", sim, log_path=str(tmp_path / "emu.csv"))
    th = threading.Thread(target=emu.run, args=(120.0,), daemon=True)
    th.start()
    out = MoogOutput("mbe", "127.0.0.1", emu.port, 100, AxisMap())
    s = LiveSession(ps, sim, ReplayInput(str(tmp_path / "in.csv")), out, SessionConfig(rate_hz=100, record=None))
    assert s.sim.limiter_mode == "operational"
    s.start()
    end = time.monotonic() + 300 * timeout_factor()
    while s.safety.state != "running" and time.monotonic() < end:
        time.sleep(0.05)
    while s.snapshot()["packets_out"] <= 1000 and time.monotonic() < end and s.safety.state == "running":
        time.sleep(0.05)
    s.park()
    assert s.join(120 * timeout_factor())
    emu._stop = True
    th.join(10)
    summ = s.summary()
    assert summ["guard_events"] == [], summ["guard_events"]
    assert [x["to"] for x in summ["states"]] == ["engaging", "running", "returning", "parked"]
    assert summ["states"][2]["reason"] == "park requested"
    assert emu.fault_reason == ""
    with (tmp_path / "emu.csv").open() as f:
        surge = np.array([float(r["b3"]) for r in csv.DictReader(f)])   # MB-E x: our surge
    assert np.max(np.abs(surge)) <= xmax * (1 + 2.0 ** -23) + 1e-9    # float32 on the wire
    assert np.max(np.abs(surge)) > 0.9 * xmax                         # it did go to the limit
