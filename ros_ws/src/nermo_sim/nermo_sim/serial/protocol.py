"""NeRmo serial wire protocol v1: frame codec and streaming decoder.

Pure Python (struct + binascii), no rclpy, no numpy. The byte-level specification is
docs/serial-protocol.md; this module is its reference implementation and the two must
agree (the tests check the documented CRC check value and frame sizes).

Frame (all multi-byte fields little-endian):

    sync 0xAA 0x55 | version | type | seq (u16) | len (u8) | payload (len bytes) | crc (u16)

version = major << 4 | minor. The CRC is CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF,
no reflection, no final xor) over version .. payload, i.e. every byte but sync and crc.
The envelope (sync, version, type, seq, len, crc) is frozen for every protocol version;
only payloads may change with a new major version, so a decoder can always skip a frame
of a version it does not know, and counts it. A minor version may append fields to the
fixed-size payloads (HELLO, IMU) only: the length of JOINT_POSITIONS and SERVO_COMMAND is
their joint count.
"""
from __future__ import annotations

import binascii
import math
import struct
from dataclasses import dataclass, field
from typing import Iterator, Sequence

from nermo_sim.gy521_datasheet import ACCEL_LSB_PER_G, GYRO_LSB_PER_DPS, STANDARD_GRAVITY  # noqa: F401 (re-exported)

SYNC = b"\xAA\x55"
VERSION_MAJOR = 1
VERSION_MINOR = 0
VERSION_BYTE = (VERSION_MAJOR << 4) | VERSION_MINOR
HEADER = struct.Struct("<2sBBHB")        # sync, version, type, seq, len
HEADER_SIZE = HEADER.size                # 7
CRC_SIZE = 2
OVERHEAD = HEADER_SIZE + CRC_SIZE        # 9
MAX_PAYLOAD = 64                         # longer "len" values are a false sync
HOST_TIMEOUT_S = 0.5                     # the robot stands after this long without a host frame (firmware rule)

# Message types. 0x0_ link management, 0x1_ robot -> host data, 0x2_ host -> robot.
HELLO = 0x01          # both ways: protocol version, role, joint count, joint-name hash
IMU = 0x10            # robot -> host: one GY-521 sample
JOINT_POSITIONS = 0x11  # robot -> host: measured servo positions, joint order
SERVO_COMMAND = 0x20  # host -> robot: servo targets, joint order
TYPE_NAMES = {HELLO: "hello", IMU: "imu", JOINT_POSITIONS: "joint_positions", SERVO_COMMAND: "servo_command"}

ROLE_HOST = 0
ROLE_ROBOT = 1

# GY-521 (MPU-6050) full-scale settings used by the robot (datasheet PS-MPU-6000A-00 rev 3.4):
# FS_SEL=0 gyro +-250 deg/s at 131 LSB/(deg/s); AFS_SEL=0 accel +-2 g at 16384 LSB/g.
GYRO_RAD_PER_LSB = math.radians(1.0) / GYRO_LSB_PER_DPS
ACCEL_MPS2_PER_LSB = STANDARD_GRAVITY / ACCEL_LSB_PER_G
INT16_MIN, INT16_MAX = -32768, 32767

# Joint angles on the wire: int16 centi-degrees (0.01 deg = 1.75e-4 rad; range +-327.67 deg).
CENTIDEG_PER_RAD = 18000.0 / math.pi

# IMU flags byte
FLAG_GYRO_SAT_X, FLAG_GYRO_SAT_Y, FLAG_GYRO_SAT_Z = 0x01, 0x02, 0x04
FLAG_ACCEL_SAT_X, FLAG_ACCEL_SAT_Y, FLAG_ACCEL_SAT_Z = 0x08, 0x10, 0x20
FLAG_GYRO_SAT = 0x07
FLAG_ACCEL_SAT = 0x38

_HELLO = struct.Struct("<BBBBHHI")       # major, minor, role, joint_count, names_crc, imu_rate_hz, uptime_ms
_IMU = struct.Struct("<I6hB")            # timestamp_us, gyro xyz, accel xyz, flags


def crc16(data: bytes | bytearray | memoryview) -> int:
    """CRC-16/CCITT-FALSE (check value of b'123456789' is 0x29B1)."""
    return binascii.crc_hqx(data, 0xFFFF)


def joint_names_crc(names: Sequence[str]) -> int:
    """Hash of the joint order both ends agree on: CRC-16 of the names joined by ','."""
    return crc16(",".join(names).encode("ascii"))


class ProtocolError(ValueError):
    """A payload that cannot be encoded or decoded as its type says."""


