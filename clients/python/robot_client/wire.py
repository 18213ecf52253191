"""The robot-server wire format (docs/protocol.md, version 3): frames, values and messages.

A frame is a 2-byte big-endian length, then a postcard payload of one message. `encode`
turns a message into a whole frame; `decode_client` and `decode_server` turn a payload back
into one, refusing everything the specification refuses (bad bools, non-finite floats,
overlong strings, unknown variants, trailing bytes) with a `WireError` that says what.
"""

import math
import struct
from dataclasses import dataclass, field
from enum import IntEnum
from typing import List, Optional

from .joints import JOINT_COUNT, check_targets

PROTOCOL_VERSION = 3
MAX_FRAME_LEN = 1024
MAX_TOKEN_LEN = 64
MAX_TEXT_LEN = 200
MAX_HORIZON_US = 10_000_000
MAX_PUSH_N = 100.0
MAX_PUSH_US = 1_000_000


class WireError(ValueError):
    """A payload that is not a valid message, or a message that cannot be sent."""


class Role(IntEnum):
    CONTROLLER = 0
    OBSERVER = 1


class BackendKind(IntEnum):
    MOCK = 0
    SIM = 1
    HARDWARE = 2


class RejectReason(IntEnum):
    VERSION_MISMATCH = 0
    TOKEN_REQUIRED = 1
    BAD_TOKEN = 2
    CONTROLLER_PRESENT = 3
    TOO_MANY_CLIENTS = 4
    HELLO_EXPECTED = 5


class ServerState(IntEnum):
    CALIBRATING = 0
    DISARMED = 1
    ARMED = 2
    FAULTED = 3


class Fault(IntEnum):
    WATCHDOG_TIMEOUT = 0
    CONTROLLER_DISCONNECTED = 1
    BACKEND_FAILURE = 2


class ErrorCode(IntEnum):
    MALFORMED = 0
    NOT_CONTROLLER = 1
    WRONG_STATE = 2
    UNSUPPORTED = 3
    STALE_COMMAND = 4
    BUSY = 5
    TOO_SLOW = 6
    SHUTTING_DOWN = 7


# ---- client messages -------------------------------------------------------------------


@dataclass
class Hello:
    role: Role
    token: Optional[str] = None
    version: int = PROTOCOL_VERSION


@dataclass
class Command:
    seq: int
    horizon_us: int
    target_rad: List[float]


@dataclass
class Arm:
    pass


@dataclass
class Disarm:
    pass


@dataclass
class Reset:
    pass


@dataclass
class Push:
    force_n: List[float]
    duration_us: int


@dataclass
class Ping:
    nonce: int


@dataclass
class StatusRequest:
    pass


# ---- server messages -------------------------------------------------------------------


@dataclass
class Welcome:
    version: int
    session: int
    role: Role
    period_us: int
    backend: BackendKind
    can_reset: bool
    can_push: bool


@dataclass
class Rejected:
    version: int
    reason: RejectReason


@dataclass
class LoopHealth:
    cycles: int
    overruns: int
    worst_lateness_us: int
    worst_compute_us: int


@dataclass
class GroundTruth:
    position_m: List[float]
    roll_pitch_yaw_rad: List[float]
    velocity_m_s: List[float]
    fallen: bool


@dataclass
class Frame:
    seq: int
    time_ns: int
    state: ServerState
    fault: Optional[Fault]
    joint_angle_rad: List[float]
    joint_velocity_rad_s: List[float]
    joint_target_rad: List[float]
    gyro_rad_s: List[float]
    accel_m_s2: List[float]
    roll_rad: float
    pitch_rad: float
    foot_force_n: List[float]
    last_command_seq: int
    health: LoopHealth
    truth: Optional[GroundTruth]


@dataclass
class RtStatus:
    fifo_priority: Optional[int]
    memory_locked: bool
    cpu: Optional[int]
    cpu_dma_latency_us: Optional[int]


@dataclass
class Status:
    state: ServerState
    fault: Optional[Fault]
    rt: RtStatus
    health: LoopHealth
    # lateness p50, p99, max, compute p50, p99, max (µs)
    timing_us: List[int] = field(default_factory=lambda: [0] * 6)
    controller_connected: bool = False


@dataclass
class Error:
    code: ErrorCode
    detail: str


@dataclass
class Pong:
    nonce: int
    time_ns: int


# ---- values ----------------------------------------------------------------------------

_U16, _U32, _U64 = (3, 0xFFFF), (5, 0xFFFF_FFFF), (10, 0xFFFF_FFFF_FFFF_FFFF)


