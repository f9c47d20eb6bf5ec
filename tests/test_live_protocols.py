"""Live protocols and pure parts (motioncore.live): packets are built here from the documented byte
tables with struct (domain.md section 11, X-Plane's DATA layout), never by the code under test."""

from __future__ import annotations

import math
import struct

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from mt_testutil import examples

from motioncore.live import (
    AxisMap,
    EnvelopeGuard,
    InputFeed,
    Mode,
    PacketError,
    Ramp,
    Safety,
    Telemetry,
    body_rates,
    fgnetfdm,
    moog,
    xplane,
)
from motioncore.live.template import Template
from motioncore.table import differentiate_rate

FT = 0.3048


def fdm_packet(version: int = 24, phi: float = 0.1, theta: float = -0.05, psi: float = 1.5, phid: float = 0.01,
               thetad: float = 0.02, psid: float = -0.03, ax: float = 1.0, ay: float = -0.5,
               az: float = -32.174) -> bytes:
    """FGNetFDM v24 from domain.md's offsets: 0 version u32, 4 padding, 8/16/24 f64 lon/lat/alt, then f32 from
    32: agl, phi(36), theta(40), psi(44), alpha, beta, phidot(56), thetadot(60), psidot(64), ..., A_X_pilot(100),
    A_Y_pilot(104), A_Z_pilot(108); 408 bytes in all."""
    b = bytearray(408)
    struct.pack_into(">II", b, 0, version, 0)
    struct.pack_into(">ddd", b, 8, 0.1, 0.7, 900.0)
    struct.pack_into(">f", b, 36, phi)
    struct.pack_into(">f", b, 40, theta)
    struct.pack_into(">f", b, 44, psi)
    struct.pack_into(">fff", b, 56, phid, thetad, psid)
    struct.pack_into(">fff", b, 100, ax, ay, az)
    return bytes(b)


def test_fgnetfdm_layout_matches_the_documented_offsets() -> None:
    off = fgnetfdm.field_offsets()
    assert {k: off[k][0] for k in ("version", "longitude", "agl", "phi", "phidot", "psidot", "A_X_pilot",
                                   "A_Z_pilot")} == {"version": 0, "longitude": 8, "agl": 32, "phi": 36, "phidot": 56,
                                                     "psidot": 64, "A_X_pilot": 100, "A_Z_pilot": 108}


def test_fgnetfdm_decodes_fields_in_si() -> None:
    t = fgnetfdm.decode(fdm_packet(), Telemetry())
    f32 = 1e-6   # the packet carries float32
    assert t.fx == pytest.approx(1.0 * FT, rel=f32) and t.fy == pytest.approx(-0.5 * FT, rel=f32)
    assert t.fz == pytest.approx(-9.8066, rel=1e-4)          # level flight reads -g
    assert (t.phi, t.theta, t.psi) == pytest.approx((0.1, -0.05, 1.5), rel=f32)
    assert (t.phid, t.thetad, t.psid) == pytest.approx((0.01, 0.02, -0.03), rel=f32)


@pytest.mark.parametrize(("pkt", "words"), [
    (fdm_packet(version=23), "version 23"),
    (fdm_packet()[:407], "size 407"),
    (fdm_packet() + b"\0", "size 409"),
    (fdm_packet(phi=float("nan")), "phi is nan"),
    (fdm_packet(az=float("inf")), "A_Z_pilot is inf"),
    (fdm_packet(ax=1e6), "beyond 100 g"),
    (fdm_packet(psid=50.0), "psidot"),
    (fdm_packet(theta=2.0), "theta"),
])
def test_fgnetfdm_refuses_with_a_reason(pkt: bytes, words: str) -> None:
    with pytest.raises(PacketError, match=words):
        fgnetfdm.decode(pkt, Telemetry())


def xp_packet(rows: dict[int, list[float]]) -> bytes:
    """X-Plane DATA: b'DATA' + 1 byte, then per row i32 index + 8 f32, little-endian."""
    out = b"DATA*"
    for idx, vals in rows.items():
        out += struct.pack("<i8f", idx, *(vals + [-999.0] * (8 - len(vals))))
    return out


