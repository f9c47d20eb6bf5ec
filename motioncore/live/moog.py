"""Moog motion-base messages: the MB-E in DOF mode (messages 100 and 200) and the 6DOF2000E.

MB-E (interface manual CDS7330 Rev. F as summarised in domain.md section 11), big-endian.

Message 100, host -> base, 52 bytes::

    offset  type  field
     0      u32   packet length = 36 (the bytes after this 16-byte header)
     4      u32   sequence count, +1 per packet (the base rejects duplicates)
     8      u32   reserved = 0
    12      u32   message id = 100
    16      u32   motion command word: 0 null, 1 engage (valid in READY), 2 disengage, 3 reset, 4 start
    20      u32   status response word: bits 16-31 update rate in Hz (10..2000), bits 8-15 replay file,
                  bits 0-7 requested feedback (0x80 legs, 0x40 DOF, 0x20 accelerometer, 0x10 actuator, 0x08 alarms)
    24      f32   roll (rad)
    28      f32   pitch (rad)
    32      f32   yaw (rad)
    36      f32   x (m)
    40      f32   y (m)
    44      f32   heave (m)
    48      u32   special effects = 0

Message 200, base -> host: the same 16-byte header with id 200 (its sequence count is the base's
own), then u32 machine status word (low nibble: the state, :data:`MBE_STATES`; top half: the
declared update rate), u32 discrete I/O (bit 1 base at home, bit 2 e-stop), three u32 latched
fault words, u32 optional-status word, then feedback blocks, each a u32 id (1 DOF: 6 f32 roll,
pitch, yaw, x, y, heave; 2 leg lengths: 6 f32) and its floats, ended by id 0.  The header's length
field is the byte count after the header.

6DOF2000E (Moog CDS7237, "6DOF2000E Real Time Ethernet Interface Definition"; docs/live.md says
where each part comes from and what is not verified): UDP, big-endian, 60 Hz.

Command, host -> base, 32 bytes::

     0  u32  motion command word (:data:`D2000E_COMMANDS`: 130 new position in every state, ...)
     4  f32  roll (rad)      8  f32 pitch (rad)    12  f32 heave (m)
    16  f32  surge (m)      20  f32 yaw (rad)      24  f32 lateral (m)
    28  u32  spare = 0

Response, base -> host, 40 bytes::

     0  u32  latched fault data (bit 15 e-stop ... bit 1 envelope, bit 0 torque monitor)
     4  u32  discrete I/O (bit 7 e-stop sense ... bit 0 base at home)
     8  u32  machine state: low nibble the state (:data:`D2000E_STATES`: 0 power up, 1 idle,
             2 standby, 3 engaged, 7 parking, 8/9/10 faults 1-3, 11 disabled, 12 inhibited),
             bits 5-6 the command mode (0 length, 0x20 DOF, 0x40 MDA), bit 7 the feedback type
    12  6 f32 feedback, in the command's order: roll, pitch, heave, surge, yaw, lateral
    36  u32  spare
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field

from .errors import PacketError

__all__ = ["MBE_CMD", "MBE_STATES", "MBE_FAULT_STATES", "FEEDBACK_DOF", "FEEDBACK_LEGS", "MBE_100_SIZE",
           "MbeCommand", "MbeStatus", "decode_100", "decode_200", "encode_200",
           "D2000E_COMMANDS", "D2000E_SIZE", "D2000E_ORDER", "Dof2000eCommand", "decode_2000e",
           "D2000E_STATES", "D2000E_FAULT_STATES", "D2000E_RESPONSE_SIZE", "D2000E_MODE_DOF",
           "encode_2000e_response", "decode_2000e_response"]

MBE_CMD = {"null": 0, "engage": 1, "disengage": 2, "reset": 3, "start": 4}
MBE_STATES = {0: "initialising", 1: "ready", 2: "standby", 3: "engaged", 4: "parking", 8: "fault 1",
              9: "fault 2", 10: "fault 2 hold", 11: "disabled", 12: "inhibited", 13: "frozen"}
MBE_FAULT_STATES = frozenset((8, 9, 10))
FEEDBACK_DOF = 0x40
FEEDBACK_LEGS = 0x80
MBE_100_SIZE = 52
_HDR = struct.Struct(">4I")
_M100 = struct.Struct(">4I2I6fI")
_STATUS = struct.Struct(">6I")


class MbeCommand:
    """An MB-E message 100 written into a preallocated buffer (``buf``, 52 bytes) with no allocation.

    ``pose`` order in :meth:`pack` is the base's: roll, pitch, yaw (rad), x, y, heave (m).
    """

    def __init__(self, rate_hz: int, feedback: int = FEEDBACK_DOF) -> None:
        if not 10 <= rate_hz <= 2000:
            raise ValueError(f"MB-E update rate {rate_hz} Hz is outside 10..2000")
        self.rate_hz = int(rate_hz)
        self.status_word = (self.rate_hz << 16) | (feedback & 0xFF)
        self.buf = bytearray(MBE_100_SIZE)
        self.seq = 0

    def pack(self, command: int, roll: float, pitch: float, yaw: float, x: float, y: float, heave: float) -> bytearray:
        self.seq = (self.seq + 1) & 0xFFFFFFFF
        _M100.pack_into(self.buf, 0, 36, self.seq, 0, 100, command, self.status_word,
                        roll, pitch, yaw, x, y, heave, 0)
        return self.buf


@dataclass
class Mbe100:
    seq: int
    command: int
    rate_hz: int
    feedback: int
    pose: tuple[float, float, float, float, float, float]   # roll, pitch, yaw, x, y, heave


def decode_100(packet: bytes | bytearray | memoryview) -> Mbe100:
    """Read a message 100 (the emulator's side); refuses a wrong size, length field or id."""
    if len(packet) != MBE_100_SIZE:
        raise PacketError(f"size {len(packet)} bytes, expected {MBE_100_SIZE} (MB-E message 100)")
    length, seq, _res, mid, cmd, sw, r, p, yw, x, y, z, _fx = _M100.unpack(packet)
    if mid != 100:
        raise PacketError(f"message id {mid}, expected 100")
    if length != 36:
        raise PacketError(f"packet length field {length}, expected 36")
    if cmd not in MBE_CMD.values():
        raise PacketError(f"motion command word {cmd}, expected 0..4")
    rate = sw >> 16
    if not 10 <= rate <= 2000:
        raise PacketError(f"status response word declares {rate} Hz, outside 10..2000")
    return Mbe100(seq, cmd, rate, sw & 0xFF, (r, p, yw, x, y, z))


@dataclass
class MbeStatus:
    seq: int
    state: int
    rate_hz: int
    discrete_io: int
    faults: tuple[int, int, int]
    optional: int
    dof: tuple[float, ...] | None = None      # roll, pitch, yaw, x, y, heave
    legs: tuple[float, ...] | None = None
    blocks: list[int] = field(default_factory=list)

    @property
    def state_name(self) -> str:
        return MBE_STATES.get(self.state, f"unknown {self.state}")


def decode_200(packet: bytes | bytearray | memoryview) -> MbeStatus:
    """Read a message 200; refuses a short packet, a wrong id or length, an unknown block id."""
    n = len(packet)
    if n < 16 + 24 + 4:
        raise PacketError(f"size {n} bytes, shorter than a message 200 (44 bytes at least)")
    length, seq, _res, mid = _HDR.unpack_from(packet, 0)
    if mid != 200:
        raise PacketError(f"message id {mid}, expected 200")
    if length != n - 16:
        raise PacketError(f"packet length field {length}, but {n - 16} bytes follow the header")
    msw, dio, f1, f2, f3, opt = _STATUS.unpack_from(packet, 16)
    st = MbeStatus(seq, msw & 0xF, msw >> 16, dio, (f1, f2, f3), opt)
    off = 40
    while True:
        if off + 4 > n:
            raise PacketError("feedback blocks not ended by id 0")
        (bid,) = struct.unpack_from(">I", packet, off)
        off += 4
        if bid == 0:
            break
        if bid not in (1, 2):
            raise PacketError(f"feedback block id {bid}: only 1 (DOF) and 2 (legs) are read")
        if off + 24 > n:
            raise PacketError(f"feedback block {bid} truncated")
        vals = struct.unpack_from(">6f", packet, off)
        off += 24
        st.blocks.append(bid)
        if bid == 1:
            st.dof = vals
        else:
            st.legs = vals
    return st


def encode_200(seq: int, state: int, rate_hz: int, dof: tuple[float, ...] | None,
               discrete_io: int = 0, faults: tuple[int, int, int] = (0, 0, 0)) -> bytes:
    """A message 200 (the emulator's reply)."""
    body = _STATUS.pack((rate_hz << 16) | (state & 0xF), discrete_io, *faults, 0)
    if dof is not None:
        body += struct.pack(">I6f", 1, *dof)
    body += struct.pack(">I", 0)
    return _HDR.pack(len(body), seq, 0, 200) + body


# ---- 6DOF2000E -------------------------------------------------------------------------------

D2000E_COMMANDS = {"disable": 220, "park": 210, "engage": 180, "start": 175, "length_mode": 172,
                   "dof_mode": 170, "reset": 160, "inhibit": 150, "mda_mode": 140, "new_position": 130}
D2000E_SIZE = 32
D2000E_ORDER = ("roll", "pitch", "heave", "surge", "yaw", "lateral")
_D2000E = struct.Struct(">I6fI")


class Dof2000eCommand:
    """A 6DOF2000E command written into a preallocated 32-byte buffer.

    ``pack`` takes the pose in the MB-E order (roll, pitch, yaw, x, y, heave) like
    :class:`MbeCommand`, and writes it in the 2000E's channel order (roll, pitch, heave, surge,
    yaw, lateral).
    """

    def __init__(self) -> None:
        self.buf = bytearray(D2000E_SIZE)
        self.seq = 0

    def pack(self, command: int, roll: float, pitch: float, yaw: float, x: float, y: float, heave: float) -> bytearray:
        self.seq += 1
        _D2000E.pack_into(self.buf, 0, command, roll, pitch, heave, x, yaw, y, 0)
        return self.buf


def decode_2000e(packet: bytes | bytearray | memoryview) -> tuple[int, tuple[float, float, float, float, float, float]]:
    """(command word, pose in the MB-E order roll, pitch, yaw, x, y, heave) of a 6DOF2000E command."""
    if len(packet) != D2000E_SIZE:
        raise PacketError(f"size {len(packet)} bytes, expected {D2000E_SIZE} (6DOF2000E command)")
    cmd, r, p, h, s, yw, lat, _z = _D2000E.unpack(packet)
    if cmd not in D2000E_COMMANDS.values():
        raise PacketError(f"motion command word {cmd} is not a 6DOF2000E command")
    return cmd, (r, p, yw, s, lat, h)


D2000E_STATES = {0: "power up", 1: "idle", 2: "standby", 3: "engaged", 7: "parking", 8: "fault 1", 9: "fault 2",
                 10: "fault 3", 11: "disabled", 12: "inhibited"}
D2000E_FAULT_STATES = frozenset((8, 9, 10))
D2000E_RESPONSE_SIZE = 40
D2000E_MODE_DOF = 0x20
_D2000E_RESP = struct.Struct(">3I6fI")


def encode_2000e_response(state: int, dof: tuple[float, ...], faults: int = 0, discrete_io: int = 0,
                          mode: int = D2000E_MODE_DOF) -> bytes:
    """A 6DOF2000E response (the emulator's reply); ``dof`` in the MB-E order roll, pitch, yaw, x, y, heave."""
    r, p, yw, x, y, h = dof
    return _D2000E_RESP.pack(faults, discrete_io, (state & 0x0F) | (mode & 0x60), r, p, h, x, yw, y, 0)


def decode_2000e_response(packet: bytes | bytearray | memoryview) -> MbeStatus:
    """Read a 6DOF2000E response into an :class:`MbeStatus` (state as the 2000E numbers it, see
    :data:`D2000E_STATES`; ``dof`` in the MB-E order roll, pitch, yaw, x, y, heave; ``rate_hz`` 60)."""
    if len(packet) != D2000E_RESPONSE_SIZE:
        raise PacketError(f"size {len(packet)} bytes, expected {D2000E_RESPONSE_SIZE} (6DOF2000E response)")
    faults, dio, msi, r, p, h, x, yw, y, _spare = _D2000E_RESP.unpack(packet)
    state = msi & 0x0F
    if state not in D2000E_STATES:
        raise PacketError(f"machine state {state} is not a 6DOF2000E state")
    return MbeStatus(0, state, 60, dio, (faults, 0, 0), msi, dof=(r, p, yw, x, y, h))
