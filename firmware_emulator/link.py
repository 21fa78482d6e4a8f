"""The firmware's end of the serial line: a byte link, and fault injection on it.

A link never blocks and never raises into the firmware's loop: a read takes at most what it is
asked for (the UART model asks for what the line could have carried, firmware_emulator/uart.py),
and a write that does not fit, or finds nobody at the other end, loses bytes and counts them.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Protocol

import numpy as np
import serial

from ballbot.hal.protocol import FrameDecoder, Message, encode_frame


class ByteLink(Protocol):
    """A serial line seen from one end: bounded non-blocking reads, writes that never block."""

    def read(self, max_bytes: int) -> bytes:
        """Up to ``max_bytes`` of the bytes that have arrived (possibly none); never blocks."""
        ...

    def write(self, data: bytes) -> None:
        """Send bytes; what does not fit, or finds no one listening, is lost."""
        ...


def _write_nonblocking(fd: int, data: bytes) -> int:
    """Bytes of ``data`` written to a non-blocking descriptor: 0 when full or hung up."""
    try:
        return os.write(fd, data)
    except OSError:  # EAGAIN: the buffer is full; EIO: the other side has closed
        return 0


class MemoryLine:
    """Both ends of a line in memory, for tests and benchmarks with no pty.

    The firmware's end is a ``ByteLink`` (``read``, ``write``); the host's end queues frames
    for it (``send``) and decodes what it sent back (``received``).
    """

    def __init__(self) -> None:
        self.to_firmware = bytearray()
        self.from_firmware = bytearray()
        self.decoder = FrameDecoder()
        self.seq = 0

    def read(self, max_bytes: int) -> bytes:
        """The firmware's end: what the host sent, up to ``max_bytes``."""
        data = bytes(self.to_firmware[:max_bytes])
        del self.to_firmware[:max_bytes]
        return data

    def write(self, data: bytes) -> None:
        """The firmware's end: what it sends."""
        self.from_firmware += data

    def send(self, message: Message) -> None:
        """The host's end: queue one frame."""
        self.to_firmware += encode_frame(message, self.seq)
        self.seq += 1

    def received(self) -> list[Message]:
        """The host's end: the messages the firmware sent since the last call."""
        data, self.from_firmware = bytes(self.from_firmware), bytearray()
        return [r.message for r in self.decoder.feed(data)]


class FdLink:
    """A file descriptor in raw, non-blocking mode: the master side of a pty in the twin.

    Attributes:
        hung_up: the other side has closed (reads and writes fail with EIO).
        bytes_lost: bytes written that did not fit (a host not reading) or found no one.
    """

    def __init__(self, fd: int) -> None:
        self.fd = fd
        os.set_blocking(fd, False)
        self.hung_up = False
        self.bytes_lost = 0

    def read(self, max_bytes: int) -> bytes:
        """Read up to ``max_bytes``; nothing when none are pending or the other side hung up."""
        chunks: list[bytes] = []
        left = max_bytes
        while left > 0:
            try:
                chunk = os.read(self.fd, left)
            except BlockingIOError:
                break
            except OSError:  # EIO: the slave side is closed, nobody listening
                self.hung_up = True
                break
            if not chunk:
                break
            chunks.append(chunk)
            left -= len(chunk)
        return b"".join(chunks)

    def write(self, data: bytes) -> None:
        """Write what fits; a full buffer (a host not reading) loses the rest, like a UART."""
        self.bytes_lost += len(data) - _write_nonblocking(self.fd, data)


class SerialLink:
    """A pyserial port (a real UART, or a pty by its path), read and written without blocking.

    pyserial's own write with a zero write timeout spins while the driver's buffer is full, so
    writes go to the port's (non-blocking) descriptor directly.

    Attributes:
        hung_up: the port failed (a USB adapter unplugged, the pty's master closed).
        bytes_lost: bytes written that did not fit or found the port gone.
    """

    def __init__(self, port: serial.Serial) -> None:
        self._port = port
        self.hung_up = False
        self.bytes_lost = 0

    def read(self, max_bytes: int) -> bytes:
        """Up to ``max_bytes`` pending bytes; nothing once the port has failed."""
        if self.hung_up:
            return b""
        try:
            waiting = self._port.in_waiting
            return self._port.read(min(waiting, max_bytes)) if waiting and max_bytes > 0 else b""
        except (serial.SerialException, OSError):
            self.hung_up = True
            return b""

    def write(self, data: bytes) -> None:
        """Write what fits now; the rest is lost (counted)."""
        written = 0 if self.hung_up else _write_nonblocking(self._port.fileno(), data)
        self.bytes_lost += len(data) - written


class CorruptingLink:
    """Flips one random bit in a fraction ``probability`` of the bytes, both directions.

    ``writes=False`` leaves what is written through it whole: only what is read is corrupted
    (a test that needs the far end's answers intact).
    """

    def __init__(
        self,
        link: ByteLink,
        probability: float,
        rng: np.random.Generator,
        *,
        writes: bool = True,
    ) -> None:
        if not 0.0 <= probability <= 1.0:
            raise ValueError(f"corruption probability must be in [0, 1], got {probability}")
        self._link = link
        self._p = probability
        self._rng = rng
        self._writes = writes
        self.bytes_corrupted = 0

    def _corrupt(self, data: bytes) -> bytes:
        if not data or self._p == 0.0:
            return data
        hit = self._rng.random(len(data)) < self._p
        if not hit.any():
            return data
        out = np.frombuffer(data, dtype=np.uint8).copy()
        bits = self._rng.integers(0, 8, size=int(hit.sum()))
        out[hit] ^= (1 << bits).astype(np.uint8)
        self.bytes_corrupted += int(hit.sum())
        return out.tobytes()

    def read(self, max_bytes: int) -> bytes:
        """Read through the corruption."""
        return self._corrupt(self._link.read(max_bytes))

    def write(self, data: bytes) -> None:
        """Write through the corruption (unless made with ``writes=False``)."""
        self._link.write(self._corrupt(data) if self._writes else data)


class CuttableLink:
    """A line that goes dead (both directions) once ``is_cut()`` says so: an unplugged cable."""

    def __init__(self, link: ByteLink, is_cut: Callable[[], bool]) -> None:
        self._link = link
        self._is_cut = is_cut

    def read(self, max_bytes: int) -> bytes:
        """Bytes from the host, unless the cable is cut (then they are lost)."""
        data = self._link.read(max_bytes)  # drain the pty either way
        return b"" if self._is_cut() else data

    def write(self, data: bytes) -> None:
        """Bytes to the host, unless the cable is cut."""
        if not self._is_cut():
            self._link.write(data)
