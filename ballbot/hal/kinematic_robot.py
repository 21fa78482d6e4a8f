"""KinematicRobot: a Robot backend with planar bicycle kinematics and no MuJoCo.

For fast tests of the stack and of anything built on the HAL: the rear-axle centre follows the
bicycle model exactly (x' = v cos(theta), y' = v sin(theta), theta' = v tan(delta) / L), speed
follows the command through a first-order lag, the steering and mount servos slew, a watchdog
stops the car 250 ms after the last drive command, odometry carries the quantized encoder count
and the gyro's yaw rate (with optional white noise), and frames come from the flat-court camera.
Time is virtual: ``next_event`` advances it in control ticks.
"""

from __future__ import annotations

import collections
import math
from dataclasses import dataclass, field

import numpy as np

import ballbot.transcendental as tm
from ballbot.geometry import Robot as RobotGeometry
from ballbot.geometry import ballbot_robot, itf_doubles_court
from ballbot.hal.calibration import RigCalibration, ideal_rig_calibration
from ballbot.hal.flat_court_camera import FlatCourtCamera
from ballbot.hal.messages import DriveCommand, Event, MountCommand, Odometry, StereoFrame
from ballbot.hal.rig_frames import Side, T_court_from_camera
from ballbot.hal.robot import CommandLimits, command_limits


@dataclass(frozen=True, slots=True, kw_only=True)
class KinematicRobotConfig:
    """Parameters of the kinematic robot.

    Attributes:
        start_pose: (x_m, y_m, theta_rad) of the rear-axle centre at t = 0.
        start_mount_rad: (pan_rad, tilt_rad) at t = 0.
        tick_s: integration and control period.
        odometry_rate_hz: odometry rate; a divisor of the tick rate.
        camera_rate_hz: stereo frame rate.
        cameras: produce frames at all.
        speed_time_constant_s: first-order lag of the speed behind its command.
        steering_rate_radps: steering servo slew.
        mount_rate_radps: pan/tilt servo slew.
        watchdog_timeout_s: stop this long after the last drive command.
        gyro_noise_std_radps: white noise on the yaw rate.
        robot: the robot's geometry.
    """

    start_pose: tuple[float, float, float] = (0.0, 0.0, 0.0)
    start_mount_rad: tuple[float, float] = (0.0, math.radians(12.0))
    tick_s: float = 0.01
    odometry_rate_hz: float = 50.0
    camera_rate_hz: float = 15.0
    cameras: bool = True
    speed_time_constant_s: float = 0.25
    steering_rate_radps: float = 6.5
    mount_rate_radps: float = 5.0
    watchdog_timeout_s: float = 0.25
    gyro_noise_std_radps: float = 0.0
    robot: RobotGeometry = field(default_factory=ballbot_robot)


def _slew(current: float, target: float, max_step: float) -> float:
    return current + max(-max_step, min(max_step, target - current))


