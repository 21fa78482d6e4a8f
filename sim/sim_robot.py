"""SimRobot: the HAL backend that is the MuJoCo car, its firmware and its sensors.

It runs the firmware's base controller (firmware_emulator/base_controller.py) directly at its
control rate on the MuJoCo board (sim/mujoco_board.py), reads odometry from it at the firmware's
rate, and takes frames from the twin's camera rig. The clock is the physics time: ``next_event``
advances it a control period at a time. Firmware in the loop, with the same board behind a pty
and the serial driver, is sim/serial_sim.py.
"""

from __future__ import annotations

import collections
import math
from dataclasses import dataclass, field

import numpy as np

from ballbot.geometry import ballbot_robot
from ballbot.hal.calibration import RigCalibration
from ballbot.hal.messages import DriveCommand, Event, MountCommand, Odometry, Pickup
from ballbot.hal.protocol import PickupCode
from ballbot.hal.robot import CommandLimits, command_limits
from firmware_emulator.base_controller import BaseController, BaseControllerConfig
from sim.calibration import rig_calibration
from sim.camera_rig import SimCameraRig
from sim.mujoco_board import MujocoBoard
from sim.sensors import Gyro, GyroModel, ImageModel
from sim.world import World

PICKUP_CODES = {
    Pickup.OFF: PickupCode.OFF,
    Pickup.INTAKE: PickupCode.INTAKE,
    Pickup.EJECT: PickupCode.EJECT,
}


@dataclass(frozen=True, slots=True, kw_only=True)
class SimRobotConfig:
    """Rates and sensor models of the simulated robot.

    Attributes:
        odometry_rate_hz: the firmware's odometry rate; a divisor of its control rate.
        camera_rate_hz: stereo frame rate.
        cameras: render frames at all (scripted drives need none).
        firmware: the base controller's parameters.
        gyro: the gyro's noise model.
        image: the cameras' blur and noise.
        link_cut_at_s: from this time on, drive and mount commands never reach the firmware
            (a cut cable; the watchdog must stop the car).
    """

    odometry_rate_hz: float = 50.0
    camera_rate_hz: float = 15.0
    cameras: bool = True
    firmware: BaseControllerConfig = field(default_factory=BaseControllerConfig)
    gyro: GyroModel = field(default_factory=GyroModel)
    image: ImageModel = field(default_factory=ImageModel)
    link_cut_at_s: float | None = None


def whole_ratio(numerator: float, denominator: float, what: str) -> int:
    """``numerator / denominator`` when it is a whole number; ValueError naming ``what``."""
    ratio = numerator / denominator
    if abs(ratio - round(ratio)) > 1e-6 or round(ratio) < 1:
        raise ValueError(f"{what} must be a whole multiple, got {numerator:g} / {denominator:g}")
    return round(ratio)


class SimRobot:
    """The Robot Protocol over the MuJoCo World."""

    def __init__(self, world: World, config: SimRobotConfig, rng: np.random.Generator) -> None:
        self.world = world
        self.config = config
        self._limits = command_limits(ballbot_robot())
        self._firmware = BaseController(config.firmware)
        self._firmware.set_mount_position(*world.mount_angles_rad())
        gyro_rng, camera_rng = rng.spawn(2)
        self.cameras = (
            SimCameraRig(world, config.camera_rate_hz, config.image, camera_rng)
            if config.cameras
            else None
        )
        self.board = MujocoBoard(
            world,
            Gyro(config.gyro, gyro_rng),
            counts_per_m=config.firmware.counts_per_m,
            cameras=self.cameras,
        )
        self._calibration = (
            self.cameras.calibration() if self.cameras else rig_calibration(world.model)
        )
        self._period_s = config.firmware.control_period_s
        whole_ratio(self._period_s, world.timestep_s, "the control period over the physics step")
        self._ticks_per_odometry = whole_ratio(
            config.firmware.control_rate_hz,
            config.odometry_rate_hz,
            "the control rate over the odometry rate",
        )
        self._tick = 0
        self._ticked = -1
        self._queue: collections.deque[Event] = collections.deque()
        self.odometry_sent = 0

    @property
    def limits(self) -> CommandLimits:
        """Command limits (full lock, mount range, 2 m/s)."""
        return self._limits

    @property
    def firmware(self) -> BaseController:
        """The base controller (for the referee and tests: watchdog trips, speed estimate)."""
        return self._firmware

    @property
    def frames_rendered(self) -> int:
        """Stereo pairs rendered so far."""
        return self.cameras.captured if self.cameras else 0

    def now_s(self) -> float:
        """Sim time."""
        return self.world.time_s

    def calibration(self) -> RigCalibration:
        """The rig's calibration, read off the MJCF cameras."""
        return self._calibration

    def _link_up(self) -> bool:
        cut = self.config.link_cut_at_s
        return cut is None or self.now_s() < cut

    def send_drive(self, cmd: DriveCommand) -> DriveCommand:
        """Hand a drive command to the firmware; it acts on it at its next tick."""
        applied = self._limits.clamp_drive(cmd)
        if self._link_up():
            self._firmware.on_drive(
                self.now_s(), applied.speed_mps, applied.steering_rad, PICKUP_CODES[applied.pickup]
            )
        return applied

    def send_mount(self, cmd: MountCommand) -> MountCommand:
        """Hand a mount setpoint to the firmware's servos."""
        applied = self._limits.clamp_mount(cmd)
        if self._link_up():
            self._firmware.on_mount(applied.pan_rad, applied.tilt_rad)
        return applied

    def next_event(self, timeout_s: float) -> Event | None:
        """Advance until the next event, or by ``timeout_s`` rounded up to a control period.

        Any positive timeout advances at least one period, so a caller waiting for a time a
        rounding error away always gets there; zero only polls.
        """
        ticks = math.ceil(timeout_s / self._period_s - 1e-9)
        deadline = self._tick + (max(1, ticks) if timeout_s > 0 else 0)
        while True:
            if not self._queue:
                self._run_tick()
            if self._queue:
                return self._queue.popleft()
            if self._tick >= deadline:
                return None
            self.board.advance(self._period_s)
            self._tick += 1
            if self.cameras is not None:
                self._queue.extend(self.cameras.poll())

    def close(self) -> None:
        """Stop the motors and free the renderer."""
        self.world.set_drive_duty(0.0)
        self.world.set_rollers(0, 0)
        if self.cameras is not None:
            self.cameras.close()
            self.cameras = self.board.cameras = None

    def _run_tick(self) -> None:
        """The firmware's work at the current tick, once: control, then odometry."""
        if self._ticked == self._tick:
            return
        self._ticked = self._tick
        self.board.capture_due_frame()
        if self.cameras is not None:
            self._queue.extend(self.cameras.poll())
        count = self.board.encoder_count()
        self.board.apply(self._firmware.tick(self.now_s(), count))
        if self._tick % self._ticks_per_odometry == 0:
            self._queue.append(
                Odometry(
                    t_s=self.now_s(),
                    encoder_count=count,
                    distance_m=count / self.config.firmware.counts_per_m,
                    speed_mps=self._firmware.speed_mps,
                    yaw_rate_radps=self.board.yaw_rate_radps(),
                )
            )
            self.odometry_sent += 1
