"""Firmware in the loop: SerialRobot <-> pty <-> firmware <-> the MuJoCo car.

The firmware is the Python emulator, or the C binary on simavr (``firmware="avr"``,
firmware_emulator/avr.py): the same pty, board and lock-step either way.

The stack's real serial driver opens the slave side of a pty by its path with pyserial; the
firmware emulator reads and writes the master side; its board is the MuJoCo car. One thread,
virtual time: the driver's clock is the firmware's loop (firmware_emulator/host.py), so a run
is as deterministic as with SimRobot while every command and reading crosses the wire format.
Fault injection sits on the firmware's end of the line: bit flips (corruption) and a cut.

A line too corrupted to carry a HELLO and its HELLO_ACK fails the construction, within a bounded
handshake (at most 5 s of sim time), with ``HandshakeFailed`` saying how likely a round trip was.
"""

from __future__ import annotations

import contextlib
import os
import tty
from dataclasses import dataclass
from typing import Any

import numpy as np

from ballbot.hal import protocol
from ballbot.hal.serial_robot import HandshakeFailed, SerialRobot, SerialRobotConfig
from firmware_emulator.avr_firmware import AvrFirmware
from firmware_emulator.firmware import Firmware, FirmwareConfig
from firmware_emulator.host import VirtualHost
from firmware_emulator.link import ByteLink, CorruptingLink, CuttableLink, FdLink
from sim.camera_rig import SimCameraRig
from sim.mujoco_board import MujocoBoard
from sim.sensors import Gyro
from sim.sim_robot import SimRobotConfig, whole_ratio
from sim.world import World

# A pty has no transit time: the answer to a HELLO comes within one 10 ms loop of the firmware,
# so the driver may ask every 50 ms; 100 HELLOs bound the handshake at 5 s of sim time.
HANDSHAKE_TIMEOUT_S = 0.05
HANDSHAKE_ATTEMPTS = 100


def intact_probability(message_type: type[protocol.Message], corruption: float) -> float:
    """Chance a frame of ``message_type`` crosses a line flipping a bit in ``corruption`` of bytes.

    Every byte of its COBS encoding and its trailing delimiter must be untouched, and at least
    one of its leading delimiter and the previous frame's trailing one.
    """
    return (1.0 - corruption) ** (protocol.wire_bytes(message_type) - 1) * (1.0 - corruption**2)


def handshake_probability(corruption: float) -> float:
    """Chance one HELLO and its HELLO_ACK both arrive whole on a corrupted line."""
    return intact_probability(protocol.Hello, corruption) * intact_probability(
        protocol.HelloAck, corruption
    )


@dataclass(frozen=True, slots=True, kw_only=True)
class LinkFaults:
    """Faults injected on the serial line.

    Attributes:
        corruption: fraction of bytes, each direction, that get one random bit flipped.
        cut_at_s: from this sim time on, nothing crosses the line either way.
    """

    corruption: float = 0.0
    cut_at_s: float | None = None


def _firmware(
    kind: str, board: MujocoBoard, link: ByteLink, config: FirmwareConfig
) -> Firmware | AvrFirmware:
    """The Python emulator ("python") or the C binary in simavr ("avr") on the car."""
    if kind == "python":
        return Firmware(board, link, config)
    if kind == "avr":
        built = FirmwareConfig()  # the binary's constants were generated from the defaults
        if config.odometry_every_ticks != built.odometry_every_ticks:
            raise ValueError(
                f"the AVR binary sends ODOMETRY every {built.odometry_every_ticks} ticks; "
                f"this scenario asks for every {config.odometry_every_ticks}"
            )
        return AvrFirmware(board, link, config)
    raise ValueError(f"unknown firmware {kind!r} (python or avr)")


class FirmwareInTheLoop:
    """The whole chain, built and wired; ``robot`` is the stack's Robot."""

    def __init__(
        self,
        world: World,
        config: SimRobotConfig,
        rng: np.random.Generator,
        faults: LinkFaults = LinkFaults(),
        link_rng: np.random.Generator | None = None,
        firmware: str = "python",
    ) -> None:
        self.world = world
        self._master, self._slave = os.openpty()
        for fd in (self._master, self._slave):
            tty.setraw(fd)  # no line discipline: bytes are bytes
        link: ByteLink = FdLink(self._master)
        self.corruption: CorruptingLink | None = None
        if faults.corruption > 0.0:
            link = self.corruption = CorruptingLink(
                link, faults.corruption, link_rng or np.random.default_rng(0)
            )
        if faults.cut_at_s is not None:
            cut_at = faults.cut_at_s
            link = CuttableLink(link, lambda: world.time_s >= cut_at)
        gyro_rng, camera_rng = rng.spawn(2)
        cameras = (
            SimCameraRig(world, config.camera_rate_hz, config.image, camera_rng)
            if config.cameras
            else None
        )
        self.board = MujocoBoard(
            world,
            Gyro(config.gyro, gyro_rng),
            counts_per_m=config.firmware.counts_per_m,
            cameras=cameras,
        )
        every = whole_ratio(
            config.firmware.control_rate_hz,
            config.odometry_rate_hz,
            "the control rate over the odometry rate",
        )
        settings = FirmwareConfig(controller=config.firmware, odometry_every_ticks=every)
        self.firmware = _firmware(firmware, self.board, link, settings)
        self.host = VirtualHost(self.firmware, self.board)
        self.board.capture_due_frame()
        try:
            self.robot = self._connect(cameras, faults.corruption)
        except BaseException:
            self.firmware.close()
            raise

    def _connect(self, cameras: SimCameraRig | None, corruption: float) -> SerialRobot:
        """The driver on the pty's slave, handshaken; the pty closed if it cannot be."""
        config = SerialRobotConfig(
            port=os.ttyname(self._slave),
            handshake_timeout_s=HANDSHAKE_TIMEOUT_S,
            handshake_attempts=HANDSHAKE_ATTEMPTS,
        )
        try:
            return SerialRobot(config, clock=self.host, camera_rig=cameras)
        except HandshakeFailed as error:
            self._close_pty()
            if corruption == 0.0:
                raise
            raise HandshakeFailed(
                f"{error}; the line flips a bit in {corruption:.3g} of the bytes each way, so a "
                f"HELLO and its HELLO_ACK both arrive whole with probability "
                f"{handshake_probability(corruption):.2g}"
            ) from None
        except BaseException:
            self._close_pty()
            raise

    @property
    def frames_rendered(self) -> int:
        """Stereo pairs rendered so far."""
        return self.board.cameras.captured if self.board.cameras else 0

    def watchdog_trips(self) -> list[tuple[float, float]]:
        """(last DRIVE received, motors stopped) for every trip since the firmware's boot."""
        return self.firmware.watchdog_trips()

    def link_report(self) -> dict[str, Any]:
        """The link's counters for the report: the driver's, and the firmware's own."""
        return {
            **self.robot.stats.as_dict(),
            **self.firmware.link_counters(),
            "bytes_corrupted": self.corruption.bytes_corrupted if self.corruption else 0,
        }

    def close(self) -> None:
        """Close the driver, the rig, the firmware and both ends of the pty."""
        self.robot.close()
        self.firmware.close()
        self._close_pty()

    def _close_pty(self) -> None:
        for fd in (self._master, self._slave):
            with contextlib.suppress(OSError):
                os.close(fd)