def test_xplane_data_rows() -> None:
    pkt = xp_packet({4: [0.2, -999, 500, -999, 1.1, 0.05, -0.02], 16: [0.03, -0.01, 0.02], 17: [5.0, -10.0, 90.0, 92.0],
                     3: [100.0]})
    t = xplane.decode(pkt, Telemetry())
    g = 9.80665
    assert (t.fx, t.fy, t.fz) == pytest.approx((0.05 * g, -0.02 * g, -1.1 * g), rel=1e-6)
    # body rates pass through as p, q, r (row 16 order is Q, P, R)
    assert body_rates(t.phi, t.theta, t.phid, t.thetad, t.psid) == pytest.approx((-0.01, 0.03, 0.02), rel=1e-6)
    assert t.attitude == pytest.approx((math.radians(-10.0), math.radians(5.0), math.radians(90.0)), rel=1e-6)
    with pytest.raises(PacketError, match=r"rows \[16\] missing"):
        xplane.decode(xp_packet({4: [0, 0, 0, 0, 1, 0, 0], 17: [0, 0, 0]}), Telemetry())
    with pytest.raises(PacketError, match="size"):
        xplane.decode(pkt[:-3], Telemetry())
    with pytest.raises(PacketError, match="header"):
        xplane.decode(b"RREF" + pkt[4:], Telemetry())


def rref_response(pairs: dict[int, float], fifth: bytes = b",") -> bytes:
    """X-Plane's RREF response: b"RREF", one byte, then little-endian (i32 index, f32 value) pairs."""
    return b"RREF" + fifth + b"".join(struct.pack("<if", i, v) for i, v in pairs.items())


# our indices are the positions in RREF_DATAREFS: g_axil, g_side, g_nrml, Prad, Qrad, Rrad, phi, theta, psi, time
RREF_LEVEL = {0: 0.1, 1: -0.05, 2: 1.02, 3: 0.01, 4: -0.02, 5: 0.03, 6: 5.0, 7: 2.0, 8: 90.0, 9: 12.5}


def test_xplane_rref_request_is_the_documented_413_bytes() -> None:
    req = xplane.rref_request(3, "sim/flightmodel/position/Prad", 60)
    assert len(req) == 413 and req[:5] == b"RREF\0"
    assert struct.unpack_from("<ii", req, 5) == (60, 3)
    assert req[13:13 + 29] == b"sim/flightmodel/position/Prad" and set(req[13 + 29:]) == {0}
    assert struct.unpack_from("<i", xplane.rref_request(3, "x", 0), 5) == (0,)     # frequency 0 ends it
    with pytest.raises(ValueError):
        xplane.rref_request(0, "a" * 400, 1)
    assert xplane.RREF_DATAREFS[3] == "sim/flightmodel/position/Prad" and len(xplane.RREF_DATAREFS) == 10


def test_xplane_rref_values_in_si_and_waiting_for_the_rest() -> None:
    d = xplane.RrefDecoder()
    first = {k: v for k, v in RREF_LEVEL.items() if k < 5}
    with pytest.raises(PacketError, match="waiting for datarefs .*Rrad"):
        d.decode(rref_response(first), Telemetry())
    rest = {k: v for k, v in RREF_LEVEL.items() if k >= 5}
    rest[77] = 123.0                          # an index we did not ask for: ignored
    t = d.decode(rref_response(rest, b"\0"), Telemetry())   # the two halves together make a sample
    g = 9.80665
    assert (t.fx, t.fy, t.fz) == pytest.approx((0.1 * g, -0.05 * g, -1.02 * g), rel=1e-6)
    assert (t.phid, t.thetad, t.psid) == pytest.approx((0.01, -0.02, 0.03), rel=1e-6)   # body rates, as for DATA
    assert (t.phi, t.theta, t.psi) == (0.0, 0.0, 0.0)      # zero attitude: the feed sees p, q, r unchanged
    assert t.attitude == pytest.approx((math.radians(5.0), math.radians(2.0), math.radians(90.0)), rel=1e-6)
    t2 = d.decode(rref_response({2: 1.5}), Telemetry())     # one value changes, the rest are held
    assert t2.fz == pytest.approx(-1.5 * g, rel=1e-6) and t2.fx == pytest.approx(0.1 * g, rel=1e-6)
    assert (t2.phid, t2.thetad, t2.psid) == pytest.approx((0.01, -0.02, 0.03), rel=1e-6)   # held from before


