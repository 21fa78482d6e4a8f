"""Run the firmware in virtual time: a clock for the host side whose waiting runs the board.

In the twin nothing happens between two reads of the serial port unless someone advances time.
``VirtualHost`` is that someone: it is the Clock the host's serial driver waits on, and each
wait runs one firmware tick (read the line, control, write odometry) and lets a control period
pass on the board. Everything is single-threaded and deterministic; the bytes still cross a
real pty in both directions.
"""

from __future__ import annotations

from collections.abc import Callable

from firmware_emulator.board import Board
from firmware_emulator.firmware import Firmware


class VirtualHost:
    """A Clock (``now_s``, ``wait``) driven by the firmware's control loop.

    Args:
        firmware: the firmware to run.
        board: its board; ``advance`` is how time passes.
        after_tick: called after each tick with the board time (e.g. to render cameras).
    """

    def __init__(
        self, firmware: Firmware, board: Board, after_tick: Callable[[float], None] | None = None
    ) -> None:
        self.firmware = firmware
        self.board = board
        self._period_s = firmware.config.controller.control_period_s
        self._after_tick = after_tick
        self.ticks = 0

    def now_s(self) -> float:
        """Board time: the one clock of the twin."""
        return self.board.now_s()

    def wait(self, timeout_s: float, fileno: int | None = None) -> None:
        """Let one control period pass on the board, then run the firmware's loop once.

        Whatever the timeout: a waiter with time left calls again; a control period is the
        quantum of the world. The loop runs at the end of the period, so what it sends is
        read by the waiter at the time it was measured (no transport delay on a pty), and a
        command written before the wait is acted on at the next loop, as on the Arduino.
        """
        del timeout_s, fileno  # virtual time: waiting is simply running the world
        self.board.advance(self._period_s)
        self.firmware.step()
        self.ticks += 1
        if self._after_tick is not None:
            self._after_tick(self.board.now_s())
