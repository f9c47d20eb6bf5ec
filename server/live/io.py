"""Sockets and files of a live session: inputs (FGNetFDM, X-Plane DATA, replay) and outputs (MB-E,
6DOF2000E, template over UDP or serial).  Each is polled by the loop without blocking."""

from __future__ import annotations

import math
import re
import socket
import struct
import time
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
import numpy.typing as npt

from motioncore.live import AxisMap, InputFeed, PacketError, Telemetry, fgnetfdm, moog, xplane
from motioncore.live.template import Template

FloatArray = npt.NDArray[np.float64]
_SO_TIMESTAMPNS = getattr(socket, "SO_TIMESTAMPNS", 35)
_NUM = re.compile(r"(?<![/\w])-?\d[\d.]*(?:e[+-]?\d+)?")


@dataclass
class Endpoint:
    scheme: str
    host: str
    port: int
    path: str = ""


def parse_url(url: str, schemes: tuple[str, ...], what: str) -> Endpoint:
    """``scheme://HOST:PORT`` (or ``replay://FILE``, ``template://...``) -> Endpoint; ValueError naming the option."""
    if "://" not in url:
        raise ValueError(f"{what} {url!r}: write SCHEME://HOST:PORT with SCHEME one of {', '.join(schemes)}")
    scheme, rest = url.split("://", 1)
    if scheme not in schemes:
        raise ValueError(f"{what} {url!r}: unknown scheme {scheme!r}; use one of {', '.join(schemes)}")
    if scheme == "replay":
        if not rest:
            raise ValueError(f"{what} {url!r}: name the trajectory CSV, e.g. replay://flight.csv")
        return Endpoint(scheme, "", 0, rest)
    if scheme == "template":
        return _template_endpoint(url, rest, what)
    host, sep, port = rest.rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ValueError(f"{what} {url!r}: write {scheme}://HOST:PORT with a port 1..65535")
    return Endpoint(scheme, host, int(port))


def _template_endpoint(url: str, rest: str, what: str) -> Endpoint:
    # template://udp/HOST:PORT  or  template://serial/DEVICE@BAUD
    kind, _, target = rest.partition("/")
    if kind == "udp":
        host, sep, port = target.rpartition(":")
        if not sep or not port.isdigit() or not 0 < int(port) < 65536:
            raise ValueError(f"{what} {url!r}: write template://udp/HOST:PORT")
        return Endpoint("template", host, int(port), "udp")
    if kind == "serial":
        dev, _, baud = target.partition("@")
        if not dev or not (baud or "115200").isdigit():
            raise ValueError(f"{what} {url!r}: write template://serial/DEVICE@BAUD, e.g. template://serial/COM3@115200")
        return Endpoint("template", dev, int(baud or 115200), "serial")
    raise ValueError(f"{what} {url!r}: write template://udp/HOST:PORT or template://serial/DEVICE@BAUD")


class Input(Protocol):
    packets: int
    refused: dict[str, int]
    duplicates: int

    def poll(self, feed: InputFeed, now: float) -> float | None:
        """Drain what has arrived; the monotonic receipt time of the first new accepted packet, or None."""

    def close(self) -> None: ...