@pytest.mark.parametrize(("pkt", "words"), [
    (b"RREF,", "size"),
    (rref_response(RREF_LEVEL)[:-3], "size"),
    (b"DATA*" + rref_response(RREF_LEVEL)[5:], "no 'RREF'"),
    (rref_response({**RREF_LEVEL, 2: float("nan")}), "not a value"),
    (rref_response({**RREF_LEVEL, 2: 150.0}), "100 g"),
    (rref_response({**RREF_LEVEL, 4: 30.0}), "body rate"),
    (rref_response({**RREF_LEVEL, 7: 95.0}), "outside"),
])
def test_xplane_rref_refuses_with_a_reason_and_keeps_what_it_had(pkt: bytes, words: str) -> None:
    d = xplane.RrefDecoder()
    d.decode(rref_response(RREF_LEVEL), Telemetry())
    before = list(d.values)
    with pytest.raises(PacketError, match=words):
        d.decode(pkt, Telemetry())
    assert d.values == before                 # a refused packet changes nothing


def test_body_rates_equal_the_rotation_of_euler_rates() -> None:
    """Independent reference: omega_body = R_x(phi)^T ... the 3-2-1 kinematics, built from rotation matrices."""
    rng = np.random.default_rng(1)
    for _ in range(20):
        phi, th = rng.uniform(-1.2, 1.2, 2)
        phid, thd, psid = rng.normal(size=3)
        rx = np.array([[1, 0, 0], [0, math.cos(phi), math.sin(phi)], [0, -math.sin(phi), math.cos(phi)]])
        ry = np.array([[math.cos(th), 0, -math.sin(th)], [0, 1, 0], [math.sin(th), 0, math.cos(th)]])
        ref = np.array([phid, 0, 0]) + rx @ np.array([0, thd, 0]) + rx @ ry @ np.array([0, 0, psid])
        assert body_rates(phi, th, phid, thd, psid) == pytest.approx(tuple(ref), abs=1e-12)


def test_feed_derivative_is_the_importers_filter_at_the_newest_sample() -> None:
    """The causal estimate at each packet equals differentiate_rate (motioncore.table) of the history so far,
    at its last sample (its 'interp' end fit); the body rate here is p = phidot with zero attitude."""
    dt = 1 / 60
    t = np.arange(200) * dt
    p = np.sin(1.3 * t) + 0.2 * np.sin(7.0 * t)
    feed = InputFeed(nominal_dt=dt)
    tel = Telemetry()
    got = []
    for ti, pi in zip(t, p, strict=True):
        tel.set(0.0, 0.0, -9.80665, 0.0, 0.0, 0.0, float(pi), 0.0, 0.0)
        got.append(feed.push(tel, float(ti))[3])
    for k in (10, 50, 120, 199):
        ref = differentiate_rate(t[: k + 1], p[: k + 1])[-1]
        assert got[k] == pytest.approx(ref, abs=1e-9)   # same fit, two evaluations: rounding only


def test_feed_adapts_to_a_sender_that_changes_rate() -> None:
    feed = InputFeed(nominal_dt=1 / 60)
    tel = Telemetry()
    t = 0.0
    for k in range(200):
        dt = 1 / 60 if k < 100 else 1 / 20
        t += dt
        tel.set(0, 0, -9.8, 0, 0, 0, 2.0 * t, 0, 0)   # p ramps at 2 rad/s^2
        row = feed.push(tel, t)
    assert feed.sender_dt == pytest.approx(1 / 20, rel=0.01)
    assert row[3] == pytest.approx(2.0, rel=1e-6)     # exact on a ramp


def test_mbe_message_100_against_the_byte_table() -> None:
    enc = moog.MbeCommand(500)
    enc.pack(1, 0.01, -0.02, 0.03, 0.1, -0.2, 0.3)
    buf = bytes(enc.pack(0, 0.01, -0.02, 0.03, 0.1, -0.2, 0.3))
    assert len(buf) == 52
    assert struct.unpack_from(">4I", buf, 0) == (36, 2, 0, 100)      # length, sequence +1, reserved, id
    assert struct.unpack_from(">I", buf, 16)[0] == 0
    assert struct.unpack_from(">I", buf, 20)[0] == (500 << 16) | 0x40
    assert struct.unpack_from(">6f", buf, 24) == pytest.approx((0.01, -0.02, 0.03, 0.1, -0.2, 0.3), rel=1e-6)
    assert struct.unpack_from(">I", buf, 48)[0] == 0
    with pytest.raises(ValueError, match="10..2000"):
        moog.MbeCommand(5)


