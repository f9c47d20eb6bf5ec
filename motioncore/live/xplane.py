"""X-Plane's UDP data output: DATA rows (X-Plane 10, 11 and 12 "Data Output" screen, "Network via UDP"),
and RREF dataref subscriptions (:class:`RrefDecoder`, :func:`rref_request`, below).

Layout, little-endian::

    offset  type      field
     0      4 bytes   "DATA"
     4      1 byte    internal use (any value: X-Plane writes '*', '@' or 0 by version)
     5      rows of 36 bytes, as many as selected:
              i32   row index (the number in the first column of the Data Output screen)
              8 f32 the row's values; -999 marks an unused slot

Rows read (index: values used), with their units on X-Plane 10-12:

    4   Mach, VVI, g-load: slot 4 normal (g, +1 in level flight), 5 axial (g, + forward), 6 side (g)
    16  angular velocities: slot 0 Q, 1 P, 2 R (rad/s, body axes; X-Plane 9 sent deg/s)
    17  pitch, roll, headings: slot 0 pitch, 1 roll, 2 true heading (deg)

The g-loads are load factors at the aircraft's centre of gravity (X-Plane has no pilot-station
output on this screen).  The frame conversion to ours (x forward, y right, z down, specific force):
f_x = +axial g, f_y = +side g, f_z = -normal g (all times g0).  The signs of axial and side were
not checked against a running X-Plane (none here): see docs/live.md.  A packet without all three
rows is refused, naming the missing ones; select rows 4, 16 and 17 in X-Plane.

Body rates arrive directly, so :class:`~motioncore.live.feed.InputFeed` is given Euler rates of
zero and the body rates through ``Telemetry``'s rate fields with attitude zero: see :func:`decode`.
"""

from __future__ import annotations

import math
import struct

from ..units import DEG, G0
from .errors import PacketError
from .feed import Telemetry

__all__ = ["decode", "ROWS", "HEADER", "RREF_HEADER", "RREF_REQUEST_SIZE", "RREF_DATAREFS", "rref_request",
           "RrefDecoder"]

HEADER = b"DATA"
ROWS = (4, 16, 17)
_ROW = struct.Struct("<i8f")
MAX_G = 100.0
MAX_RATE = 20.0


def decode(packet: bytes | bytearray | memoryview, out: Telemetry) -> Telemetry:
    """Read rows 4, 16 and 17 of a DATA packet into ``out``.

    The attitude goes into phi/theta/psi; the body rates P, Q, R are stored as the Euler rates of a
    zero attitude (phi = theta = 0 makes the 3-2-1 conversion the identity) — so ``out.phi`` etc.
    hold the attitude for display only and the feed sees p, q, r unchanged.
    """
    n = len(packet)
    if n < 5 or bytes(packet[:4]) != HEADER:
        raise PacketError("not an X-Plane DATA packet (no 'DATA' header)")
    if (n - 5) % 36 != 0 or n == 5:
        raise PacketError(f"size {n} bytes: expected 5 + 36 x rows")
    got: dict[int, tuple[float, ...]] = {}
    for off in range(5, n, 36):
        idx, *vals = _ROW.unpack_from(packet, off)
        got[idx] = tuple(vals)
    missing = [r for r in ROWS if r not in got]
    if missing:
        raise PacketError(f"rows {missing} missing: select rows 4, 16 and 17 for 'Network via UDP'")
    g4, r16, r17 = got[4], got[16], got[17]
    nz, ax, ay = g4[4], g4[5], g4[6]
    q, p, r = r16[0], r16[1], r16[2]
    pitch, roll, hdg = r17[0], r17[1], r17[2]
    for name, v in (("g normal", nz), ("g axial", ax), ("g side", ay), ("P", p), ("Q", q), ("R", r),
                    ("pitch", pitch), ("roll", roll), ("heading", hdg)):
        if not math.isfinite(v) or v == -999.0:
            raise PacketError(f"{name} is {v} (not a value)")
    if max(abs(nz), abs(ax), abs(ay)) > MAX_G:
        raise PacketError("g-load beyond 100 g")
    if max(abs(p), abs(q), abs(r)) > MAX_RATE:
        raise PacketError(f"body rate beyond {MAX_RATE:g} rad/s")
    if abs(pitch) > 90.0 + 1e-3 or abs(roll) > 180.0 + 1e-3:
        raise PacketError(f"pitch {pitch:.4g} / roll {roll:.4g} deg outside +-90 / +-180")
    out.set(ax * G0, ay * G0, -nz * G0, 0.0, 0.0, 0.0, p, q, r)
    out.attitude = (roll * DEG, pitch * DEG, hdg * DEG)
    return out


