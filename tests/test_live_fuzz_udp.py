"""Fuzzing the live input adapter over real UDP on 127.0.0.1: NaN and inf, huge values, truncated packets,
wrong versions, bursts, reordering, duplicates and a sender that changes rate.  The adapter must never
crash, never feed the drive a non-finite or out-of-bounds row, and count what it refused by reason."""

from __future__ import annotations

import random
import socket
import struct
import threading
import time

import numpy as np

from motioncore.live import EnvelopeGuard, InputFeed
from server.live.io import UdpInput


def _fdm(version: int, vals: list[float]) -> bytes:
    b = bytearray(408)
    struct.pack_into(">II", b, 0, version, 0)
    struct.pack_into(">fff", b, 36, *vals[0:3])       # phi, theta, psi (domain.md offsets)
    struct.pack_into(">fff", b, 56, *vals[3:6])       # phidot, thetadot, psidot
    struct.pack_into(">fff", b, 100, *vals[6:9])      # A_X/Y/Z_pilot, ft/s^2
    return bytes(b)


def _sender(port: int, n: int, seed: int, sent: dict[str, int]) -> None:
    rng = random.Random(seed)
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    nasty = [float("nan"), float("inf"), -float("inf"), 1e30, -1e30, 3.4e38]
    backlog: list[bytes] = []
    for k in range(n):
        good = [0.05, 0.02, 1.0, 0.01, -0.02, 0.005, 1.0, 0.5, -32.2]
        kind = rng.choice(["good", "good", "good", "nan", "truncated", "version", "burst", "dup", "reorder", "long"])
        if kind == "nan":
            v = list(good)
            v[rng.randrange(9)] = rng.choice(nasty)
            pkt = _fdm(24, v)
        elif kind == "truncated":
            pkt = _fdm(24, good)[: rng.randrange(0, 408)]
        elif kind == "long":
            pkt = _fdm(24, good) + b"\0" * rng.randrange(1, 100)
        elif kind == "version":
            pkt = _fdm(rng.choice([0, 23, 25, 2**32 - 1]), good)
        else:
            good[0] += 1e-4 * k
            pkt = _fdm(24, good)
        sent[kind] = sent.get(kind, 0) + 1
        if kind == "burst":
            for _ in range(20):
                s.sendto(pkt, ("127.0.0.1", port))
        elif kind == "dup":
            s.sendto(pkt, ("127.0.0.1", port))
            s.sendto(pkt, ("127.0.0.1", port))
        elif kind == "reorder":
            backlog.append(pkt)
            if len(backlog) > 2:
                for p in reversed(backlog):
                    s.sendto(p, ("127.0.0.1", port))
                backlog.clear()
        else:
            s.sendto(pkt, ("127.0.0.1", port))
        # a sender that changes rate: 60 Hz, then 250 Hz, then 20 Hz
        time.sleep(1 / 60 if k < n // 3 else 1 / 250 if k < 2 * n // 3 else 1 / 20)
    s.close()


def test_real_udp_fuzz_never_crashes_and_feeds_only_bounded_rows() -> None:
    inp = UdpInput("fgnetfdm", "127.0.0.1", 0)
    feed = InputFeed()
    guard = EnvelopeGuard(np.full(6, 0.5), np.full(6, 0.5), np.full(6, 3.0), 0.01, slack=1.0)
    sent: dict[str, int] = {}
    th = threading.Thread(target=_sender, args=(inp.port, 300, 7, sent))
    th.start()
    rows = 0
    cmd = np.zeros(6)
    while th.is_alive() or rows == 0:
        if inp.poll(feed, time.monotonic()) is not None:
            rows += 1
            r = feed.row
            assert np.all(np.isfinite(r))
            assert np.max(np.abs(r[:3])) <= 100 * 9.80665
            # a crude stand-in command from the row (no drive here): the guard must keep it in the envelope
            cmd[:] = r * 0.05
            guard.check(cmd)
            assert np.all(np.abs(cmd) <= 0.5 + 1e-12)
        time.sleep(0.002)
    th.join()
    inp.poll(feed, time.monotonic())
    inp.close()
    figures = {"sent_kinds": sent, "received": inp.packets, "accepted": feed.accepted, "duplicates": inp.duplicates,
               "refused": inp.refused, "guard_events": guard.n_events}
    print(figures)
    assert feed.accepted > 0
    assert sum(inp.refused.values()) >= sent.get("truncated", 0) + sent.get("version", 0) + sent.get("long", 0)
    assert any("version" in k for k in inp.refused) and any("size" in k for k in inp.refused)
    assert any("not finite" in k or "beyond" in k for k in inp.refused)
    assert inp.duplicates >= sent.get("dup", 0) + 19 * sent.get("burst", 0) - 5   # a burst is 20 copies


def test_rref_input_subscribes_and_reads_a_fake_xplane_over_udp() -> None:
    """A fake X-Plane on 127.0.0.1: it reads live's 413-byte RREF requests (layout from X-Plane's UDP
    documentation, parsed here with struct), answers from a different port (as X-Plane does), and the
    adapter feeds the drive; ending the input sends frequency 0 for every dataref."""
    from server.live.io import RrefInput

    xp = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    xp.bind(("127.0.0.1", 0))
    xp.settimeout(5.0)
    out = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)   # X-Plane's send socket
    inp = RrefInput("127.0.0.1", xp.getsockname()[1], freq_hz=50)
    feed = InputFeed()
    try:
        assert inp.poll(feed, time.monotonic()) is None      # sends the subscriptions
        subs: dict[int, str] = {}
        peer = None
        while len(subs) < 10:
            req, peer = xp.recvfrom(1024)
            assert len(req) == 413 and req[:5] == b"RREF\0"
            freq, idx = struct.unpack_from("<ii", req, 5)
            assert freq == 50
            subs[idx] = req[13:].rstrip(b"\0").decode()
        assert subs[2] == "sim/flightmodel/forces/g_nrml" and subs[5] == "sim/flightmodel/position/Rrad"
        by_name = {"g_axil": 0.05, "g_side": 0.0, "g_nrml": 1.0, "Prad": 0.0, "Qrad": 0.1, "Rrad": 0.0,
                   "phi": 0.0, "theta": 3.0, "psi": 180.0}
        got = None
        t_end = time.monotonic() + 5.0
        k = 0
        while got is None and time.monotonic() < t_end:
            vals = {i: by_name.get(name.rsplit("/", 1)[1], 10.0 + 0.02 * k) for i, name in subs.items()}
            out.sendto(b"RREF," + b"".join(struct.pack("<if", i, v) for i, v in vals.items()), peer)
            k += 1
            time.sleep(0.02)
            got = inp.poll(feed, time.monotonic())
        assert got is not None and feed.accepted >= 1
        assert abs(feed.row[0] - 0.05 * 9.80665) < 1e-6      # f32 0.05 times g0, m/s^2
        assert abs(feed.row[2] + 9.80665) < 1e-5
    finally:
        inp.close()
    stops = set()
    while len(stops) < 10:
        req, _ = xp.recvfrom(1024)
        freq, idx = struct.unpack_from("<ii", req, 5)
        if freq == 0:
            stops.add(idx)
    xp.close()
    out.close()