def test_mbe_message_200_from_the_byte_table() -> None:
    body = struct.pack(">6I", (100 << 16) | 3, 2, 0, 0, 0, 0) + struct.pack(">I6f", 1, *range(6)) + struct.pack(">I", 0)
    st_ = moog.decode_200(struct.pack(">4I", len(body), 7, 0, 200) + body)
    assert (st_.state, st_.state_name, st_.rate_hz, st_.discrete_io, st_.dof) == (3, "engaged", 100, 2,
                                                                                  (0, 1, 2, 3, 4, 5))
    with pytest.raises(PacketError, match="id 100"):
        moog.decode_200(struct.pack(">4I", len(body), 7, 0, 100) + body)
    with pytest.raises(PacketError, match="length field"):
        moog.decode_200(struct.pack(">4I", len(body) + 4, 7, 0, 200) + body)
    with pytest.raises(PacketError, match="not ended"):
        moog.decode_200(struct.pack(">4I", len(body) - 4, 7, 0, 200) + body[:-4])


def test_6dof2000e_channel_order() -> None:
    buf = bytes(moog.Dof2000eCommand().pack(130, 0.1, 0.2, 0.3, 1.0, 2.0, 3.0))
    # documented order: roll, pitch, heave, surge, yaw, lateral after the u32 command word
    assert struct.unpack(">I6fI", buf) == pytest.approx((130, 0.1, 0.2, 3.0, 1.0, 0.3, 2.0, 0), rel=1e-6)


def test_6dof2000e_response_read_from_the_documented_layout() -> None:
    # 40 bytes, big-endian: latched faults, discrete I/O, machine state (low nibble state, 0x20 DOF mode),
    # then six f32 feedback in the command's order roll, pitch, heave, surge, yaw, lateral, then a spare word
    pkt = struct.pack(">3I6fI", 0x0002, 0x01, 0x20 | 3, 0.1, 0.2, -0.05, 0.15, 0.3, -0.12, 0)
    st = moog.decode_2000e_response(pkt)
    assert st.state == 3 and st.faults[0] == 0x0002 and st.discrete_io == 0x01
    assert st.dof == pytest.approx((0.1, 0.2, 0.3, 0.15, -0.12, -0.05), rel=1e-6)   # MB-E order r, p, y, x, y, z
    parking = moog.decode_2000e_response(struct.pack(">3I6fI", 0, 0, 0x20 | 7, *([0.0] * 6), 0))
    assert parking.state == 7 and moog.D2000E_STATES[7] == "parking"
    # the emulator's encoder writes the same bytes
    assert moog.encode_2000e_response(3, (0.1, 0.2, 0.3, 0.15, -0.12, -0.05), faults=2, discrete_io=1) == pkt
    for bad, why in ((pkt[:-4], "size"), (struct.pack(">3I6fI", 0, 0, 0x25, *([0.0] * 6), 0), "not a 6DOF2000E")):
        with pytest.raises(PacketError, match=why):
            moog.decode_2000e_response(bad)


def test_axis_map() -> None:
    pose = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0])    # x, y, z, roll, pitch, yaw
    assert list(AxisMap().apply(pose, np.zeros(6))) == [4, 5, 6, 1, 2, 3]   # MB-E: roll, pitch, yaw, x, y, heave
    m = AxisMap("roll,-pitch,-yaw,x,-y,-0.5*z")
    assert list(m.apply(pose, np.zeros(6))) == [4, -5, -6, 1, -2, -1.5]
    assert list(m.invert(m.apply(pose, np.zeros(6)))) == pytest.approx(list(pose))
    for bad, words in (("x,y,z", "6 comma"), ("x,x,z,roll,pitch,yaw", "exactly once"), ("x,y,q,roll,pitch,yaw",
                                                                                         "unknown axis")):
        with pytest.raises(ValueError, match=words):
            AxisMap(bad)


def test_template_formats() -> None:
    lim = np.array([1.0, 1.0, 1.0, 0.5, 0.5, 0.5])
    pose = np.array([0.5, -1.0, 0.0, 0.25, 2.0, 0.0])
    assert Template("X<x:f3>Y<y:f3>\\n", lim).format(pose) == b"X0.500Y-1.000\n"
    # SMC3 10-bit: (v/lim + 1)/2 * 1023, clamped
    assert Template("[A<x:u10>][B<y:u10>][C<pitch:u10>]", lim).format(pose) == b"[A767][B0][C1023]"
    assert Template("\\xff<roll:b16>", lim).format(pose) == b"\xff" + struct.pack(">H", round(0.75 * 65535))
    with pytest.raises(ValueError, match="FORMAT"):
        Template("<x:f9>", lim)