class _Writer:
    def __init__(self):
        self.buf = bytearray()

    def varint(self, value, kind=_U64):
        if not 0 <= value <= kind[1]:
            raise WireError(f"{value} does not fit in the field")
        while True:
            byte = value & 0x7F
            value >>= 7
            if value:
                self.buf.append(byte | 0x80)
            else:
                self.buf.append(byte)
                return

    def u8(self, value):
        self.buf.append(value)

    def boolean(self, value):
        self.buf.append(1 if value else 0)

    def f64(self, value, what="a number"):
        if not math.isfinite(value):
            raise WireError(f"{what} must be finite, not {value}")
        self.buf += struct.pack("<d", value)

    def f64s(self, values, n, what):
        if len(values) != n:
            raise WireError(f"{what} has {n} values, not {len(values)}")
        for v in values:
            self.f64(v, what)

    def option(self, value, write):
        if value is None:
            self.buf.append(0)
        else:
            self.buf.append(1)
            write(value)

    def string(self, text, limit, what):
        data = text.encode("utf-8")
        if len(data) > limit:
            raise WireError(f"{what} is {len(data)} bytes; at most {limit}")
        self.varint(len(data), _U32)
        self.buf += data


class _Reader:
    def __init__(self, payload):
        self.data = bytes(payload)
        self.pos = 0

    def _take(self, n, what):
        if self.pos + n > len(self.data):
            raise WireError(f"the payload ends inside {what}")
        out = self.data[self.pos : self.pos + n]
        self.pos += n
        return out

    def varint(self, kind=_U64, what="a number"):
        value, shift = 0, 0
        for i in range(kind[0]):
            byte = self._take(1, what)[0]
            value |= (byte & 0x7F) << shift
            shift += 7
            if not byte & 0x80:
                if value > kind[1]:
                    raise WireError(f"{what} {value} is too large for its field")
                return value
        raise WireError(f"{what} is a varint longer than {kind[0]} bytes")

    def u8(self, what):
        return self._take(1, what)[0]

    def boolean(self, what):
        b = self.u8(what)
        if b > 1:
            raise WireError(f"{what} is a bool byte {b:#04x}; only 00 and 01 are allowed")
        return b == 1

    def f64(self, what):
        (v,) = struct.unpack("<d", self._take(8, what))
        if not math.isfinite(v):
            raise WireError(f"{what} is {v}; every number must be finite")
        return v

    def f64s(self, n, what):
        return [self.f64(what) for _ in range(n)]

    def option(self, read, what):
        tag = self.u8(what)
        if tag == 0:
            return None
        if tag == 1:
            return read()
        raise WireError(f"{what} has option tag {tag:#04x}; only 00 and 01 are allowed")

    def enum(self, cls, what):
        i = self.varint(_U32, what)
        try:
            return cls(i)
        except ValueError:
            raise WireError(f"{what} has no variant {i}") from None

    def string(self, limit, what):
        n = self.varint(_U32, what)
        if n > limit:
            raise WireError(f"{what} is {n} bytes; at most {limit}")
        try:
            return self._take(n, what).decode("utf-8")
        except UnicodeDecodeError as e:
            raise WireError(f"{what} is not UTF-8: {e}") from None

    def end(self):
        if self.pos != len(self.data):
            raise WireError(f"{len(self.data) - self.pos} trailing bytes after the message")


# ---- encoding --------------------------------------------------------------------------


def _health(w, h):
    w.varint(h.cycles)
    w.varint(h.overruns)
    w.varint(h.worst_lateness_us, _U32)
    w.varint(h.worst_compute_us, _U32)