class UdpInput:
    """FGNetFDM or X-Plane DATA packets on a bound UDP socket, timestamped by the kernel on receipt."""

    def __init__(self, kind: str, host: str, port: int) -> None:
        self.kind = kind
        self.decode = fgnetfdm.decode if kind == "fgnetfdm" else xplane.decode
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
        self.sock.bind((host, port))
        self.sock.setblocking(False)
        try:
            self.sock.setsockopt(socket.SOL_SOCKET, _SO_TIMESTAMPNS, 1)
            self.kernel_ts = True
        except OSError:
            self.kernel_ts = False
        self.buf = bytearray(4096)
        self.last = b""
        self.tel = Telemetry()
        self.packets = 0
        self.duplicates = 0
        self.refused: dict[str, int] = {}
        self.port = self.sock.getsockname()[1]

    def poll(self, feed: InputFeed, now: float) -> float | None:
        first: float | None = None
        offset = time.time() - time.monotonic()
        while True:
            try:
                n, anc, _flags, _addr = self.sock.recvmsg_into([self.buf], 64)
            except (BlockingIOError, InterruptedError):
                return first
            self.packets += 1
            t_rx = now
            for level, typ, data in anc:
                if level == socket.SOL_SOCKET and typ == _SO_TIMESTAMPNS and len(data) >= 16:
                    sec, nsec = struct.unpack("ll", data[:16])
                    t_rx = sec + nsec * 1e-9 - offset
            pkt = memoryview(self.buf)[:n]
            if pkt == self.last:
                self.duplicates += 1
                continue
            try:
                self.decode(pkt, self.tel)
            except PacketError as e:
                key = _NUM.sub("N", e.reason.split(",")[0])[:60]   # counted by kind: "size N bytes"
                self.refused[key] = self.refused.get(key, 0) + 1
                continue
            self.last = bytes(pkt)
            feed.push(self.tel, t_rx)
            if first is None:
                first = t_rx
        return first

    def close(self) -> None:
        self.sock.close()


class RrefInput(UdpInput):
    """X-Plane RREF: live subscribes to the datarefs of :data:`~motioncore.live.xplane.RREF_DATAREFS` at
    ``freq_hz`` by sending requests to X-Plane's receive port (HOST:PORT, 49000 by default) from its own
    socket, and X-Plane streams the values back to that socket.  The requests are sent again every
    second while nothing is accepted (X-Plane started later, or restarted); ``close`` ends them."""

    def __init__(self, host: str, port: int, freq_hz: int = 60) -> None:
        super().__init__("xplane", "127.0.0.1" if host in ("127.0.0.1", "localhost") else "0.0.0.0", 0)
        self.kind = "xplane-rref"
        self.target = (host, port)
        self.freq_hz = int(freq_hz)
        self.rref = xplane.RrefDecoder()
        self.decode = self.rref.decode
        self.requests = 0
        self._t_req = -math.inf
        self._t_ok = -math.inf

    def subscribe(self, freq_hz: int | None = None) -> None:
        f = self.freq_hz if freq_hz is None else freq_hz
        for i, ref in enumerate(self.rref.datarefs):
            try:
                self.sock.sendto(xplane.rref_request(i, ref, f), self.target)
            except OSError:
                pass     # X-Plane not there yet: asked again in a second
            self.requests += 1

    def poll(self, feed: InputFeed, now: float) -> float | None:
        if now - self._t_ok > 1.0 and now - self._t_req > 1.0:
            self._t_req = now
            self.subscribe()
        first = super().poll(feed, now)
        if first is not None:
            self._t_ok = now
        return first

    def close(self) -> None:
        self.subscribe(0)
        super().close()


class ReplayInput:
    """A stored trajectory streamed in real time: the row due at each poll becomes the held input."""

    def __init__(self, path: str) -> None:
        import motioncore as mc

        self.traj = mc.read_trajectory(path)
        self.t0: float | None = None
        self.i = -1
        self.packets = 0
        self.duplicates = 0
        self.refused: dict[str, int] = {}
        self.finished = False

    def poll(self, feed: InputFeed, now: float) -> float | None:
        if self.t0 is None:
            self.t0 = now
        tr = self.traj
        k = int(math.floor((now - self.t0) / tr.dt + 1e-9))
        if k >= tr.time.size:
            self.finished = True
            return None
        if k == self.i:
            return None
        self.i = k
        self.packets += 1
        feed.row[:] = tr.accel[k]
        feed.accepted += 1
        return self.t0 + k * tr.dt

    def close(self) -> None:
        pass


class Output(Protocol):
    packets: int
    refused: int

    def send(self, command: str, pose: FloatArray) -> None: ...
    def poll(self) -> None: ...
    def status(self) -> tuple[bool, bool, bool]:
        """(ready, engaged, fault) as last reported by the base."""
    def close(self) -> None: ...


