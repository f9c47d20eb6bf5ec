"""``motiontune base-emulator``: a Moog MB-E (DOF mode) emulator with its state machine, for tests and demos.

It listens on 127.0.0.1:PORT (or --host), answers every message 100 with a message 200 carrying
DOF feedback (the pose it holds), and runs the MB-E states: initialising -> ready; ready -> engaged
on Engage (Engage in any other state is ignored and counted); engaged -> parking on Disengage
(the base then settles: parking -> ready after --park-s); engaged -> fault 1 when the stream goes
silent for --silence-packets declared periods (a real base alarms after about 50) or when a pose is
outside the envelope (the simulator's position limits) or jumps farther in one packet than the
velocity limit allows (with 20 % and float32 slack).  With --kind 6dof2000e it reads the 32-byte
6DOF2000E command instead (engage 180, park 210, reset 160, start 175, new position 130) and answers
with the 2000E's 40-byte response (its states: idle 1, engaged 3, parking 7, fault 8; docs/live.md).

--log FILE writes one CSV row per command received (time, sequence, command word, state after it,
the six pose values in the base's order); at the end one JSON summary goes to stdout.
"""

from __future__ import annotations

import json
import math
import signal
import socket
import sys
import time
from typing import Any

import numpy as np

from motioncore.live import PacketError, moog
from motioncore.params import Simulator

_MBE_ORDER_LIMITS = (3, 4, 5, 0, 1, 2)   # base order roll, pitch, yaw, x, y, heave -> our axis index


