"""``python -m firmware_emulator``: the firmware on a serial port, in real time.

    python -m firmware_emulator --port /dev/ttyUSB0      # a real port (or a pty's path)
    python -m firmware_emulator --pty                    # make a pty; prints its path

The board is the kinematic car (no MuJoCo needed). Ctrl-C stops it.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
import tty

import serial

from firmware_emulator.board import KinematicBoard
from firmware_emulator.firmware import Firmware
from firmware_emulator.link import FdLink, SerialLink


class WallBoard(KinematicBoard):
    """The kinematic board on the wall clock (time is monotonic seconds since start)."""

    def __init__(self) -> None:
        super().__init__()
        self._start = time.monotonic()

    def now_s(self) -> float:
        """Wall time since start."""
        return time.monotonic() - self._start


def _open_link(args: argparse.Namespace) -> tuple[object, str]:
    if args.pty:
        master, slave = os.openpty()
        tty.setraw(master)
        tty.setraw(slave)
        return FdLink(master), os.ttyname(slave)
    try:
        port = serial.Serial(args.port, args.baud, timeout=0, exclusive=True)
    except serial.SerialException as error:
        raise SystemExit(
            f"firmware_emulator: cannot open serial port {args.port}: {error}"
        ) from None
    return SerialLink(port), args.port


def main(argv: list[str] | None = None) -> int:
    """Run until interrupted."""
    parser = argparse.ArgumentParser(
        prog="python -m firmware_emulator", description=__doc__.splitlines()[0]
    )
    where = parser.add_mutually_exclusive_group(required=True)
    where.add_argument("--port", help="serial port path to serve")
    where.add_argument("--pty", action="store_true", help="create a pty and serve it")
    parser.add_argument("--baud", type=int, default=115200)
    args = parser.parse_args(argv)
    link, path = _open_link(args)
    board = WallBoard()
    firmware = Firmware(board, link)
    period = firmware.config.controller.control_period_s
    print(f"firmware_emulator: serving {path} (protocol v1, kinematic board)", flush=True)
    next_tick = time.monotonic()
    try:
        while True:
            firmware.step()
            board.advance(period)
            next_tick += period
            time.sleep(max(0.0, next_tick - time.monotonic()))
    except KeyboardInterrupt:
        return 0


if __name__ == "__main__":
    sys.exit(main())
