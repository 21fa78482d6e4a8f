"""The MuJoCo car as the firmware's board: sim time is the firmware's clock.

Used by SimRobot (the firmware's base controller called directly) and by firmware in the loop
(the whole firmware behind a pty). The encoder and the gyro read through their sensor models;
the camera rig, when there is one, is rendered at its exact frame times as the board advances.
"""

from __future__ import annotations

import math

from firmware_emulator.base_controller import ActuatorOutputs
from sim.camera_rig import SimCameraRig
from sim.sensors import Gyro, encoder_count
from sim.world import World


class MujocoBoard:
    """The Board interface (firmware_emulator/board.py) over the World."""

    def __init__(
        self,
        world: World,
        gyro: Gyro,
        *,
        counts_per_m: float,
        cameras: SimCameraRig | None = None,
        battery_mv: int = 7200,
    ) -> None:
        self.world = world
        self._gyro = gyro
        self._counts_per_m = counts_per_m
        self.cameras = cameras
        self.battery = battery_mv
        self._last_gyro_s: float | None = None
        self._step = round(world.time_s / world.timestep_s)

    def now_s(self) -> float:
        """Sim time."""
        return self.world.time_s

    def encoder_count(self) -> int:
        """Quadrature count of the rolled distance."""
        return encoder_count(self.world.rolled_distance_m(), self._counts_per_m)

    def yaw_rate_radps(self) -> float:
        """The gyro's reading (its bias walks by the time since the last reading)."""
        now = self.world.time_s
        dt = 0.0 if self._last_gyro_s is None else now - self._last_gyro_s
        self._last_gyro_s = now
        return self._gyro.read(self.world.gyro_yaw_rate_radps(), dt)

    def battery_mv(self) -> int:
        """The pack's voltage (steady unless a scenario or test changes it)."""
        return self.battery

    def mount_angles_rad(self) -> tuple[float, float]:
        """Measured pan and tilt."""
        return self.world.mount_angles_rad()

    def apply(self, outputs: ActuatorOutputs) -> None:
        """Set the actuators."""
        self.world.set_drive_duty(outputs.duty)
        self.world.set_steering(outputs.steering_rad)
        self.world.set_rollers(outputs.top_roller, outputs.bottom_roller)
        self.world.set_mount(outputs.pan_rad, outputs.tilt_rad)

    def advance(self, dt_s: float) -> None:
        """Step physics by ``dt_s``, exposing camera frames at their own steps on the way."""
        self.world.update_players()
        end = self._step + max(1, round(dt_s / self.world.timestep_s))
        while self._step < end:
            due = self.cameras.next_due_step() if self.cameras else math.inf
            if due <= self._step:
                self.cameras.capture()
                continue
            target = int(min(end, due))
            self.world.step(target - self._step)
            self._step = target

    def capture_due_frame(self) -> None:
        """Expose the frame due at the current step, if any (the one at t = 0, say)."""
        if self.cameras is not None and self.cameras.next_due_step() <= self._step:
            self.cameras.capture()
