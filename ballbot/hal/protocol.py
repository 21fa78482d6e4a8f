"""The serial protocol between the PandaBoard (host) and the Arduino Mega (firmware).

One definition of the wire format, used by the serial HAL driver and by the firmware emulator.
A frame on the wire is COBS(header + body + crc) between two 0x00 delimiters:

- header: message id (u8) and a sequence number (u16, per sender, wrapping);
- body: the message's fixed little-endian struct;
- crc: CRC-16/CCITT-FALSE of header + body, little-endian u16.

docs/protocol.md tables every message and field. Decoding never raises: a frame with a bad CRC,
a broken COBS encoding, a wrong length or an unknown id is dropped and counted, and the decoder
resynchronizes at the next delimiter. The leading delimiter ends whatever line noise came before
the frame, so the frame itself is not glued onto the noise and lost; the empty frame between
one frame's trailing and the next one's leading delimiter is nothing (not counted), and a frame
sent without the leading delimiter (an older sender) still decodes.
"""

from __future__ import annotations

import enum
import math
import struct
from dataclasses import dataclass, field, fields
from typing import ClassVar

from ballbot.hal.cobs import CobsError, cobs_decode, cobs_encode
from ballbot.hal.crc16 import crc16_ccitt_false

PROTOCOL_VERSION = 1
DELIMITER = b"\x00"
HEADER = struct.Struct("<BH")
CRC = struct.Struct("<H")
MAX_FRAME_BYTES = 64  # longest encoded frame a receiver buffers before giving up on it
# The slowest line the protocol's own traffic fits on: the firmware sends ODOMETRY (23 bytes on
# the wire) at 50 Hz and STATUS (26) at 1 Hz, 1176 bytes/s = 11760 baud at 8N1 (10 bits a byte),
# before any reply; 19200 is the next standard rate above it.
MIN_BAUD = 19200
MAX_BAUD = 2_000_000  # the ATmega2560's fastest at 16 MHz (F_CPU / 8, double-speed mode)
BITS_PER_BYTE = 10  # 8N1: start bit, 8 data bits, stop bit
# The base controller's control tick: its odometry rate divides it (ODOMETRY goes out every n-th
# tick), and the twin's physics step divides its period.
CONTROL_RATE_HZ = 100.0


# What an honest ODOMETRY can say: the SparkFun 9DOF's gyro (ITG-3200) reads at most
# 2000 deg/s, and no 1:10 car on a court reaches 30 m/s. A reading past either (or NaN) passed
# the CRC but is a firmware or sensor fault: the host drops it (LinkStats.implausible).
MAX_YAW_RATE_RADPS = math.radians(2000.0)
MAX_SPEED_MPS = 30.0


def odometry_problem(speed_mps: float, yaw_rate_radps: float) -> str | None:
    """What is impossible about an ODOMETRY's readings, in words; None: nothing."""
    if not (math.isfinite(speed_mps) and abs(speed_mps) <= MAX_SPEED_MPS):
        return f"speed {speed_mps!r} m/s (at most {MAX_SPEED_MPS:g})"
    if not (math.isfinite(yaw_rate_radps) and abs(yaw_rate_radps) <= MAX_YAW_RATE_RADPS):
        return (
            f"yaw rate {yaw_rate_radps!r} rad/s (the gyro reads at most {MAX_YAW_RATE_RADPS:.1f})"
        )
    return None


class PickupCode(enum.IntEnum):
    """Roller state on the wire (DRIVE.pickup)."""

    OFF = 0
    INTAKE = 1
    EJECT = 2


class ResetCause(enum.IntEnum):
    """Why the firmware last booted (HELLO_ACK and STATUS)."""

    POWER_ON = 0
    BROWN_OUT = 1
    WATCHDOG = 2
    SOFTWARE = 3


class Flags(enum.IntFlag):
    """Status bits carried by ODOMETRY and STATUS."""

    NONE = 0
    WATCHDOG_TRIPPED = 1  # no DRIVE for 250 ms: drive and rollers stopped
    LINKED = 2  # a host completed the handshake since boot; DRIVE is obeyed
    LOW_BATTERY = 4  # battery below 6.6 V (about 75% charge on a 7.2 V NiMH pack)