def _payload(msg):
    w = _Writer()
    if isinstance(msg, Hello):
        w.varint(0, _U32)
        w.varint(msg.version, _U16)
        w.varint(int(msg.role), _U32)
        w.option(msg.token, lambda t: w.string(t, MAX_TOKEN_LEN, "the token"))
    elif isinstance(msg, Command):
        if msg.seq < 1:
            raise WireError("command seq must be at least 1 (0 means 'no command' in frames)")
        if not 0 <= msg.horizon_us <= MAX_HORIZON_US:
            raise WireError(f"horizon_us {msg.horizon_us} is outside 0..={MAX_HORIZON_US}")
        try:
            check_targets(msg.target_rad)
        except ValueError as e:
            raise WireError(str(e)) from None
        w.varint(1, _U32)
        w.varint(msg.seq)
        w.varint(msg.horizon_us, _U32)
        w.f64s(msg.target_rad, JOINT_COUNT, "target_rad")
    elif isinstance(msg, (Arm, Disarm, Reset, StatusRequest)):
        w.varint({Arm: 2, Disarm: 3, Reset: 4, StatusRequest: 7}[type(msg)], _U32)
    elif isinstance(msg, Push):
        if math.sqrt(sum(f * f for f in msg.force_n)) > MAX_PUSH_N:
            raise WireError(f"a push of {msg.force_n} N exceeds {MAX_PUSH_N} N")
        if not 1 <= msg.duration_us <= MAX_PUSH_US:
            raise WireError(f"push duration_us {msg.duration_us} is outside 1..={MAX_PUSH_US}")
        w.varint(5, _U32)
        w.f64s(msg.force_n, 3, "force_n")
        w.varint(msg.duration_us, _U32)
    elif isinstance(msg, Ping):
        w.varint(6, _U32)
        w.varint(msg.nonce)
    elif isinstance(msg, Welcome):
        w.varint(0, _U32)
        w.varint(0, _U32)
        w.varint(msg.version, _U16)
        w.varint(msg.session, _U32)
        w.varint(int(msg.role), _U32)
        w.varint(msg.period_us, _U32)
        w.varint(int(msg.backend), _U32)
        w.boolean(msg.can_reset)
        w.boolean(msg.can_push)
    elif isinstance(msg, Rejected):
        w.varint(0, _U32)
        w.varint(1, _U32)
        w.varint(msg.version, _U16)
        w.varint(int(msg.reason), _U32)
    elif isinstance(msg, Frame):
        w.varint(1, _U32)
        w.varint(msg.seq)
        w.varint(msg.time_ns)
        w.varint(int(msg.state), _U32)
        w.option(msg.fault, lambda f: w.varint(int(f), _U32))
        w.f64s(msg.joint_angle_rad, JOINT_COUNT, "joint_angle_rad")
        w.f64s(msg.joint_velocity_rad_s, JOINT_COUNT, "joint_velocity_rad_s")
        w.f64s(msg.joint_target_rad, JOINT_COUNT, "joint_target_rad")
        w.f64s(msg.gyro_rad_s, 3, "gyro_rad_s")
        w.f64s(msg.accel_m_s2, 3, "accel_m_s2")
        w.f64(msg.roll_rad)
        w.f64(msg.pitch_rad)
        w.f64s(msg.foot_force_n, 2, "foot_force_n")
        w.varint(msg.last_command_seq)
        _health(w, msg.health)

        def truth(t):
            w.f64s(t.position_m, 3, "position_m")
            w.f64s(t.roll_pitch_yaw_rad, 3, "roll_pitch_yaw_rad")
            w.f64s(t.velocity_m_s, 3, "velocity_m_s")
            w.boolean(t.fallen)

        w.option(msg.truth, truth)
    elif isinstance(msg, Status):
        w.varint(2, _U32)
        w.varint(int(msg.state), _U32)
        w.option(msg.fault, lambda f: w.varint(int(f), _U32))
        w.option(msg.rt.fifo_priority, w.u8)
        w.boolean(msg.rt.memory_locked)
        w.option(msg.rt.cpu, lambda c: w.varint(c, _U16))
        w.option(msg.rt.cpu_dma_latency_us, lambda d: w.varint(d, _U32))
        _health(w, msg.health)
        for t in msg.timing_us:
            w.varint(t, _U32)
        w.boolean(msg.controller_connected)
    elif isinstance(msg, Error):
        w.varint(3, _U32)
        w.varint(int(msg.code), _U32)
        w.string(msg.detail, MAX_TEXT_LEN, "the error detail")
    elif isinstance(msg, Pong):
        w.varint(4, _U32)
        w.varint(msg.nonce)
        w.varint(msg.time_ns)
    else:
        raise WireError(f"{type(msg).__name__} is not a protocol message")
    return bytes(w.buf)


def encode(msg):
    """The whole frame (length prefix and payload) for `msg`."""
    payload = _payload(msg)
    if len(payload) > MAX_FRAME_LEN:
        raise WireError(f"a {type(msg).__name__} of {len(payload)} bytes exceeds the {MAX_FRAME_LEN}-byte frame")
    return struct.pack(">H", len(payload)) + payload


# ---- decoding --------------------------------------------------------------------------


def _read_health(r):
    return LoopHealth(
        r.varint(_U64, "health.cycles"),
        r.varint(_U64, "health.overruns"),
        r.varint(_U32, "health.worst_lateness_us"),
        r.varint(_U32, "health.worst_compute_us"),
    )


