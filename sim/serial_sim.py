"""Firmware in the loop: SerialRobot <-> pty <-> firmware emulator <-> the MuJoCo car.

The stack's real serial driver opens the slave side of a pty by its path with pyserial; the
firmware emulator reads and writes the master side; its board is the MuJoCo car. One thread,
virtual time: the driver's clock is the firmware's loop (firmware_emulator/host.py), so a run
is as deterministic as with SimRobot while every command and reading crosses the wire format.
Fault injection sits on the firmware's end of the line: bit flips (corruption) and a cut.
"""

from __future__ import annotations

import contextlib
import os
import tty
from dataclasses import dataclass
from typing import Any

import numpy as np

from ballbot.hal.serial_robot import SerialRobot, SerialRobotConfig
from firmware_emulator.firmware import Firmware, FirmwareConfig
from firmware_emulator.host import VirtualHost
from firmware_emulator.link import ByteLink, CorruptingLink, CuttableLink, FdLink
from sim.camera_rig import SimCameraRig
from sim.mujoco_board import MujocoBoard
from sim.sensors import Gyro
from sim.sim_robot import SimRobotConfig, whole_ratio
from sim.world import World


@dataclass(frozen=True, slots=True, kw_only=True)
class LinkFaults:
    """Faults injected on the serial line.

    Attributes:
        corruption: fraction of bytes, each direction, that get one random bit flipped.
        cut_at_s: from this sim time on, nothing crosses the line either way.
    """

    corruption: float = 0.0
    cut_at_s: float | None = None


class FirmwareInTheLoop:
    """The whole chain, built and wired; ``robot`` is the stack's Robot."""

    def __init__(
        self,
        world: World,
        config: SimRobotConfig,
        rng: np.random.Generator,
        faults: LinkFaults = LinkFaults(),
        link_rng: np.random.Generator | None = None,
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
        self.firmware = Firmware(
            self.board, link, FirmwareConfig(controller=config.firmware, odometry_every_ticks=every)
        )
        self.host = VirtualHost(self.firmware, self.board)
        self.board.capture_due_frame()
        # A corrupted line loses HELLOs too: keep asking (each attempt is 0.5 s of sim time).
        attempts = 5 if faults.corruption == 0.0 else 20
        self.robot = SerialRobot(
            SerialRobotConfig(port=os.ttyname(self._slave), handshake_attempts=attempts),
            clock=self.host,
            camera_rig=cameras,
        )

    @property
    def frames_rendered(self) -> int:
        """Stereo pairs rendered so far."""
        return self.board.cameras.captured if self.board.cameras else 0

    def watchdog_trips(self) -> list[tuple[float, float]]:
        """(last DRIVE received, motors stopped) for every trip since the firmware's boot."""
        return list(self.firmware.controller.trips)

    def link_report(self) -> dict[str, Any]:
        """The link's counters for the report: the driver's, and the firmware's own."""
        decoded = self.firmware.decoder.stats
        return {
            **self.robot.stats.as_dict(),
            "firmware_rx": {
                "frames": decoded.frames,
                "dropped_crc": decoded.dropped_crc,
                "dropped_framing": decoded.dropped_framing,
                "unknown": decoded.unknown,
            },
            "bytes_corrupted": self.corruption.bytes_corrupted if self.corruption else 0,
            "firmware_boots": self.firmware.boot_count,
        }

    def close(self) -> None:
        """Close the driver, the rig and both ends of the pty."""
        self.robot.close()
        for fd in (self._master, self._slave):
            with contextlib.suppress(OSError):
                os.close(fd)