# ---------------------------------------------------------------- payload types
@dataclass(frozen=True)
class Hello:
    role: int                  # ROLE_HOST or ROLE_ROBOT
    joint_count: int
    names_crc: int             # joint_names_crc(joint order)
    imu_rate_hz: int = 0       # robot: IMU frame rate; host: 0
    uptime_ms: int = 0         # sender's uptime, wraps at 2^32 ms (doubles as heartbeat)
    major: int = VERSION_MAJOR
    minor: int = VERSION_MINOR


@dataclass(frozen=True)
class ImuSample:
    timestamp_us: int          # sensor clock, u32, wraps after 71.6 min
    gyro: tuple                # 3 x int16 counts, body x y z (REP 103)
    accel: tuple               # 3 x int16 counts
    flags: int = 0             # saturation bits, FLAG_*


@dataclass(frozen=True)
class JointPositions:
    timestamp_us: int
    positions: tuple           # int16 centi-degrees, robot.yaml joint order


@dataclass(frozen=True)
class ServoCommand:
    targets: tuple             # int16 centi-degrees, robot.yaml joint order


@dataclass(frozen=True)
class Frame:
    type: int
    seq: int
    payload: object            # one of the dataclasses above, or raw bytes for an unknown minor extension
    version: int = VERSION_BYTE


def _i16(values, what: str) -> tuple:
    out = tuple(int(v) for v in values)
    for v in out:
        if not INT16_MIN <= v <= INT16_MAX:
            raise ProtocolError(f"{what} value {v} outside int16 [{INT16_MIN}, {INT16_MAX}]")
    return out


def encode_payload(ftype: int, p) -> bytes:
    if ftype == HELLO:
        return _HELLO.pack(p.major, p.minor, p.role, p.joint_count, p.names_crc & 0xFFFF,
                           p.imu_rate_hz, p.uptime_ms & 0xFFFFFFFF)
    if ftype == IMU:
        if len(p.gyro) != 3 or len(p.accel) != 3:
            raise ProtocolError("IMU sample needs 3 gyro and 3 accel counts")
        return _IMU.pack(p.timestamp_us & 0xFFFFFFFF, *_i16(p.gyro, "gyro"), *_i16(p.accel, "accel"), p.flags & 0xFF)
    if ftype == JOINT_POSITIONS:
        v = _i16(p.positions, "joint position")
        return struct.pack(f"<I{len(v)}h", p.timestamp_us & 0xFFFFFFFF, *v)
    if ftype == SERVO_COMMAND:
        v = _i16(p.targets, "servo target")
        return struct.pack(f"<{len(v)}h", *v)
    raise ProtocolError(f"unknown frame type 0x{ftype:02X}; known: "
                        + ", ".join(f"0x{t:02X} {n}" for t, n in TYPE_NAMES.items()))


def decode_payload(ftype: int, data: bytes):
    """Payload bytes -> dataclass. Raises ProtocolError on a length that does not fit the type."""
    n = len(data)
    if ftype == HELLO:
        if n < _HELLO.size:
            raise ProtocolError(f"hello payload is {n} bytes, needs {_HELLO.size}")
        major, minor, role, count, names_crc, rate, uptime = _HELLO.unpack_from(data)
        return Hello(role=role, joint_count=count, names_crc=names_crc, imu_rate_hz=rate, uptime_ms=uptime,
                     major=major, minor=minor)
    if ftype == IMU:
        if n < _IMU.size:
            raise ProtocolError(f"imu payload is {n} bytes, needs {_IMU.size}")
        ts, gx, gy, gz, ax, ay, az, flags = _IMU.unpack_from(data)
        return ImuSample(ts, (gx, gy, gz), (ax, ay, az), flags)
    # JOINT_POSITIONS and SERVO_COMMAND: the length is the joint count, so a minor version
    # cannot append fields to them (docs/serial-protocol.md, "Versioning")
    if ftype == JOINT_POSITIONS:
        if n < 4 or (n - 4) % 2:
            raise ProtocolError(f"joint_positions payload is {n} bytes, needs 4 + 2 per joint")
        ts, *v = struct.unpack(f"<I{(n - 4) // 2}h", data)
        return JointPositions(ts, tuple(v))
    if ftype == SERVO_COMMAND:
        if n % 2:
            raise ProtocolError(f"servo_command payload is {n} bytes, needs 2 per joint")
        return ServoCommand(struct.unpack(f"<{n // 2}h", data))
    raise ProtocolError(f"unknown frame type 0x{ftype:02X}")


def encode_frame(ftype: int, seq: int, payload, version: int = VERSION_BYTE) -> bytes:
    body = payload if isinstance(payload, (bytes, bytearray)) else encode_payload(ftype, payload)
    if len(body) > MAX_PAYLOAD:
        raise ProtocolError(f"payload of {len(body)} bytes exceeds the maximum of {MAX_PAYLOAD}")
    head = HEADER.pack(SYNC, version & 0xFF, ftype & 0xFF, seq & 0xFFFF, len(body))
    crc = crc16(head[2:] + body)
    return head + body + struct.pack("<H", crc)


