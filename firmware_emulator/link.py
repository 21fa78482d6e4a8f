"""The firmware's end of the serial line: a byte link, and fault injection on it."""

from __future__ import annotations

import contextlib
import errno
import os
from collections.abc import Callable
from typing import Protocol

import numpy as np


class ByteLink(Protocol):
    """A serial line seen from one end: non-blocking reads, writes that do not block long."""

    def read(self) -> bytes:
        """Whatever bytes have arrived (possibly none); never blocks."""
        ...

    def write(self, data: bytes) -> None:
        """Send bytes; a line with no one listening loses them."""
        ...


class FdLink:
    """A file descriptor in raw, non-blocking mode: the master side of a pty in the twin."""

    def __init__(self, fd: int) -> None:
        self.fd = fd
        os.set_blocking(fd, False)
        self.hung_up = False

    def read(self) -> bytes:
        """Read all pending bytes; nothing when none or when the other side hung up."""
        chunks = []
        while True:
            try:
                chunk = os.read(self.fd, 4096)
            except BlockingIOError:
                break
            except OSError as error:
                if error.errno == errno.EIO:  # the slave side is closed: nobody listening
                    self.hung_up = True
                    break
                raise
            if not chunk:
                break
            chunks.append(chunk)
        return b"".join(chunks)

    def write(self, data: bytes) -> None:
        """Write what fits; a full buffer (a host not reading) drops the rest, like a UART."""
        with contextlib.suppress(BlockingIOError, OSError):
            os.write(self.fd, data)


class SerialLink:
    """A pyserial port (a real UART, or a pty by its path) with a zero read timeout."""

    def __init__(self, port: object) -> None:
        self._port = port

    def read(self) -> bytes:
        """Pending bytes."""
        waiting = self._port.in_waiting
        return self._port.read(waiting) if waiting else b""

    def write(self, data: bytes) -> None:
        """Write and flush."""
        self._port.write(data)


class CorruptingLink:
    """Flips one random bit in a fraction ``probability`` of the bytes, both directions."""

    def __init__(self, link: ByteLink, probability: float, rng: np.random.Generator) -> None:
        if not 0.0 <= probability <= 1.0:
            raise ValueError(f"corruption probability must be in [0, 1], got {probability}")
        self._link = link
        self._p = probability
        self._rng = rng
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

    def read(self) -> bytes:
        """Read through the corruption."""
        return self._corrupt(self._link.read())

    def write(self, data: bytes) -> None:
        """Write through the corruption."""
        self._link.write(self._corrupt(data))


class CuttableLink:
    """A line that goes dead (both directions) once ``is_cut()`` says so: an unplugged cable."""

    def __init__(self, link: ByteLink, is_cut: Callable[[], bool]) -> None:
        self._link = link
        self._is_cut = is_cut

    def read(self) -> bytes:
        """Bytes from the host, unless the cable is cut (then they are lost)."""
        data = self._link.read()  # drain the pty either way
        return b"" if self._is_cut() else data

    def write(self, data: bytes) -> None:
        """Bytes to the host, unless the cable is cut."""
        if not self._is_cut():
            self._link.write(data)
