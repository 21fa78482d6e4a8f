"""Clocks for HAL backends: what ``now`` is and how to wait for input."""

from __future__ import annotations

import select
import time
from typing import Protocol


class WaitingClock(Protocol):
    """A clock a driver can wait on for input from a file descriptor.

    On the robot this is the wall clock and waiting blocks in select(); in the twin it is
    virtual and waiting runs the world (firmware_emulator/host.py).
    """

    def now_s(self) -> float:
        """Current time, seconds; never decreases."""
        ...

    def wait(self, timeout_s: float, fileno: int | None = None) -> None:
        """Return when ``fileno`` may be readable or about ``timeout_s`` has passed."""
        ...


class WallClock:
    """Monotonic wall time; waits in select() on the port's descriptor."""

    def now_s(self) -> float:
        """time.monotonic()."""
        return time.monotonic()

    def wait(self, timeout_s: float, fileno: int | None = None) -> None:
        """Block until the descriptor is readable or the timeout passes."""
        timeout_s = max(0.0, timeout_s)
        if fileno is None:
            time.sleep(timeout_s)
        else:
            select.select([fileno], [], [], timeout_s)