def test_ramp_is_smooth_and_no_faster_than_its_speeds() -> None:
    r = Ramp()
    speeds = np.array([0.02] * 3 + [math.radians(1)] * 3)
    x1 = np.array([0.1, -0.05, 0.0, 0.02, 0.0, -0.01])
    T = r.start(0.0, np.zeros(6), np.zeros(6), x1, speeds)
    ts = np.linspace(0, T, 4001)
    xs = np.array([r.at(t, np.zeros(6)).copy() for t in ts])
    v = np.diff(xs, axis=0) / np.diff(ts)[:, None]
    assert np.all(np.abs(v) <= speeds * 1.001)           # finite-difference of the peak, 0.1 % slack
    assert np.allclose(xs[-1], x1) and np.allclose(xs[0], 0)
    assert np.max(np.abs(v[0])) < 1e-3 * 0.02 * 10 and np.max(np.abs(v[-1])) < 2e-4   # starts and ends at rest
    # from a moving start (the washout's residual speed, here 40 % of the ramp speed, towards and away)
    for sign in (1.0, -1.0):
        v0 = sign * 0.4 * speeds * np.sign(x1)
        T = r.start(0.0, np.zeros(6), v0, x1, speeds)
        xs = np.array([r.at(t, np.zeros(6)).copy() for t in np.linspace(0, T, 4001)])
        v = np.diff(xs, axis=0) / (T / 4000)
        assert np.all(np.abs(v) <= speeds * 1.001) and np.allclose(xs[-1], x1)
        assert np.allclose(v[0], v0, atol=speeds.max() * 2e-3)       # velocity continuous at the start


def test_ramp_from_a_fast_start_brakes_first_and_stays_between_its_ends() -> None:
    """The return after the washout's 30 s timeout on a slow washout (a manual flight: shuttle_optimised,
    sway Omega 0.076 rad/s): sway 3.2 m out, moving back at 0.18 m/s, 9 x the ramp speed. The old single
    Hermite took 450 s and carried on at v0 for ~12 m, to the far sway end stop (the guard clamped it at
    -4.572 m). Now: brake to rest within the ramp acceleration, then a move no faster than the speeds."""
    r = Ramp()
    speeds = np.array([0.02] * 3 + [math.radians(1)] * 3)
    acc = np.array([4.1, 4.1, 4.1, 0.5, 0.5, 0.5])
    x0 = np.array([-0.006, 3.2, 0.01, 0.0, 0.003, 0.0])
    v0 = np.array([0.007, -0.18, 0.003, 0.0, 0.0001, -0.001])
    T = r.start(0.0, x0, v0, np.zeros(6), speeds, acc)
    ts = np.linspace(0.0, T, 200001)
    xs = np.array([r.at(t, np.zeros(6)).copy() for t in ts])
    dt = ts[1] - ts[0]
    v = np.diff(xs, axis=0) / dt
    a = np.diff(xs, 2, axis=0) / dt**2
    assert np.allclose(xs[0], x0) and np.allclose(xs[-1], 0.0)
    assert np.allclose(v[0], v0, atol=np.max(acc) * 2 * dt)          # velocity continuous at the start
    lo, hi = np.minimum(x0, 0.0), np.maximum(x0, 0.0)
    over = np.maximum(xs - hi, lo - xs).max(axis=0)
    # every axis brakes in the same time T1 (the hardest-braking axis's |v0| / a), so each goes at most
    # |v0| T1 / 2 further out, here 0.4 % of the travel; and the ramp brakes no longer than it must
    assert r.T1 == pytest.approx(np.max(np.abs(v0) / acc))
    assert np.all(over <= np.abs(v0) * r.T1 / 2 + 1e-9), over
    assert np.all(np.abs(a) <= acc * 1.001), np.abs(a).max(axis=0) / acc
    after = ts[1:] >= r.T1 + dt                                       # once braked, no faster than the speeds
    assert np.all(np.abs(v[after]) <= speeds * 1.001)
    assert T < 1.5 * 3.2 / 0.02 * 1.01 + r.T1                         # minutes, not 450 s of creep