# ---------------------------------------------------------------- unit conversion
def rad_to_centideg(angle_rad: float) -> int:
    v = int(round(angle_rad * CENTIDEG_PER_RAD))
    return max(INT16_MIN, min(INT16_MAX, v))


def centideg_to_rad(v: int) -> float:
    return v / CENTIDEG_PER_RAD


def gyro_counts_to_rad_s(counts) -> tuple:
    return tuple(c * GYRO_RAD_PER_LSB for c in counts)


def accel_counts_to_mps2(counts) -> tuple:
    return tuple(c * ACCEL_MPS2_PER_LSB for c in counts)


def gyro_rad_s_to_counts(values) -> tuple[tuple, int]:
    """rad/s -> (int16 counts, saturation flag bits); the inverse of gyro_counts_to_rad_s
    for values already on the LSB grid (lossless), clipped like the sensor otherwise."""
    return _to_counts(values, GYRO_RAD_PER_LSB, 0)


def accel_mps2_to_counts(values) -> tuple[tuple, int]:
    return _to_counts(values, ACCEL_MPS2_PER_LSB, 3)


def _to_counts(values, scale: float, bit0: int):
    out, flags = [], 0
    for i, v in enumerate(values):
        c = int(round(v / scale)) if math.isfinite(v) else (INT16_MAX if v > 0 else INT16_MIN)
        if c >= INT16_MAX or c <= INT16_MIN:
            flags |= 1 << (bit0 + i)
            c = max(INT16_MIN, min(INT16_MAX, c))
        out.append(c)
    return tuple(out), flags


# ---------------------------------------------------------------- streaming decoder
@dataclass
class DecoderStats:
    frames: int = 0              # valid frames yielded
    bytes_in: int = 0
    bad_crc: int = 0             # complete frames whose CRC did not match
    truncated: int = 0           # frames cut short (the next sync started inside them, or the stream ended)
    garbage_bytes: int = 0       # bytes outside any frame, skipped while hunting for sync
    unknown_version: int = 0     # CRC-valid frames of a major version we do not speak
    unknown_type: int = 0        # CRC-valid frames of a type we do not know
    bad_length: int = 0          # CRC-valid frames whose payload length does not fit the type
    seq_gaps: int = 0            # frames missing according to the sender's sequence numbers
    by_type: dict = field(default_factory=dict)
    last_unknown_version: int | None = None   # the version byte of the last such frame (for the words)

    def dropped(self) -> int:
        return self.bad_crc + self.truncated + self.unknown_version + self.unknown_type + self.bad_length

    def as_dict(self) -> dict:
        d = {k: getattr(self, k) for k in ("frames", "bytes_in", "bad_crc", "truncated", "garbage_bytes",
                                           "unknown_version", "unknown_type", "bad_length", "seq_gaps")}
        d.update({f"frames_{TYPE_NAMES.get(t, hex(t))}": n for t, n in sorted(self.by_type.items())})
        return d