def decode_client(payload):
    """The client message in `payload` (without its length prefix)."""
    r = _Reader(payload)
    tag = r.varint(_U32, "the message variant")
    if tag == 0:
        version = r.varint(_U16, "hello.version")
        if version != PROTOCOL_VERSION:
            raise WireError(f"hello of protocol version {version}; this is version {PROTOCOL_VERSION}")
        msg = Hello(r.enum(Role, "hello.role"), r.option(lambda: r.string(MAX_TOKEN_LEN, "hello.token"), "hello.token"))
    elif tag == 1:
        msg = Command(r.varint(_U64, "command.seq"), r.varint(_U32, "command.horizon_us"), r.f64s(JOINT_COUNT, "target_rad"))
    elif tag in (2, 3, 4, 7):
        msg = {2: Arm, 3: Disarm, 4: Reset, 7: StatusRequest}[tag]()
    elif tag == 5:
        msg = Push(r.f64s(3, "push.force_n"), r.varint(_U32, "push.duration_us"))
    elif tag == 6:
        msg = Ping(r.varint(_U64, "ping.nonce"))
    else:
        raise WireError(f"no client message has variant {tag}")
    r.end()
    return msg


def decode_server(payload):
    """The server message in `payload` (without its length prefix)."""
    r = _Reader(payload)
    tag = r.varint(_U32, "the message variant")
    if tag == 0:
        reply = r.varint(_U32, "the hello reply variant")
        version = r.varint(_U16, "the server's version")
        if reply == 0:
            msg = Welcome(
                version,
                r.varint(_U32, "welcome.session"),
                r.enum(Role, "welcome.role"),
                r.varint(_U32, "welcome.period_us"),
                r.enum(BackendKind, "welcome.backend"),
                r.boolean("capabilities.reset"),
                r.boolean("capabilities.push"),
            )
        elif reply == 1:
            msg = Rejected(version, r.enum(RejectReason, "rejection.reason"))
        else:
            raise WireError(f"no hello reply has variant {reply}")
    elif tag == 1:

        def truth():
            return GroundTruth(
                r.f64s(3, "truth.position_m"),
                r.f64s(3, "truth.roll_pitch_yaw_rad"),
                r.f64s(3, "truth.velocity_m_s"),
                r.boolean("truth.fallen"),
            )

        msg = Frame(
            seq=r.varint(_U64, "frame.seq"),
            time_ns=r.varint(_U64, "frame.time_ns"),
            state=r.enum(ServerState, "frame.state"),
            fault=r.option(lambda: r.enum(Fault, "frame.fault"), "frame.fault"),
            joint_angle_rad=r.f64s(JOINT_COUNT, "joint_angle_rad"),
            joint_velocity_rad_s=r.f64s(JOINT_COUNT, "joint_velocity_rad_s"),
            joint_target_rad=r.f64s(JOINT_COUNT, "joint_target_rad"),
            gyro_rad_s=r.f64s(3, "gyro_rad_s"),
            accel_m_s2=r.f64s(3, "accel_m_s2"),
            roll_rad=r.f64("tilt.roll_rad"),
            pitch_rad=r.f64("tilt.pitch_rad"),
            foot_force_n=r.f64s(2, "foot_force_n"),
            last_command_seq=r.varint(_U64, "frame.last_command_seq"),
            health=_read_health(r),
            truth=r.option(truth, "frame.truth"),
        )
    elif tag == 2:
        state = r.enum(ServerState, "status.state")
        fault = r.option(lambda: r.enum(Fault, "status.fault"), "status.fault")
        rt = RtStatus(
            r.option(lambda: r.u8("rt.fifo_priority"), "rt.fifo_priority"),
            r.boolean("rt.memory_locked"),
            r.option(lambda: r.varint(_U16, "rt.cpu"), "rt.cpu"),
            r.option(lambda: r.varint(_U32, "rt.cpu_dma_latency_us"), "rt.cpu_dma_latency_us"),
        )
        health = _read_health(r)
        timing = [r.varint(_U32, "status.timing") for _ in range(6)]
        msg = Status(state, fault, rt, health, timing, r.boolean("status.controller_connected"))
    elif tag == 3:
        msg = Error(r.enum(ErrorCode, "error.code"), r.string(MAX_TEXT_LEN, "error.detail"))
    elif tag == 4:
        msg = Pong(r.varint(_U64, "pong.nonce"), r.varint(_U64, "pong.time_ns"))
    else:
        raise WireError(f"no server message has variant {tag}")
    r.end()
    return msg
