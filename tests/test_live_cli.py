"""The `live` and `base-emulator` commands: bad arguments exit 2 naming the option (``main`` in this
process); a replayed trajectory runs through a real live process into a real emulator and parks (exit 0,
JSON summary on stdout)."""

from __future__ import annotations

import json
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from mt_testutil import run_cli

import motioncore as mc

ROOT = Path(__file__).resolve().parent.parent
PY = sys.executable


def _run(*args: str, timeout: float = 600) -> subprocess.CompletedProcess[str]:
    return subprocess.run([PY, "-m", "server.cli", *args], cwd=ROOT, capture_output=True, text=True, timeout=timeout)


@pytest.mark.parametrize(("swap", "words"), [
    ({"--input": "udp://1.2.3.4:5"}, "--input 'udp://1.2.3.4:5': unknown scheme 'udp'"),
    ({"--input": "fgnetfdm://127.0.0.1:99999"}, "port 1..65535"),
    ({"--output": "mbe://127.0.0.1"}, "--output"),
    ({"--rate": "5"}, "--rate 5: must be 10..2000"),
    ({"--output": "6dof2000e://127.0.0.1:7"}, "6DOF2000E runs at 60 Hz"),
    ({"--loss-timeout-ms": "nan"}, "--loss-timeout-ms"),
    ({"--axis-map": "x,y"}, "--axis-map"),
    ({"--output": "template://udp/127.0.0.1:9"}, "--template"),
    ({"--params": "/nonexistent.json"}, "params"),
])
def test_bad_arguments_exit_2_naming_the_option(swap: dict[str, str], words: str, tmp_path: Path) -> None:
    (tmp_path / "set.json").write_text(json.dumps({"axes": {a: {"gain": 0.5, "washout": 1.0} for a in
                                                            ("surge", "sway", "heave", "roll", "pitch", "yaw")}}))
    opts = {"--input": "fgnetfdm://127.0.0.1:5599", "--output": "mbe://127.0.0.1:7000",
            "--params": str(tmp_path / "set.json"), "--simulator": "vms", "--rate": "100"}
    opts.update(swap)
    p = run_cli("live", *[x for kv in opts.items() for x in kv])   # in this process: refused before it starts
    assert p.returncode == 2, p.stderr
    assert words in p.stderr and p.stdout == ""


@pytest.mark.slow   # a real live process into a real emulator, in real time (not --fast)
def test_replay_into_the_emulator_parks_and_reproduces(tmp_path: Path) -> None:
    """replay:// streams a stored trajectory in real time (the sample double pulse, 100 Hz, cut to 6 s)."""
    t = np.arange(600) / 100.0
    acc = np.zeros((600, 6))
    acc[:, 2] = -mc.G0
    acc[(t > 1) & (t < 2), 0] = 1.0          # a surge pulse of 1 m/s^2
    acc[(t > 3) & (t < 3.5), 4] = 0.2        # a pitch pulse of 0.2 rad/s^2
    mc.write_trajectory(mc.Trajectory(t, acc), tmp_path / "in.csv", units="si")
    (tmp_path / "set.json").write_text(json.dumps({"axes": {a: {"gain": 0.5, "washout": 1.0} for a in
                                                            ("surge", "sway", "heave", "roll", "pitch", "yaw")}}))
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    emu = subprocess.Popen([PY, "-m", "server.cli", "base-emulator", "--port", str(port), "--duration", "200",
                            "--log", str(tmp_path / "emu.csv")], cwd=ROOT, stdout=subprocess.PIPE,
                           stderr=subprocess.DEVNULL, text=True)
    try:
        p = _run("live", "--input", f"replay://{tmp_path / 'in.csv'}", "--output", f"mbe://127.0.0.1:{port}",
                 "--params", str(tmp_path / "set.json"), "--simulator", "vms", "--rate", "100",
                 "--record", str(tmp_path / "rec.csv"))
    finally:
        emu.terminate()
        out, _ = emu.communicate(timeout=30)
    assert p.returncode == 0, p.stderr
    s = json.loads(p.stdout)
    assert [x["to"] for x in s["states"]] == ["engaging", "running", "returning", "parked"]
    assert json.loads(out)["fault"] is None
    rec = mc.read_trajectory(s["recorded"]["path"])
    # what was fed: the replayed rows, held at 100 Hz, after one rest row; each input row at most once
    # more than its neighbours (a tick can fall twice in one row's period on a loaded machine)
    fed = rec.accel
    assert np.max(fed[:, 0]) == pytest.approx(1.0, rel=1e-9) and np.max(fed[:, 4]) == pytest.approx(0.2, rel=1e-9)
    assert np.all(fed[:, 2] == pytest.approx(-mc.G0, rel=1e-9))
    res = mc.drive(rec, mc.load_parameter_set(str(tmp_path / "set.json")), mc.load_simulator(s["recorded"]["simulator"]))
    assert np.max(np.abs(res.position[:, 0])) > 0.01        # the surge pulse moved the cab