class StreamDecoder:
    """Feed arbitrary byte chunks, get valid frames back; resynchronises after anything.

    Rules (docs/serial-protocol.md, "Decoding"):
    - hunt for SYNC; bytes skipped on the way are garbage;
    - a candidate whose len exceeds MAX_PAYLOAD is not a frame: if a SYNC starts within the
      length it claims, it was a frame cut short and decoding resumes there; otherwise it is a
      false sync: skip one byte (decided once that length has arrived: no frame can start
      before it, so nothing waits on the verdict);
    - an incomplete candidate waits for the rest, unless a complete CRC-valid frame already
      starts inside it: then it was a truncated frame (or a false sync), decided as below
      without waiting, so that frame is neither held back nor lost when the stream ends;
    - a complete candidate with a bad CRC: if another SYNC starts inside it, the candidate
      was a truncated frame and decoding resumes at that SYNC; otherwise it is a bad-CRC
      frame and decoding resumes one byte after its start (so a real frame hiding inside a
      false candidate is still found); the rest of the bad frame's bytes are not counted
      again as garbage;
    - a CRC-valid frame of an unknown major version, unknown type or impossible payload
      length is skipped whole and counted.
    """

    def __init__(self, accept_major: int = VERSION_MAJOR):
        self.accept_major = accept_major
        self.stats = DecoderStats()
        self._buf = bytearray()
        self._bad_extent = 0          # bytes still belonging to the last bad-CRC frame
        self._last_seq: int | None = None

    def reset(self) -> None:
        """Forget partial input (call on reconnect); counters are kept."""
        self._buf.clear()
        self._bad_extent = 0
        self._last_seq = None

    def finish(self) -> None:
        """The stream ended (port closed): a partial frame left over is counted as truncated."""
        if self._buf:
            if self._buf.startswith(SYNC):
                self.stats.truncated += 1
            else:
                self._discard(len(self._buf))
        self.reset()

    def _discard(self, n: int) -> None:
        attributed = min(n, self._bad_extent)
        self._bad_extent -= attributed
        self.stats.garbage_bytes += n - attributed

    def feed(self, data: bytes | bytearray | memoryview) -> list[Frame]:
        return list(self.iter_feed(data))

    def iter_feed(self, data) -> Iterator[Frame]:
        buf = self._buf
        buf += data
        self.stats.bytes_in += len(data)
        st = self.stats
        pos = 0
        n = len(buf)
        try:
            while True:
                i = buf.find(SYNC, pos)
                if i < 0:
                    # keep a trailing 0xAA: it may be the first half of a sync
                    keep = 1 if n > pos and buf[n - 1] == 0xAA else 0
                    self._discard(n - pos - keep)
                    pos = n - keep
                    return
                if i > pos:
                    self._discard(i - pos)
                    pos = i
                if n - pos < HEADER_SIZE:
                    return
                _, version, ftype, seq, length = HEADER.unpack_from(buf, pos)
                end = pos + HEADER_SIZE + length + CRC_SIZE
                if length > MAX_PAYLOAD:
                    j = buf.find(SYNC, pos + 2, min(end, n))
                    if j >= 0:                      # the header ran into the next frame
                        st.truncated += 1
                        self._bad_extent = 0
                        pos = j
                    elif end > n:                   # no frame can start before n (no sync there):
                        return                      # wait, the verdict must not depend on the chunking
                    else:                           # false sync
                        self._discard(1)
                        pos += 1
                    continue
                if end > n:
                    if not _complete_frame_after(buf, pos + 2, n):
                        return
                    st.truncated += 1               # cut short: resume at the first sync inside it
                    self._bad_extent = 0
                    pos = buf.find(SYNC, pos + 2, n)
                    continue
                (crc,) = struct.unpack_from("<H", buf, end - CRC_SIZE)
                if crc16(memoryview(buf)[pos + 2:end - CRC_SIZE]) != crc:
                    # a frame cut one byte short ends with the next frame's first sync byte
                    if end == n and buf[end - 1] == 0xAA:
                        return
                    j = buf.find(SYNC, pos + 2, end + 1)
                    if j >= 0:
                        st.truncated += 1
                        self._bad_extent = 0
                        pos = j
                    else:
                        st.bad_crc += 1
                        self._bad_extent = end - pos - 1
                        pos += 1
                    continue
                # a CRC-valid frame: whatever bad frame we were inside of was not one
                self._bad_extent = 0
                payload = bytes(buf[pos + HEADER_SIZE:end - CRC_SIZE])
                pos = end
                self._track_seq(seq)
                if version >> 4 != self.accept_major:
                    st.unknown_version += 1
                    st.last_unknown_version = version
                    continue
                if ftype not in TYPE_NAMES:
                    st.unknown_type += 1
                    continue
                try:
                    body = decode_payload(ftype, payload)
                except ProtocolError:
                    st.bad_length += 1
                    continue
                st.frames += 1
                st.by_type[ftype] = st.by_type.get(ftype, 0) + 1
                yield Frame(ftype, seq, body, version)
        finally:
            del buf[:pos]

    def _track_seq(self, seq: int) -> None:
        if self._last_seq is not None:
            gap = (seq - self._last_seq - 1) & 0xFFFF
            if gap < 0x8000:          # a large "gap" is a sender restart, not loss
                self.stats.seq_gaps += gap
        self._last_seq = seq


def _complete_frame_after(buf: bytearray, start: int, n: int) -> bool:
    """Whether a complete, CRC-valid frame starts at a sync in buf[start:n]."""
    j = buf.find(SYNC, start, n)
    while j >= 0:
        if n - j >= HEADER_SIZE:
            length = buf[j + HEADER_SIZE - 1]
            end = j + HEADER_SIZE + length + CRC_SIZE
            if length <= MAX_PAYLOAD and end <= n and \
                    crc16(memoryview(buf)[j + 2:end - CRC_SIZE]) == struct.unpack_from("<H", buf, end - CRC_SIZE)[0]:
                return True
        j = buf.find(SYNC, j + 1, n)
    return False


class FrameWriter:
    """Encodes frames with the sender's running sequence number."""

    def __init__(self):
        self.seq = 0
        self.frames = 0

    def frame(self, ftype: int, payload) -> bytes:
        data = encode_frame(ftype, self.seq, payload)
        self.seq = (self.seq + 1) & 0xFFFF
        self.frames += 1
        return data