def test_a_return_continues_the_motion_it_starts_from_as_the_session_samples_it() -> None:
    """The session's loop: each tick hands Safety the last command sent and its rate, then sends
    ``ramp.at(t)``. A ramp that started at ``t`` itself repeated the last pose once, a velocity step of v0
    in one period: the guard saw -12.2 m/s^2 on sway (limit 5.1) when a browser flight's washout timed out
    at 0.12 m/s. The commands' second differences must stay within the ramp's accelerations, from the
    moving pose through the switch into the ramp."""
    dt = 0.01
    acc = np.array([4.1, 4.1, 4.1, 0.5, 0.5, 0.5])
    s = Safety(np.zeros(6), period=dt, accels=acc, settle_timeout_s=0.5)
    v = np.array([0.01, -0.12, 0.0, 0.0, 0.002, 0.0])          # the pose moves on through the washout
    sent = [np.array([0.0, 0.8, 0.0, 0.0, 0.01, 0.0])]
    z = np.zeros(6)
    kw = dict(base_ready=False, base_engaged=True, base_fault=False, guard_tripped=False)
    s.state = "running"                                           # a flight in progress
    modes = []
    for k in range(1, 400):
        t = k * dt
        vel = (sent[-1] - sent[-2]) / dt if len(sent) > 1 else z
        m = s.tick(t, input_fresh=True, stop=k == 1, pose=sent[-1], velocity=vel, **kw)
        modes.append(m)
        if m is Mode.RAMP:
            sent.append(s.ramp.at(t, np.zeros(6)).copy())
        elif m is Mode.REST:
            sent.append(sent[-1] + v * dt)                       # the washout, still moving at the timeout
        else:
            break
    assert Mode.REST in modes and Mode.RAMP in modes
    xs = np.array(sent)
    a = np.diff(xs, 2, axis=0) / dt**2
    assert np.all(np.abs(a) <= acc * 1.001), (np.abs(a).max(axis=0), acc)


def _guard() -> EnvelopeGuard:
    return EnvelopeGuard(np.full(6, 1.0), np.full(6, 0.5), np.full(6, 2.0), 0.01, slack=1.0)


def test_guard_passes_a_command_inside_and_clamps_one_outside() -> None:
    g = _guard()
    cmd = np.zeros(6)
    assert g.check(cmd) == 0
    cmd[0] = 0.0002            # v 0.02 m/s, a 2 m/s^2: at the limit, inside
    assert g.check(cmd) == 0 and cmd[0] == 0.0002
    cmd[1] = 0.3               # a jump
    mask = g.check(cmd)
    assert mask and g.events[-1].axis == "y"
    assert abs(cmd[1]) <= 2.0 * 0.01 * 0.01 + 1e-12     # accel-limited first step
    g2 = _guard()
    x = 0.0
    for _ in range(300):       # run into the position limit at full speed: clamped at +-1
        x += 0.006
        c = np.array([x, 0, 0, 0, 0, 0])
        g2.check(c)
        assert abs(c[0]) <= 1.0 + 1e-12
    assert any(e.kind == "position" for e in g2.events)


@settings(max_examples=examples(300), deadline=None)
@given(st.lists(st.lists(st.floats(allow_nan=True, allow_infinity=True, width=64), min_size=6, max_size=6),
                min_size=1, max_size=40))
def test_guard_never_lets_an_out_of_envelope_command_through(cmds: list[list[float]]) -> None:
    g = _guard()
    prev = np.zeros(6)
    for c in cmds:
        a = np.array(c)
        g.check(a)
        v = (a - prev) / 0.01
        assert np.all(np.isfinite(a)) and np.all(np.abs(a) <= 1.0 + 1e-9)
        assert np.all(np.abs(v) <= 0.5 + 1e-6)
        prev = a.copy()


@settings(max_examples=examples(500), deadline=None)
@given(st.binary(min_size=0, max_size=500))
def test_decoders_refuse_or_decode_any_bytes(data: bytes) -> None:
    for dec in (fgnetfdm.decode, xplane.decode, xplane.RrefDecoder().decode):
        try:
            t = dec(data, Telemetry())
        except PacketError:
            continue
        assert all(math.isfinite(v) for v in (t.fx, t.fy, t.fz, t.phid, t.thetad, t.psid))