class FaultCode(enum.IntEnum):
    """FAULT.code."""

    DRIVE_WATCHDOG = 1  # the watchdog stopped the motors
    BAD_VERSION = 2  # a HELLO asked for a protocol version the firmware does not speak
    NOT_LINKED = 3  # a DRIVE or MOUNT arrived before the handshake; ignored
    RX_OVERFLOW = 4  # bytes arrived while the receive buffer was full and were lost


@dataclass(frozen=True, slots=True, kw_only=True)
class Message:
    """A protocol message: subclasses set ID and FORMAT (their body's struct)."""

    ID: ClassVar[int]
    FORMAT: ClassVar[str]

    def body(self) -> bytes:
        """The message's fields packed into its struct."""
        values = [getattr(self, f.name) for f in fields(self)]
        return struct.pack(self.FORMAT, *values)

    @classmethod
    def from_body(cls, body: bytes) -> Message:
        """Unpack a body (its length already checked)."""
        return cls(
            **dict(zip((f.name for f in fields(cls)), struct.unpack(cls.FORMAT, body), strict=True))
        )


# --- host -> firmware ------------------------------------------------------------------------


@dataclass(frozen=True, slots=True, kw_only=True)
class Hello(Message):
    """Host opens the link; the firmware answers HELLO_ACK and starts obeying DRIVE."""

    ID: ClassVar[int] = 0x01
    FORMAT: ClassVar[str] = "<H"
    protocol_version: int = PROTOCOL_VERSION


@dataclass(frozen=True, slots=True, kw_only=True)
class Drive(Message):
    """Speed setpoint, steering angle and roller state; feeds the 250 ms watchdog."""

    ID: ClassVar[int] = 0x10
    FORMAT: ClassVar[str] = "<ffB"
    speed_mps: float
    steering_rad: float
    pickup: int = PickupCode.OFF


@dataclass(frozen=True, slots=True, kw_only=True)
class Mount(Message):
    """Pan and tilt servo setpoints."""

    ID: ClassVar[int] = 0x11
    FORMAT: ClassVar[str] = "<ff"
    pan_rad: float
    tilt_rad: float


@dataclass(frozen=True, slots=True, kw_only=True)
class Ping(Message):
    """Round-trip probe; the firmware echoes the nonce in PONG."""

    ID: ClassVar[int] = 0x20
    FORMAT: ClassVar[str] = "<I"
    nonce: int


# --- firmware -> host ------------------------------------------------------------------------


@dataclass(frozen=True, slots=True, kw_only=True)
class HelloAck(Message):
    """Answer to HELLO: the firmware's version, identity and boot."""

    ID: ClassVar[int] = 0x81
    FORMAT: ClassVar[str] = "<H16sHB"
    protocol_version: int
    firmware_id: bytes
    boot_count: int
    reset_cause: int

    @property
    def firmware_name(self) -> str:
        """firmware_id without its zero padding."""
        return self.firmware_id.rstrip(b"\x00").decode("ascii", errors="replace")


@dataclass(frozen=True, slots=True, kw_only=True)
class Odometry(Message):
    """Sent at a fixed interval (50 Hz): firmware time, encoder, speed, yaw rate, flags.

    encoder_count is the 16-bit hardware counter (wraps every 65536 counts, 321 m at
    204 counts/m); firmware_time_us wraps every 71.6 minutes. The host unwraps both.
    """

    ID: ClassVar[int] = 0x90
    FORMAT: ClassVar[str] = "<IHffB"
    firmware_time_us: int
    encoder_count: int
    speed_mps: float
    yaw_rate_radps: float
    flags: int


@dataclass(frozen=True, slots=True, kw_only=True)
class Status(Message):
    """Sent at 1 Hz and on every boot: health and the firmware's own link counters."""

    ID: ClassVar[int] = 0x91
    FORMAT: ClassVar[str] = "<IBBHHHHHH"
    firmware_time_us: int
    flags: int
    reset_cause: int
    battery_mv: int
    watchdog_trips: int
    rx_frames: int
    rx_dropped_crc: int
    rx_dropped_framing: int
    rx_unknown: int


@dataclass(frozen=True, slots=True, kw_only=True)
class Fault(Message):
    """Something the host should know now (see FaultCode)."""

    ID: ClassVar[int] = 0x92
    FORMAT: ClassVar[str] = "<IBH"
    firmware_time_us: int
    code: int
    detail: int


@dataclass(frozen=True, slots=True, kw_only=True)
class Pong(Message):
    """Answer to PING."""

    ID: ClassVar[int] = 0xA0
    FORMAT: ClassVar[str] = "<II"
    nonce: int
    firmware_time_us: int


