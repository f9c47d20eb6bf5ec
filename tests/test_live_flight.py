"""The Done-when of issue 23: a real JSBSim aircraft, paced in real time, streams FGNetFDM over loopback
through a real ``motiontune live`` process into a real ``motiontune base-emulator`` process.

Scenario 1 (about 22 s of flight): the flight ends, the input goes silent, live washes out, ramps to
neutral and parks; every command the emulator received is inside the envelope; the offline drive of
the recording equals the poses sent to float32 precision.
Scenario 2 (about 20 s): SIGTERM to live mid-flight parks the base; a second live session engages
again and is killed with SIGKILL: the emulator faults on the silent stream.
"""

from __future__ import annotations

import csv
import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from mt_testutil import timeout_factor

import motioncore as mc

PY = sys.executable
ROOT = Path(__file__).resolve().parent.parent
PARAMS = {"axes": {a: {"gain": 0.4, "washout": 1.0} for a in ("surge", "sway", "heave", "roll", "pitch", "yaw")}}


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _spawn(args: list[str], out: Path, err: Path) -> subprocess.Popen[bytes]:
    return subprocess.Popen([PY, *args], cwd=ROOT, stdout=out.open("wb"), stderr=err.open("wb"))


def _emu_rows(path: Path) -> list[dict[str, float]]:
    with path.open() as f:
        return [{k: float(v) for k, v in r.items()} for r in csv.DictReader(f)]


def _wait(cond, ceiling: float, what: str) -> None:  # type: ignore[no-untyped-def]
    end = time.monotonic() + ceiling
    while not cond():
        if time.monotonic() > end:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.05)


def _inside_envelope(rows: list[dict[str, float]]) -> None:
    sim = mc.load_simulator("vms")
    lim = np.array([sim.limits[i].position for i in (3, 4, 5, 0, 1, 2)])   # MB-E order roll, pitch, yaw, x, y, heave
    poses = np.array([[r[f"b{k}"] for k in range(6)] for r in rows])
    assert np.all(np.isfinite(poses))
    assert np.all(np.abs(poses) <= lim * (1 + 1e-6)), np.abs(poses).max(axis=0) / lim


def test_a_jsbsim_flight_goes_silent_and_parks_and_the_recording_reproduces_the_poses(tmp_path: Path) -> None:
    (tmp_path / "set.json").write_text(json.dumps(PARAMS))
    pin, pout = _free_port(), _free_port()
    emu = _spawn(["-m", "server.cli", "base-emulator", "--port", str(pout), "--duration", "120",
                  "--log", str(tmp_path / "emu.csv")], tmp_path / "emu.json", tmp_path / "emu.err")
    live = _spawn(["-m", "server.cli", "live", "--input", f"fgnetfdm://127.0.0.1:{pin}",
                   "--output", f"mbe://127.0.0.1:{pout}", "--params", str(tmp_path / "set.json"),
                   "--simulator", "vms", "--rate", "100", "--duration", "110", "--record", str(tmp_path / "rec.csv")],
                  tmp_path / "live.json", tmp_path / "live.err")
    try:
        _wait(lambda: "waiting for the base" in (tmp_path / "live.err").read_text(), 600, "live to listen (a first run compiles the drive)")
        sender = subprocess.run([PY, "-m", "server.live.jsbsim_sender", "--port", str(pin), "--duration", "22"],
                                cwd=ROOT, capture_output=True, timeout=120 * timeout_factor())
        assert sender.returncode == 0
        assert live.wait(timeout=90) == 0, (tmp_path / "live.err").read_text()
    finally:
        live.kill()
        emu.send_signal(signal.SIGTERM)
        emu.wait(timeout=30)
    summary = json.loads((tmp_path / "live.json").read_text())
    emus = json.loads((tmp_path / "emu.json").read_text())
    states = [s["to"] for s in summary["states"]]
    assert states == ["engaging", "running", "returning", "parked"], summary["states"]
    assert summary["states"][2]["reason"] == "input lost"
    assert summary["guard_events"] == [] and summary["packets_in"] > 20 * 50   # ~60 Hz for 22 s
    assert emus["fault"] is None and emus["state"] == "ready"
    assert [t["to"] for t in emus["transitions"]] == ["ready", "engaged", "parking", "ready"]
    assert emus["transitions"][2]["reason"] == "disengage"      # no "(pose ... from neutral)": parked at neutral
    rows = _emu_rows(tmp_path / "emu.csv")
    _inside_envelope(rows)
    # the drive rows: the commands after the last Engage, as many as the recording has
    engage_seq = max(int(r["seq"]) for r in rows if r["command"] == 1)
    by_seq = {int(r["seq"]): r for r in rows}
    rec = summary["recorded"]
    n = rec["rows"]
    assert n >= 20 * 100
    sent = np.array([[by_seq[engage_seq + 1 + i][f"b{k}"] for k in range(6)] for i in range(n)])
    traj = mc.read_trajectory(rec["path"])
    sim = mc.load_simulator(rec["simulator"])
    res = mc.drive(traj, mc.load_parameter_set(str(tmp_path / "set.json")), sim)
    assert res.position.shape[0] == n
    offline = res.position[:, [3, 4, 5, 0, 1, 2]]            # our x..yaw -> MB-E roll, pitch, yaw, x, y, heave
    # float32 on the wire: half an ulp of the value, plus the CSV's 10 significant digits carried through the drive
    tol = np.abs(offline) * 2.0 ** -23 + 1e-9
    assert np.all(np.abs(sent - offline) <= tol), np.max(np.abs(sent - offline) / tol)
    assert np.max(np.abs(offline)) > 1e-3                      # the flight moved the cab
    # a smooth park: the last engaged commands creep into neutral no faster than the ramp speeds
    # (20 mm/s, 1 deg/s at 100 Hz), and Disengage goes out at neutral
    eng = np.array([[r[f"b{k}"] for k in range(6)] for r in rows if r["state"] == 3])
    steps = np.abs(np.diff(eng[-50:], axis=0)) / np.array([np.radians(1)] * 3 + [0.02] * 3) * 100.0
    assert steps.max() <= 1.0 + 1e-3
    assert np.max(np.abs(eng[-1])) < 1e-3
    first_dis = next(r for r in rows if r["command"] == 2)
    assert max(abs(first_dis[f"b{k}"]) for k in range(6)) == 0.0