def _replay_csv(path: Path, seconds: float = 4.0) -> None:
    n = int(seconds * 100)
    t = np.arange(n) / 100.0
    acc = np.zeros((n, 6))
    acc[:, 2] = -mc.G0
    acc[(t > 0.5) & (t < 1.5), 1] = 0.8        # a sway pulse
    mc.write_trajectory(mc.Trajectory(t, acc), path, units="si")


def _set(path: Path) -> None:
    path.write_text(json.dumps({"axes": {a: {"gain": 0.5, "washout": 1.0} for a in
                                         ("surge", "sway", "heave", "roll", "pitch", "yaw")}}))


@pytest.mark.slow   # a real live process into a real emulator, in real time (not --fast)
def test_6dof2000e_output_into_its_emulator(tmp_path: Path) -> None:
    _replay_csv(tmp_path / "in.csv")
    _set(tmp_path / "set.json")
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    emu = subprocess.Popen([PY, "-m", "server.cli", "base-emulator", "--port", str(port), "--kind", "6dof2000e",
                            "--duration", "200", "--log", str(tmp_path / "emu.csv")], cwd=ROOT,
                           stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    try:
        p = _run("live", "--input", f"replay://{tmp_path / 'in.csv'}", "--output", f"6dof2000e://127.0.0.1:{port}",
                 "--params", str(tmp_path / "set.json"), "--simulator", "vms", "--rate", "60")
    finally:
        emu.terminate()
        out, _ = emu.communicate(timeout=30)
    assert p.returncode == 0, p.stderr
    e = json.loads(out)
    assert e["fault"] is None and [x["to"] for x in e["transitions"]] == ["ready", "engaged", "parking", "ready"]
    import csv
    rows = list(csv.DictReader((tmp_path / "emu.csv").open()))
    words = {int(r["command"]) for r in rows}
    assert words == {0, 1, 2}                  # new position, engage, park (as MB-E words in the log)
    sway = max(abs(float(r["b4"])) for r in rows)   # lateral, read back into the MB-E order's y slot
    assert sway > 1e-3


@pytest.mark.slow   # a real live process into a real emulator, in real time (not --fast)
def test_template_output_over_udp(tmp_path: Path) -> None:
    _replay_csv(tmp_path / "in.csv", 3.0)
    _set(tmp_path / "set.json")
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.bind(("127.0.0.1", 0))
    rx.settimeout(0.5)
    got: list[bytes] = []
    stop = False

    def _recv() -> None:
        while not stop:
            try:
                got.append(rx.recv(256))
            except TimeoutError:
                pass

    import threading
    th = threading.Thread(target=_recv)
    th.start()
    try:
        p = _run("live", "--input", f"replay://{tmp_path / 'in.csv'}", "--output",
                 f"template://udp/127.0.0.1:{rx.getsockname()[1]}", "--template", "[A<y:u10>][B<roll:u10>]\\n",
                 "--params", str(tmp_path / "set.json"), "--simulator", "vms", "--rate", "50")
    finally:
        stop = True
        th.join()
        rx.close()
    assert p.returncode == 0, p.stderr
    import re
    vals = [re.fullmatch(rb"\[A(\d+)\]\[B(\d+)\]\n", g) for g in got]
    assert got and all(vals)
    a = [int(m.group(1)) for m in vals if m]
    assert set(a) - {511, 512}                 # moved off mid-scale (sway pulse), SMC3 10-bit
    assert all(0 <= v <= 1023 for v in a) and abs(a[-1] - 511.5) <= 1   # back at neutral at the end


def _pty_reader(master: int, got: bytearray, stop: list[bool]) -> None:
    import os
    import select

    while not stop[0]:
        r, _, _ = select.select([master], [], [], 0.1)
        if r:
            try:
                got.extend(os.read(master, 4096))
            except OSError:        # the other side closed (EIO on Linux)
                return


def test_template_output_over_serial_to_a_pty_reader() -> None:
    """pyserial opens the pty's slave end like a USB-serial rig; a reader on the master end gets the frames."""
    import os
    import threading

    from motioncore.live import AxisMap
    from server.live.io import Endpoint, TemplateOutput

    pytest.importorskip("serial")
    master, slave = os.openpty()
    got = bytearray()
    stop = [False]
    th = threading.Thread(target=_pty_reader, args=(master, got, stop))
    th.start()
    try:
        out = TemplateOutput(Endpoint("template", os.ttyname(slave), 115200, "serial"), "X<x:d>R<roll:u10>\\n",
                             np.array([0.5, 0.5, 0.5, 0.3, 0.3, 0.3]), AxisMap("x,y,z,roll,pitch,yaw"))
        # x 0.1234 m -> 123 mm; roll +0.15 rad of +-0.3 -> (0.5 + 1) / 2 * 1023 = 767.25 -> 767
        out.send("engage", np.array([0.1234, 0.0, 0.0, 0.15, 0.0, 0.0]))
        out.send("null", np.array([-0.002, 0.0, 0.0, -0.3, 0.0, 0.0]))      # -2 mm; roll at -limit -> 0
        out.close()
        t_end = time.monotonic() + 5
        while len(got) < len(b"X123R767\nX-2R0\n") and time.monotonic() < t_end:
            time.sleep(0.02)
    finally:
        stop[0] = True
        th.join()
        os.close(master)
        os.close(slave)
    assert bytes(got) == b"X123R767\nX-2R0\n"
    assert out.packets == 2 and out.status() == (False, True, False)    # engaged once live said so


def test_live_streams_a_template_over_serial(tmp_path: Path) -> None:
    """`motiontune live --output template://serial/PTY@115200` end to end, the frames read off the pty."""
    import os
    import re
    import threading

    pytest.importorskip("serial")
    _replay_csv(tmp_path / "in.csv", 3.0)
    _set(tmp_path / "set.json")
    master, slave = os.openpty()
    got = bytearray()
    stop = [False]
    th = threading.Thread(target=_pty_reader, args=(master, got, stop))
    th.start()
    try:
        p = _run("live", "--input", f"replay://{tmp_path / 'in.csv'}", "--output",
                 f"template://serial/{os.ttyname(slave)}@115200", "--template", "[A<y:u10>][B<roll:u10>]\\n",
                 "--params", str(tmp_path / "set.json"), "--simulator", "vms", "--rate", "50")
    finally:
        stop[0] = True
        th.join()
        os.close(master)
        os.close(slave)
    assert p.returncode == 0, p.stderr
    s = json.loads(p.stdout)
    frames = re.findall(rb"\[A(\d+)\]\[B(\d+)\]\n", bytes(got))
    assert len(frames) == s["packets_out"] and bytes(got) == b"".join(
        b"[A%s][B%s]\n" % f for f in frames)       # every frame whole, nothing else on the line
    a = [int(f[0]) for f in frames]
    assert set(a) - {511, 512} and all(0 <= v <= 1023 for v in a) and abs(a[-1] - 511.5) <= 1