class MoogOutput:
    """MB-E message 100 (or the 6DOF2000E's command) over UDP, and the base's message 200 back."""

    def __init__(self, kind: str, host: str, port: int, rate_hz: float, axis_map: AxisMap) -> None:
        self.kind = kind
        self.addr = (host, port)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1" if host in ("127.0.0.1", "localhost") else "0.0.0.0", 0))
        self.sock.setblocking(False)
        self.enc: Any = (moog.MbeCommand(int(round(rate_hz))) if kind == "mbe" else moog.Dof2000eCommand())
        self.words = (moog.MBE_CMD if kind == "mbe" else
                      {"null": moog.D2000E_COMMANDS["new_position"], "engage": moog.D2000E_COMMANDS["engage"],
                       "disengage": moog.D2000E_COMMANDS["park"], "reset": moog.D2000E_COMMANDS["reset"],
                       "start": moog.D2000E_COMMANDS["start"]})
        # the base's reply: MB-E message 200, or the 2000E's 40-byte response (the same state numbers for
        # ready/idle 1 and engaged 3; the faults 8, 9, 10 in both)
        self.decode = moog.decode_200 if kind == "mbe" else moog.decode_2000e_response
        self.faults = moog.MBE_FAULT_STATES if kind == "mbe" else moog.D2000E_FAULT_STATES
        self.map = axis_map
        self.base = np.zeros(6)
        self.rbuf = bytearray(2048)
        self.packets = 0
        self.refused = 0
        self.replies = 0
        self.state: int | None = None
        self.feedback: tuple[float, ...] | None = None

    def send(self, command: str, pose: FloatArray) -> None:
        b = self.map.apply(pose, self.base)
        buf = self.enc.pack(self.words[command], b[0], b[1], b[2], b[3], b[4], b[5])
        try:
            self.sock.sendto(buf, self.addr)
        except OSError:
            pass   # a base not there yet (ICMP port unreachable): the stream goes on
        self.packets += 1

    def poll(self) -> None:
        while True:
            try:
                n = self.sock.recv_into(self.rbuf)
            except (BlockingIOError, InterruptedError, ConnectionRefusedError):
                return
            except OSError:
                return
            try:
                st = self.decode(memoryview(self.rbuf)[:n])
            except PacketError:
                self.refused += 1
                continue
            self.replies += 1
            self.state = st.state
            self.feedback = st.dof

    def status(self) -> tuple[bool, bool, bool]:
        s = self.state
        return s == 1, s == 3, s in self.faults

    def close(self) -> None:
        self.sock.close()


class TemplateOutput:
    """A template string per tick over UDP or serial (pyserial, imported only when asked for)."""

    def __init__(self, ep: Endpoint, template: str, limits: FloatArray, axis_map: AxisMap) -> None:
        self.tpl = Template(template, limits)
        self.map = axis_map
        self.mapped = np.zeros(6)
        self.packets = 0
        self.refused = 0
        self.engaged = False
        self.dropped = 0
        self.serial: Any = None
        self.sock: socket.socket | None = None
        if ep.path == "serial":
            try:
                import serial
            except ImportError:
                raise ValueError("--output template://serial/... needs pyserial: pip install pyserial") from None
            self.serial = serial.Serial(ep.host, ep.port, timeout=0, write_timeout=0)
        else:
            self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            self.addr = (ep.host, ep.port)

    def send(self, command: str, pose: FloatArray) -> None:
        if command == "engage":
            self.engaged = True
        elif command == "disengage":
            self.engaged = False
        data = self.tpl.format(self.map.apply(pose, self.mapped))
        try:
            if self.serial is not None:
                # a line slower than the frames (e.g. 1 kHz of 13-byte frames at 9600 baud) fills the
                # driver's buffer: drop whole frames rather than block the loop or cut one in half
                if self.serial.out_waiting > 8 * len(data):
                    self.dropped += 1
                    return
                self.serial.write(data)
            elif self.sock is not None:
                self.sock.sendto(data, self.addr)
        except OSError:          # pyserial's SerialException is an OSError too
            self.dropped += 1
            return
        self.packets += 1

    def poll(self) -> None:
        pass

    def status(self) -> tuple[bool, bool, bool]:
        # a hobby rig reports nothing: always ready; "engaged" once we have said so
        return not self.engaged, self.engaged, False

    def close(self) -> None:
        if self.serial is not None:
            self.serial.close()
        if self.sock is not None:
            self.sock.close()
