"""SimRobot: the HAL backend that is the MuJoCo car, its firmware and its sensors.

It runs the same base-controller firmware as the real Arduino (firmware_emulator/
base_controller.py) at its control rate, reads the encoder and gyro through their sensor
models, renders the stereo pair at the camera rate, and delivers odometry and frames as
time-ordered events. The clock is the physics time: ``next_event`` advances it.
"""

from __future__ import annotations

import collections
import math
from dataclasses import dataclass, field

import numpy as np

from ballbot.geometry import ballbot_robot
from ballbot.hal.calibration import RigCalibration
from ballbot.hal.messages import DriveCommand, Event, MountCommand, Odometry, Pickup, StereoFrame
from ballbot.hal.robot import CommandLimits, command_limits
from firmware_emulator.base_controller import BaseController, BaseControllerConfig, Rollers
from sim.calibration import rig_calibration
from sim.rendering import StereoRenderer
from sim.sensors import Gyro, GyroModel, encoder_count
from sim.world import World

ROLLERS_FOR_PICKUP = {
    Pickup.OFF: Rollers.OFF,
    Pickup.INTAKE: Rollers.INTAKE,
    Pickup.EJECT: Rollers.EJECT,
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
    """

    odometry_rate_hz: float = 50.0
    camera_rate_hz: float = 15.0
    cameras: bool = True
    firmware: BaseControllerConfig = field(default_factory=BaseControllerConfig)
    gyro: GyroModel = field(default_factory=GyroModel)


def _whole_ratio(numerator: float, denominator: float, what: str) -> int:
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
        self._gyro = Gyro(config.gyro, rng)
        self._counts_per_m = config.firmware.counts_per_m
        self._steps_per_tick = _whole_ratio(
            config.firmware.control_period_s,
            world.timestep_s,
            "the control period over the physics step",
        )
        self._ticks_per_odometry = _whole_ratio(
            config.firmware.control_rate_hz,
            config.odometry_rate_hz,
            "the control rate over the odometry rate",
        )
        self._calibration = rig_calibration(world.model)
        self._renderer = StereoRenderer(world.model) if config.cameras else None
        self._queue: collections.deque[Event] = collections.deque()
        self._step = 0
        self._ticks = 0
        self._next_tick_step = 0
        self._next_frame_step = 0 if config.cameras else math.inf
        self.frames_rendered = 0
        self.odometry_sent = 0

    @property
    def limits(self) -> CommandLimits:
        """Command limits (full lock, mount range, 2 m/s)."""
        return self._limits

    @property
    def firmware(self) -> BaseController:
        """The base controller (for telemetry and tests: watchdog state, speed estimate)."""
        return self._firmware

    def now_s(self) -> float:
        """Sim time."""
        return self.world.time_s

    def calibration(self) -> RigCalibration:
        """The rig's calibration, read off the MJCF cameras."""
        return self._calibration

    def send_drive(self, cmd: DriveCommand) -> DriveCommand:
        """Hand a drive command to the firmware; it acts on it at its next tick."""
        applied = self._limits.clamp_drive(cmd)
        self._firmware.on_drive(
            self.now_s(),
            applied.speed_mps,
            applied.steering_rad,
            ROLLERS_FOR_PICKUP[applied.pickup],
        )
        return applied

    def send_mount(self, cmd: MountCommand) -> MountCommand:
        """Hand a mount setpoint to the firmware's servos."""
        applied = self._limits.clamp_mount(cmd)
        self._firmware.on_mount(applied.pan_rad, applied.tilt_rad)
        return applied

    def next_event(self, timeout_s: float) -> Event | None:
        """Advance physics until the next event, or by ``timeout_s`` (rounded up to a step)."""
        dt = self.world.timestep_s
        steps = math.ceil(timeout_s / dt - 1e-9)
        # Any positive timeout advances at least one step, so a caller waiting for a time
        # a rounding error away always gets there; zero only polls.
        deadline_step = self._step + (max(1, steps) if timeout_s > 0 else 0)
        while True:
            self._run_due()
            if self._queue:
                return self._queue.popleft()
            target = min(self._next_tick_step, self._next_frame_step, deadline_step)
            if target <= self._step:
                return None
            self.world.step(int(target - self._step))
            self._step = int(target)

    def close(self) -> None:
        """Stop the motors and free the renderer."""
        self.world.set_drive_duty(0.0)
        self.world.set_rollers(0, 0)
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def _run_due(self) -> None:
        if self._step >= self._next_tick_step:
            self._tick()
        if self._step >= self._next_frame_step:
            self._render()

    def _tick(self) -> None:
        world = self.world
        world.update_players()
        count = encoder_count(world.rolled_distance_m(), self._counts_per_m)
        out = self._firmware.tick(world.time_s, count)
        world.set_drive_duty(out.duty)
        world.set_steering(out.steering_rad)
        world.set_rollers(out.top_roller, out.bottom_roller)
        world.set_mount(out.pan_rad, out.tilt_rad)
        if self._ticks % self._ticks_per_odometry == 0:
            period_s = 1.0 / self.config.odometry_rate_hz
            self._queue.append(
                Odometry(
                    t_s=world.time_s,
                    encoder_count=count,
                    distance_m=count / self._counts_per_m,
                    speed_mps=self._firmware.speed_mps,
                    yaw_rate_radps=self._gyro.read(world.gyro_yaw_rate_radps(), period_s),
                )
            )
            self.odometry_sent += 1
        self._ticks += 1
        self._next_tick_step += self._steps_per_tick

    def _render(self) -> None:
        assert self._renderer is not None
        left, right = self._renderer.render_pair(self.world.data)
        pan, tilt = self.world.mount_angles_rad()
        self._queue.append(
            StereoFrame(t_s=self.world.time_s, left=left, right=right, pan_rad=pan, tilt_rad=tilt)
        )
        self.frames_rendered += 1
        self._next_frame_step = math.ceil(
            self.frames_rendered / self.config.camera_rate_hz / self.world.timestep_s - 1e-9
        )