class Emulator:
    def __init__(self, host: str, port: int, kind: str, sim: Simulator, silence_packets: int = 50,
                 park_s: float = 0.5, log_path: str | None = None) -> None:
        self.kind = kind
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind((host, port))
        self.sock.settimeout(0.005)
        self.port = self.sock.getsockname()[1]
        lim = sim.limits
        self.pos_lim = np.array([lim[i].position for i in _MBE_ORDER_LIMITS])
        self.vel_lim = np.array([lim[i].velocity for i in _MBE_ORDER_LIMITS])
        self.silence_packets = silence_packets
        self.park_s = park_s
        self.state = 0
        self.t0 = time.monotonic()
        self.seq = 0
        self.pose: tuple[float, ...] = (0.0,) * 6
        self.rate = 60 if kind == "6dof2000e" else 100
        self.last_rx = math.nan
        self.last_seq: int | None = None
        self.t_park = 0.0
        self.transitions: list[dict[str, Any]] = []
        self.received = 0
        self.refused: dict[str, int] = {}
        self.engage_ignored = 0
        self.duplicates = 0
        self.fault_reason = ""
        self.log = open(log_path, "w", encoding="utf-8") if log_path else None  # noqa: SIM115
        if self.log:
            self.log.write("t,seq,command,state,b0,b1,b2,b3,b4,b5\n")
        self.peer: tuple[str, int] | None = None
        self._stop = False

    def _to(self, state: int, reason: str) -> None:
        t = time.monotonic() - self.t0
        self.transitions.append({"t": round(t, 4), "from": moog.MBE_STATES[self.state], "to": moog.MBE_STATES[state],
                                 "reason": reason})
        sys.stderr.write(f"base-emulator: {moog.MBE_STATES[self.state]} -> {moog.MBE_STATES[state]} ({reason})\n")
        self.state = state

    def _fault(self, reason: str) -> None:
        self.fault_reason = reason
        self._to(8, reason)

    def _decode(self, pkt: bytes) -> tuple[int, int, int, tuple[float, ...]]:
        if self.kind == "mbe":
            m = moog.decode_100(pkt)
            return m.seq, m.command, m.rate_hz, m.pose
        word, pose = moog.decode_2000e(pkt)
        cmd = {180: 1, 210: 2, 160: 3, 175: 4}.get(word, 0)
        self.seq2000 = getattr(self, "seq2000", 0) + 1
        return self.seq2000, cmd, 60, pose

    def _check_pose(self, pose: tuple[float, ...], dt: float) -> str | None:
        p = np.asarray(pose)
        if not np.all(np.isfinite(p)):
            return "non-finite pose"
        over = np.abs(p) > self.pos_lim * (1 + 1e-6) + 1e-6
        if np.any(over):
            k = int(np.argmax(over))
            return f"pose channel {k} = {p[k]:.4g} outside +-{self.pos_lim[k]:.4g}"
        step = np.abs(p - np.asarray(self.pose))
        allowed = self.vel_lim * dt * 1.2 + 1e-5
        if np.any(step > allowed):
            k = int(np.argmax(step / allowed))
            return f"pose channel {k} jumped {step[k]:.4g} in one packet (allowed {allowed[k]:.4g})"
        return None

    def handle(self, pkt: bytes, addr: tuple[str, int], now: float) -> None:
        try:
            seq, cmd, rate, pose = self._decode(pkt)
        except PacketError as e:
            self.refused[e.reason] = self.refused.get(e.reason, 0) + 1
            return
        if self.last_seq is not None and seq == self.last_seq:
            self.duplicates += 1
            return
        self.last_seq = seq
        self.received += 1
        self.peer = addr
        self.rate = rate
        self.last_rx = now
        if self.state == 1:
            if cmd == 1:
                self._to(3, "engage")
                self.pose = (0.0,) * 6
        elif self.state == 3:
            if cmd == 2:
                far = max(abs(v) for v in pose)
                self._to(4, "disengage" + (f" (pose {far:.4g} from neutral)" if far > 1e-4 else ""))
                self.t_park = now
            else:
                bad = self._check_pose(pose, 1.0 / rate)
                if bad:
                    self._fault(bad)
                else:
                    self.pose = tuple(pose)
        elif self.state in moog.MBE_FAULT_STATES and cmd == 3:
            self._to(1, "reset")
        elif cmd == 1:
            self.engage_ignored += 1
        if self.log:
            self.log.write(f"{now - self.t0:.6f},{seq},{cmd},{self.state}," + ",".join(f"{v:.9g}" for v in pose) + "\n")
        self.seq += 1
        at_home = self.state in (1, 0, 4)
        if self.kind == "mbe":
            reply = moog.encode_200(self.seq, self.state, self.rate, self.pose, discrete_io=2 if at_home else 0)
        else:   # the 2000E numbers parking 7 (the MB-E 4); the others are the same here
            reply = moog.encode_2000e_response(7 if self.state == 4 else self.state, self.pose,
                                               discrete_io=1 if at_home else 0)
        try:
            self.sock.sendto(reply, addr)
        except OSError:
            pass

    def housekeeping(self, now: float) -> None:
        if self.state == 0 and now - self.t0 >= 0.2:
            self._to(1, "initialised")
        if self.state == 4 and now - self.t_park >= self.park_s:
            self.pose = (0.0,) * 6
            self._to(1, "settled")
        if self.state == 3 and not math.isnan(self.last_rx):
            silent = now - self.last_rx
            if silent > self.silence_packets / self.rate:
                self._fault(f"silent stream: no command for {silent * 1e3:.0f} ms "
                            f"({self.silence_packets} periods at {self.rate} Hz)")

    def run(self, duration: float | None) -> None:
        end = self.t0 + duration if duration else math.inf
        buf = bytearray(2048)
        while not self._stop and time.monotonic() < end:
            try:
                n, addr = self.sock.recvfrom_into(buf)
                now = time.monotonic()
                self.handle(bytes(buf[:n]), addr, now)
            except TimeoutError:
                now = time.monotonic()
            except OSError:
                now = time.monotonic()
            self.housekeeping(now)
        if self.log:
            self.log.close()

    def summary(self) -> dict[str, Any]:
        return {"received": self.received, "refused": self.refused, "duplicates": self.duplicates,
                "engage_ignored": self.engage_ignored, "state": moog.MBE_STATES[self.state],
                "transitions": self.transitions, "fault": self.fault_reason or None}


def run_emulator(host: str, port: int, kind: str, sim: Simulator, duration: float | None, log_path: str | None,
                 silence_packets: int, park_s: float) -> int:
    emu = Emulator(host, port, kind, sim, silence_packets, park_s, log_path)

    def _term(_sig: int, _frm: Any) -> None:
        emu._stop = True

    signal.signal(signal.SIGTERM, _term)
    signal.signal(signal.SIGINT, _term)
    sys.stderr.write(f"base-emulator: {kind} listening on {host}:{emu.port}\n")
    sys.stderr.flush()
    emu.run(duration)
    sys.stdout.write(json.dumps(emu.summary()) + "\n")
    return 0