class KinematicRobot:
    """The Robot Protocol over planar kinematics."""

    def __init__(
        self, config: KinematicRobotConfig | None = None, rng: np.random.Generator | None = None
    ) -> None:
        self.config = config = config or KinematicRobotConfig()
        self._rng = rng if rng is not None else np.random.default_rng(0)
        self._limits = command_limits(config.robot)
        self._calibration = ideal_rig_calibration(config.robot)
        self._camera = FlatCourtCamera(itf_doubles_court()) if config.cameras else None
        ratio = 1.0 / (config.tick_s * config.odometry_rate_hz)
        if abs(ratio - round(ratio)) > 1e-6 or round(ratio) < 1:
            raise ValueError(f"odometry period must be a whole number of ticks, got {ratio}")
        self._ticks_per_odometry = round(ratio)
        self._pose = np.array(config.start_pose, dtype=float)
        self._speed_mps = 0.0
        self._steering_rad = 0.0
        self._mount = list(config.start_mount_rad)
        self._distance_m = 0.0
        self._yaw_rate_radps = 0.0
        self._command = DriveCommand(speed_mps=0.0, steering_rad=0.0)
        self._mount_target = tuple(config.start_mount_rad)
        self._last_drive_s: float | None = None
        self._tick = 0
        self._emitted_tick = -1
        self._frames = 0
        self._next_frame_tick = 0 if config.cameras else math.inf
        self._queue: collections.deque[Event] = collections.deque()
        self._closed = False

    @property
    def limits(self) -> CommandLimits:
        """Command limits."""
        return self._limits

    def now_s(self) -> float:
        """Virtual time."""
        return self._tick * self.config.tick_s

    def pose(self) -> np.ndarray:
        """True (x_m, y_m, theta_rad): a fake backend may show its truth to tests."""
        return self._pose.copy()

    def calibration(self) -> RigCalibration:
        """The ideal rig (ballbot.geometry)."""
        return self._calibration

    def send_drive(self, cmd: DriveCommand) -> DriveCommand:
        """Take a drive command; it acts from the next tick."""
        self._command = self._limits.clamp_drive(cmd)
        self._last_drive_s = self.now_s()
        return self._command

    def send_mount(self, cmd: MountCommand) -> MountCommand:
        """Take a mount setpoint."""
        applied = self._limits.clamp_mount(cmd)
        self._mount_target = (applied.pan_rad, applied.tilt_rad)
        return applied

    def next_event(self, timeout_s: float) -> Event | None:
        """Advance virtual time to the next event, or by ``timeout_s`` (rounded up to a tick)."""
        ticks = math.ceil(timeout_s / self.config.tick_s - 1e-9)
        deadline = self._tick + (max(1, ticks) if timeout_s > 0 else 0)
        while True:
            self._emit_due()
            if self._queue:
                return self._queue.popleft()
            if self._tick >= deadline:
                return None
            self._advance()

    def close(self) -> None:
        """Stop: no more motion."""
        self._command = DriveCommand(speed_mps=0.0, steering_rad=0.0)
        self._closed = True

    def _emit_due(self) -> None:
        """Queue what this tick produces, once per tick."""
        if self._emitted_tick == self._tick:
            return
        self._emitted_tick = self._tick
        if self._tick % self._ticks_per_odometry == 0:
            counts = math.floor(self._distance_m * self.config.robot.encoder_counts_per_m)
            noise = (
                float(self._rng.normal(0.0, self.config.gyro_noise_std_radps))
                if self.config.gyro_noise_std_radps > 0
                else 0.0
            )
            self._queue.append(
                Odometry(
                    t_s=self.now_s(),
                    encoder_count=counts,
                    distance_m=counts / self.config.robot.encoder_counts_per_m,
                    speed_mps=self._speed_mps,
                    yaw_rate_radps=self._yaw_rate_radps + noise,
                )
            )
        if self._tick >= self._next_frame_tick:
            self._queue.append(self._frame())
            self._frames += 1
            self._next_frame_tick = math.ceil(
                self._frames / self.config.camera_rate_hz / self.config.tick_s - 1e-9
            )

    def _frame(self) -> StereoFrame:
        assert self._camera is not None
        pan, tilt = self._mount
        images = [
            self._camera.render(
                T_court_from_camera(self._pose, self._calibration, pan, tilt, side),
                self._calibration.left if side is Side.LEFT else self._calibration.right,
            )
            for side in (Side.LEFT, Side.RIGHT)
        ]
        return StereoFrame(
            t_s=self.now_s(), left=images[0], right=images[1], pan_rad=pan, tilt_rad=tilt
        )

    def _advance(self) -> None:
        cfg, dt = self.config, self.config.tick_s
        alive = (
            not self._closed
            and self._last_drive_s is not None
            and self.now_s() - self._last_drive_s < cfg.watchdog_timeout_s - 1e-9
        )
        target_speed = self._command.speed_mps if alive else 0.0
        target_steer = self._command.steering_rad if alive else self._steering_rad
        self._speed_mps += (target_speed - self._speed_mps) * (
            1.0 - tm.exp(-dt / cfg.speed_time_constant_s)
        )
        self._steering_rad = _slew(self._steering_rad, target_steer, cfg.steering_rate_radps * dt)
        for axis in (0, 1):
            self._mount[axis] = _slew(
                self._mount[axis], self._mount_target[axis], cfg.mount_rate_radps * dt
            )
        self._integrate(self._speed_mps, self._steering_rad, dt)
        self._tick += 1

    def _integrate(self, speed_mps: float, steering_rad: float, dt: float) -> None:
        """Exact bicycle-model arc for a tick of constant speed and steering."""
        x, y, theta = self._pose
        distance = speed_mps * dt
        yaw_rate = speed_mps * tm.tan(steering_rad) / self.config.robot.wheelbase_m
        dtheta = yaw_rate * dt
        if abs(dtheta) < 1e-9:
            x += distance * tm.cos(theta)
            y += distance * tm.sin(theta)
        else:
            radius = distance / dtheta
            x += radius * (tm.sin(theta + dtheta) - tm.sin(theta))
            y -= radius * (tm.cos(theta + dtheta) - tm.cos(theta))
        self._pose = np.array([x, y, tm.arctan2(tm.sin(theta + dtheta), tm.cos(theta + dtheta))])
        self._distance_m += distance
        self._yaw_rate_radps = yaw_rate