@settings(max_examples=examples(300), deadline=None)
@given(st.lists(st.floats(width=32), min_size=9, max_size=9), st.integers(0, 30))
def test_fgnetfdm_any_values_decode_finite_and_bounded_or_refuse(vals: list[float], version: int) -> None:
    pkt = fdm_packet(version, *vals)
    try:
        t = fgnetfdm.decode(pkt, Telemetry())
    except PacketError as e:
        assert e.reason
        return
    assert version == 24
    assert max(abs(t.fx), abs(t.fy), abs(t.fz)) <= 100 * 9.80665 and max(abs(t.phid), abs(t.psid)) <= 20


def test_safety_walks_parked_engaging_running_returning_parked() -> None:
    s = Safety(np.zeros(6), period=0.01)
    z = np.zeros(6)
    kw = dict(base_fault=False, stop=False, guard_tripped=False, pose=z, velocity=z)
    assert s.tick(0.0, input_fresh=False, base_ready=True, base_engaged=False, **kw) is Mode.IDLE
    assert s.tick(0.1, input_fresh=True, base_ready=True, base_engaged=False, **kw) is Mode.IDLE
    assert s.state == "engaging"
    assert s.tick(0.2, input_fresh=True, base_ready=False, base_engaged=False, **kw) is Mode.ENGAGE
    assert s.tick(0.3, input_fresh=True, base_ready=False, base_engaged=True, **kw) is Mode.DRIVE
    assert s.state == "running" and s.phase == ""  # the engage ramp is over: no phase left behind
    assert s.tick(0.35, input_fresh=True, base_ready=False, base_engaged=True, **kw) is Mode.DRIVE
    assert s.phase == ""
    assert s.tick(0.4, input_fresh=False, base_ready=False, base_engaged=True, **kw) is Mode.REST
    assert s.state == "returning"
    modes = [s.tick(0.4 + 0.01 * k, input_fresh=False, base_ready=False, base_engaged=True, **kw) for k in range(1, 40)]
    assert Mode.DISENGAGE in modes
    assert s.tick(2.0, input_fresh=False, base_ready=True, base_engaged=False, **kw) is Mode.DONE
    assert [t["to"] for t in s.transitions] == ["engaging", "running", "returning", "parked"]


def test_safety_never_engages_outside_ready_and_faults_on_a_base_fault() -> None:
    s = Safety(np.zeros(6), period=0.01)
    z = np.zeros(6)
    kw = dict(stop=False, guard_tripped=False, pose=z, velocity=z)
    for k in range(10):   # base engaged / initialising / fault: never READY, so never Engage
        assert s.tick(0.1 * k, input_fresh=True, base_ready=False, base_engaged=k % 2 == 0, base_fault=False,
                      **kw) is Mode.IDLE
    assert s.tick(2.0, input_fresh=True, base_ready=False, base_engaged=False, base_fault=True, **kw) is Mode.DONE
    assert s.state == "fault"


def test_guard_checks_hexapod_legs_with_the_kinematics() -> None:
    import motioncore as mc
    from motioncore.hexapod import leg_lengths
    from motioncore.live.guard import LEG_LENGTH, LEG_SPEED

    sim = mc_sim = mc.load_simulator("hexapod")
    g = EnvelopeGuard.for_simulator(sim, 0.01)
    lo, hi = sim.hexapod.leg_length_limits_m
    # find a heave offset inside the box limits whose legs are beyond the stroke (box corners are outside)
    pose = np.array([sim.limits[0].position * 0.9, sim.limits[1].position * 0.9, sim.limits[2].position * 0.9,
                     0.0, 0.0, 0.0])
    legs = leg_lengths(mc_sim.hexapod, pose)[0]
    assert np.any(legs > hi) or np.any(legs < lo)         # the corner of the box is outside the leg space
    g.v[:] = 1e9
    g.a[:] = 1e9                                         # only the legs can trip here
    g.leg_v = 1e9
    cmd = pose.copy()
    mask = g.check(cmd)
    assert mask & LEG_LENGTH and np.all(cmd == 0.0)       # held at the previous (neutral) command
    g2 = EnvelopeGuard.for_simulator(sim, 0.01)
    g2.v[:] = 1e9
    g2.a[:] = 1e9
    c = np.array([0.0, 0.0, 0.05, 0, 0, 0])               # 5 cm in one 10 ms step: legs at ~5 m/s
    assert g2.check(c) & LEG_SPEED
