"""The board the firmware runs on: its pins, as an interface with two implementations.

The MuJoCo car (sim/mujoco_board.py: sim time is the firmware's clock) and the kinematic model
here (tests without MuJoCo). ``advance`` lets time pass on the board: in the sim that is the
physics; on a real Arduino it would simply be the world going on while ``loop()`` runs.
"""

from __future__ import annotations

import math
from typing import Protocol

from firmware_emulator.base_controller import ActuatorOutputs


class Board(Protocol):
    """What the firmware reads and drives."""

    def now_s(self) -> float:
        """The board's clock (micros() / 1e6 on the Arduino, sim time in the twin)."""
        ...

    def encoder_count(self) -> int:
        """The quadrature counter since power-on, signed and unbounded.

        The firmware keeps its low 16 bits and counts from its own boot.
        """
        ...

    def yaw_rate_radps(self) -> float:
        """The IMU's yaw-rate reading, counter-clockwise positive."""
        ...

    def battery_mv(self) -> int:
        """Battery voltage on the ADC."""
        ...

    def mount_angles_rad(self) -> tuple[float, float]:
        """Where the pan/tilt servos are (the firmware holds them there after a boot)."""
        ...

    def apply(self, outputs: ActuatorOutputs) -> None:
        """Drive the motor controller, steering servo, roller relays and mount servos."""
        ...

    def advance(self, dt_s: float) -> None:
        """Let ``dt_s`` of time pass on the board."""
        ...


class KinematicBoard:
    """A planar car behind the firmware: duty drives a first-order motor, bicycle kinematics.

    Speed follows duty x no-load top speed with the car's 0.74 s time constant (the RS-540's
    back-EMF against 4 kg; models/car/README.md), the steering servo reaches its setpoint within
    a tick, and the rear-axle centre follows the bicycle model. Sensors are ideal. Integrated
    at 1 ms substeps.
    """

    TOP_SPEED_MPS = 6.45
    TIME_CONSTANT_S = 0.74
    WHEELBASE_M = 0.257
    COUNTS_PER_M = 204.0
    SUBSTEP_S = 0.001

    def __init__(
        self,
        pose: tuple[float, float, float] = (0.0, 0.0, 0.0),
        mount_rad: tuple[float, float] = (0.0, 0.21),
        battery_mv: int = 7200,
    ) -> None:
        self.pose = list(pose)
        self.speed_mps = 0.0
        self.steering_rad = 0.0
        self.mount = mount_rad
        self.duty = 0.0  # the motor driver's duty, as last applied
        self._t_s = 0.0
        self._distance_m = 0.0
        self._yaw_rate = 0.0
        self.battery = battery_mv

    def now_s(self) -> float:
        """Board time."""
        return self._t_s

    def encoder_count(self) -> int:
        """Counts since power-on."""
        return math.floor(self._distance_m * self.COUNTS_PER_M)

    def yaw_rate_radps(self) -> float:
        """Ideal yaw rate."""
        return self._yaw_rate

    def battery_mv(self) -> int:
        """A steady pack unless a test changes it."""
        return self.battery

    def mount_angles_rad(self) -> tuple[float, float]:
        """The servos reach their setpoints at once."""
        return self.mount

    def apply(self, outputs: ActuatorOutputs) -> None:
        """Take the firmware's outputs."""
        self.duty = outputs.duty
        self.steering_rad = outputs.steering_rad
        self.mount = (outputs.pan_rad, outputs.tilt_rad)

    def advance(self, dt_s: float) -> None:
        """Integrate the motor and the bicycle model over ``dt_s``."""
        steps = max(1, round(dt_s / self.SUBSTEP_S))
        h = dt_s / steps
        for _ in range(steps):
            target = self.duty * self.TOP_SPEED_MPS
            self.speed_mps += (target - self.speed_mps) * h / self.TIME_CONSTANT_S
            self._yaw_rate = self.speed_mps * math.tan(self.steering_rad) / self.WHEELBASE_M
            x, y, theta = self.pose
            self.pose = [
                x + self.speed_mps * h * math.cos(theta),
                y + self.speed_mps * h * math.sin(theta),
                theta + self._yaw_rate * h,
            ]
            self._distance_m += self.speed_mps * h
        self._t_s += dt_s