def test_sigterm_parks_the_base_and_after_kill_9_the_emulator_faults(tmp_path: Path) -> None:
    (tmp_path / "set.json").write_text(json.dumps(PARAMS))
    pin, pout = _free_port(), _free_port()
    emu = _spawn(["-m", "server.cli", "base-emulator", "--port", str(pout), "--duration", "150",
                  "--log", str(tmp_path / "emu.csv")], tmp_path / "emu.json", tmp_path / "emu.err")
    sender = subprocess.Popen([PY, "-m", "server.live.jsbsim_sender", "--port", str(pin), "--duration", "60"],
                              cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    args = ["-m", "server.cli", "live", "--input", f"fgnetfdm://127.0.0.1:{pin}", "--output",
            f"mbe://127.0.0.1:{pout}", "--params", str(tmp_path / "set.json"), "--simulator", "vms", "--rate", "100",
            "--duration", "100"]
    try:
        live = _spawn(args, tmp_path / "l1.json", tmp_path / "l1.err")
        _wait(lambda: "engaging -> running" in (tmp_path / "l1.err").read_text(), 600, "live 1 to run")
        time.sleep(8.0)                                         # mid-flight
        live.send_signal(signal.SIGTERM)
        assert live.wait(timeout=60) == 0, (tmp_path / "l1.err").read_text()
        s1 = json.loads((tmp_path / "l1.json").read_text())
        assert [s["to"] for s in s1["states"]] == ["engaging", "running", "returning", "parked"]
        assert s1["states"][2]["reason"] == "park requested" and s1["guard_events"] == []
        _wait(lambda: "parking -> ready" in (tmp_path / "emu.err").read_text(), 10, "the base to settle")
        live2 = _spawn(args, tmp_path / "l2.json", tmp_path / "l2.err")
        _wait(lambda: "engaging -> running" in (tmp_path / "l2.err").read_text(), 600, "live 2 to run")
        time.sleep(3.0)
        live2.send_signal(signal.SIGKILL)
        live2.wait(timeout=10)
        _wait(lambda: "silent stream" in (tmp_path / "emu.err").read_text(), 10, "the emulator to fault")
    finally:
        for p in (sender,):
            p.kill()
        emu.send_signal(signal.SIGTERM)
        emu.wait(timeout=30)
    emus = json.loads((tmp_path / "emu.json").read_text())
    assert [t["to"] for t in emus["transitions"]] == ["ready", "engaged", "parking", "ready", "engaged", "fault 1"]
    assert emus["transitions"][2]["reason"] == "disengage"      # parked at neutral after SIGTERM
    assert "silent stream" in emus["fault"]
    _inside_envelope(_emu_rows(tmp_path / "emu.csv"))
    assert os.path.getsize(tmp_path / "l2.json") == 0           # killed: no summary