# ---- RREF: dataref subscriptions -----------------------------------------------------------------
#
# Request, client -> X-Plane (its receive port, 49000 by default), 413 bytes, little-endian:
#
#     0   5 bytes   "RREF\0"
#     5   i32       frequency, times per second (0 ends the subscription)
#     9   i32       the client's index for this dataref (echoed in every response)
#    13   400 bytes the dataref path, NUL-padded (an array element as "path[3]")
#
# Response, X-Plane -> the request's source address and port, little-endian:
#
#     0   4 bytes   "RREF"
#     4   1 byte    internal use (',' or 0 by version)
#     5   pairs of  i32 index, f32 value — as many as fit, every subscribed dataref at its frequency

RREF_HEADER = b"RREF"
RREF_REQUEST_SIZE = 413
_RREF_REQ = struct.Struct("<5sii400s")
_PAIR = struct.Struct("<if")
RREF_DATAREFS = (
    "sim/flightmodel/forces/g_axil",        # 0 axial load factor, g
    "sim/flightmodel/forces/g_side",        # 1 side load factor, g
    "sim/flightmodel/forces/g_nrml",        # 2 normal load factor, g (+1 in level flight)
    "sim/flightmodel/position/Prad",        # 3 body roll rate P, rad/s
    "sim/flightmodel/position/Qrad",        # 4 body pitch rate Q, rad/s
    "sim/flightmodel/position/Rrad",        # 5 body yaw rate R, rad/s
    "sim/flightmodel/position/phi",         # 6 roll, deg
    "sim/flightmodel/position/theta",       # 7 pitch, deg
    "sim/flightmodel/position/psi",         # 8 true heading, deg
    "sim/time/total_running_time_sec",      # 9 sim time, s: a paused sim repeats a packet (a duplicate)
)
"""The datarefs subscribed, index = position here."""


def rref_request(index: int, dataref: str, freq_hz: int) -> bytes:
    """One RREF subscription request (413 bytes); ``freq_hz`` 0 ends it."""
    path = dataref.encode("ascii")
    if not path or len(path) >= 400:
        raise ValueError(f"dataref {dataref!r}: must be 1..399 ASCII characters")
    return _RREF_REQ.pack(RREF_HEADER + b"\0", int(freq_hz), int(index), path)


class RrefDecoder:
    """Keeps the latest value of each subscribed dataref; ``decode(packet, out)`` fills ``out`` once every
    one has arrived at least once (a packet before that is refused as 'waiting for ...')."""

    def __init__(self, datarefs: tuple[str, ...] = RREF_DATAREFS) -> None:
        self.datarefs = datarefs
        self.values = [math.nan] * len(datarefs)
        self.seen = [False] * len(datarefs)

    def decode(self, packet: bytes | bytearray | memoryview, out: Telemetry) -> Telemetry:
        n = len(packet)
        if n < 5 or bytes(packet[:4]) != RREF_HEADER:
            raise PacketError("not an X-Plane RREF packet (no 'RREF' header)")
        if (n - 5) % 8 != 0 or n == 5:
            raise PacketError(f"size {n} bytes: expected 5 + 8 x (index, value) pairs")
        new = list(self.values)
        seen = list(self.seen)
        for off in range(5, n, 8):
            idx, val = _PAIR.unpack_from(packet, off)
            if 0 <= idx < len(new):          # an index we did not ask for (another client's): ignored
                if not math.isfinite(val):
                    raise PacketError(f"{self.datarefs[idx]} is {val} (not a value)")
                new[idx] = val
                seen[idx] = True
        if not all(seen):
            self.values, self.seen = new, seen     # a partial start is kept: the rest comes in later packets
            missing = [self.datarefs[i] for i, s in enumerate(seen) if not s]
            raise PacketError(f"waiting for datarefs {', '.join(missing)}")
        ax, ay, nz, p, q, r, phi, theta, psi = new[:9]
        if not all(math.isfinite(v) for v in new):     # cannot happen (every stored value was finite): a guard
            raise PacketError("a dataref without a value")
        if max(abs(nz), abs(ax), abs(ay)) > MAX_G:
            raise PacketError("g-load beyond 100 g")
        if max(abs(p), abs(q), abs(r)) > MAX_RATE:
            raise PacketError(f"body rate beyond {MAX_RATE:g} rad/s")
        if abs(theta) > 90.0 + 1e-3 or abs(phi) > 180.0 + 1e-3:
            raise PacketError(f"pitch {theta:.4g} / roll {phi:.4g} deg outside +-90 / +-180")
        self.values, self.seen = new, seen  # a refused packet changes nothing
        out.set(ax * G0, ay * G0, -nz * G0, 0.0, 0.0, 0.0, p, q, r)
        out.attitude = (phi * DEG, theta * DEG, psi * DEG)
        return out
