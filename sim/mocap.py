"""Motion capture for the twin: the paper's Vicon (§V-C), as pose events beside the robot's own.

The paper measured its controller with the pose from a Vicon system, so that the error it
reported was the controller's and not the localization's. ``MocapRobot`` wraps any backend's
``Robot`` and adds a ``MocapPose`` of the car's true rear-axle pose, with the system's noise, at
its rate, in time order with the robot's events. A driver uses them only when its ``[driver]``
table says so (``pose = "mocap"``); the localization ignores them. Ground truth enters the
stack only this way, and only when a scenario asks (``[sim] mocap``), as it would on a court
with a Vicon.
"""

from __future__ import annotations

import collections
import math
from dataclasses import dataclass

import numpy as np

from ballbot.hal.calibration import RigCalibration
from ballbot.hal.messages import DriveCommand, Event, MocapPose, MountCommand
from ballbot.hal.robot import CommandLimits, Robot
from sim.world import World


@dataclass(frozen=True, slots=True, kw_only=True)
class MocapModel:
    """The motion-capture system.

    Attributes:
        rate_hz: poses per second.
        noise_m: standard deviation of each position coordinate (a Vicon: about a millimetre).
        noise_rad: standard deviation of the heading.
    """

    rate_hz: float = 50.0
    noise_m: float = 0.001
    noise_rad: float = math.radians(0.1)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.rate_hz) and self.rate_hz > 0.0):
            raise ValueError(f"mocap rate_hz must be positive, got {self.rate_hz!r}")
        if not (self.noise_m >= 0.0 and self.noise_rad >= 0.0):
            raise ValueError("mocap noise must be non-negative")


class MocapRobot:
    """A ``Robot`` with motion-capture poses of the world's car added to its events."""

    def __init__(
        self, robot: Robot, world: World, model: MocapModel, rng: np.random.Generator
    ) -> None:
        self._robot, self._world, self._model, self._rng = robot, world, model, rng
        self._next_s = 0.0
        self._queue: collections.deque[Event] = collections.deque()
        self.poses_sent = 0

    @property
    def limits(self) -> CommandLimits:
        """The robot's."""
        return self._robot.limits

    def now_s(self) -> float:
        """The robot's clock."""
        return self._robot.now_s()

    def calibration(self) -> RigCalibration:
        """The robot's."""
        return self._robot.calibration()

    def send_drive(self, cmd: DriveCommand) -> DriveCommand:
        """To the robot."""
        return self._robot.send_drive(cmd)

    def send_mount(self, cmd: MountCommand) -> MountCommand:
        """To the robot."""
        return self._robot.send_mount(cmd)

    def next_event(self, timeout_s: float) -> Event | None:
        """The robot's next event; a motion-capture pose first whenever one is due.

        The pose is of the car now, when the robot's event is handed over: a driver that steers
        at the event has the pose of that instant.
        """
        if self._queue:
            return self._queue.popleft()
        event = self._robot.next_event(timeout_s)
        now_s = self.now_s()
        if now_s < self._next_s - 1e-9:
            return event
        self.poses_sent += 1
        rate = self._model.rate_hz
        self._next_s = (math.floor(now_s * rate + 1e-6) + 1) / rate
        if event is not None:
            self._queue.append(event)
        return self._measure()

    def close(self) -> None:
        """Close the robot."""
        self._robot.close()

    def _measure(self) -> MocapPose:
        x, y, theta = self._world.car_pose()
        m, noise = self._model, self._rng.normal(size=3)
        heading = theta + m.noise_rad * noise[2]
        return MocapPose(
            t_s=self.now_s(),
            pose=(
                float(x + m.noise_m * noise[0]),
                float(y + m.noise_m * noise[1]),
                float(math.atan2(math.sin(heading), math.cos(heading))),
            ),
        )