MESSAGES: dict[int, type[Message]] = {
    cls.ID: cls for cls in (Hello, Drive, Mount, Ping, HelloAck, Odometry, Status, Fault, Pong)
}
BODY_BYTES: dict[int, int] = {i: struct.calcsize(cls.FORMAT) for i, cls in MESSAGES.items()}


def encode_frame(message: Message, seq: int) -> bytes:
    """The bytes on the wire for ``message`` with sequence number ``seq`` (mod 2^16).

    A delimiter before the frame as well as after it: a receiver that has been fed line noise
    since the last frame drops the noise at the leading one and gets this frame whole.
    """
    payload = HEADER.pack(message.ID, seq & 0xFFFF) + message.body()
    return DELIMITER + cobs_encode(payload + CRC.pack(crc16_ccitt_false(payload))) + DELIMITER


def wire_bytes(message_type: type[Message]) -> int:
    """Bytes a frame of ``message_type`` takes on the wire: both delimiters and COBS included.

    COBS adds one code byte to a payload under 254 bytes (every frame of this protocol).
    """
    return 2 + 1 + HEADER.size + BODY_BYTES[message_type.ID] + CRC.size


@dataclass(frozen=True, slots=True)
class Received:
    """A decoded message and the sequence number it came with."""

    message: Message
    seq: int


@dataclass(slots=True)
class DecoderStats:
    """What a decoder has seen."""

    frames: int = 0
    dropped_crc: int = 0
    dropped_framing: int = 0
    unknown: int = 0


@dataclass(slots=True)
class FrameDecoder:
    """Turns a byte stream into messages, dropping and counting whatever is broken."""

    stats: DecoderStats = field(default_factory=DecoderStats)
    _buffer: bytearray = field(default_factory=bytearray)
    _overflow: bool = False

    def feed(self, data: bytes) -> list[Received]:
        """Take bytes from the wire; return the intact messages they complete. Never raises.

        Two delimiters in a row (one frame's trailing, the next one's leading) enclose an empty
        frame, which is nothing: neither a message nor a drop.
        """
        out: list[Received] = []
        for chunk_end, piece in _split_keep(data):
            if self._overflow:
                if chunk_end:
                    self._overflow = False
                continue
            self._buffer += piece
            if len(self._buffer) > MAX_FRAME_BYTES:
                self.stats.dropped_framing += 1
                self._buffer.clear()
                self._overflow = not chunk_end
                continue
            if chunk_end:
                frame = bytes(self._buffer)
                self._buffer.clear()
                if frame:
                    received = self._decode(frame)
                    if received is not None:
                        out.append(received)
        return out

    def _decode(self, frame: bytes) -> Received | None:
        try:
            payload = cobs_decode(frame)
        except CobsError:
            self.stats.dropped_framing += 1
            return None
        if len(payload) < HEADER.size + CRC.size:
            self.stats.dropped_framing += 1
            return None
        body_end = len(payload) - CRC.size
        (crc,) = CRC.unpack_from(payload, body_end)
        if crc != crc16_ccitt_false(payload[:body_end]):
            self.stats.dropped_crc += 1
            return None
        message_id, seq = HEADER.unpack_from(payload)
        cls = MESSAGES.get(message_id)
        if cls is None:
            self.stats.unknown += 1
            return None
        body = payload[HEADER.size : body_end]
        if len(body) != BODY_BYTES[message_id]:
            self.stats.dropped_framing += 1
            return None
        message = cls.from_body(body)
        if not all(math.isfinite(v) for v in _floats(message)):
            self.stats.dropped_framing += 1
            return None
        self.stats.frames += 1
        return Received(message=message, seq=seq)


def _floats(message: Message) -> list[float]:
    return [
        getattr(message, f.name)
        for f in fields(message)
        if isinstance(getattr(message, f.name), float)
    ]


def _split_keep(data: bytes) -> list[tuple[bool, bytes]]:
    """Split at delimiters: (ends_a_frame, piece) for each piece, the last one open."""
    parts = data.split(DELIMITER)
    return [(True, p) for p in parts[:-1]] + [(False, parts[-1])]


def sequence_gap(previous: int | None, seq: int) -> int:
    """Frames missing between two sequence numbers (mod 2^16); 0 for the first or the next."""
    if previous is None:
        return 0
    return (seq - previous - 1) & 0xFFFF
