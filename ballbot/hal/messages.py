"""Messages that cross the HAL: commands to the robot, events from it.

Every message is a frozen value with SI units in its field names. Producers are the stack
(commands) and the HAL backends (events); each message checks what a bad producer could get
wrong, so a NaN speed or a mis-shaped image fails where it is made, not three stages later.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np


class Pickup(enum.Enum):
    """State of the roller pickup (paper §II-A2).

    OFF: both rollers stopped. INTAKE: both rollers pull a ball in. EJECT: the top roller
    reverses for one pulse, launching the ball held in the rollers forward; the firmware runs
    the pulse once per EJECT command, so holding EJECT ejects one ball, not the whole tube.
    """

    OFF = "off"
    INTAKE = "intake"
    EJECT = "eject"


def _require_finite(owner: object, **values: float) -> None:
    for name, value in values.items():
        if not math.isfinite(value):
            raise ValueError(f"{type(owner).__name__}.{name} must be finite, got {value!r}")


@dataclass(frozen=True, slots=True, kw_only=True)
class DriveCommand:
    """Base command from the stack, sent every control period (the firmware stops after 250 ms).

    Attributes:
        speed_mps: signed speed of the rear-axle centre, forward positive.
        steering_rad: bicycle-model steering angle, positive turns left.
        pickup: roller state.
    """

    speed_mps: float
    steering_rad: float
    pickup: Pickup = Pickup.OFF

    def __post_init__(self) -> None:
        _require_finite(self, speed_mps=self.speed_mps, steering_rad=self.steering_rad)
        if not isinstance(self.pickup, Pickup):
            raise TypeError(f"DriveCommand.pickup must be a Pickup, got {self.pickup!r}")


@dataclass(frozen=True, slots=True, kw_only=True)
class MountCommand:
    """Camera mount setpoint from the stack, sent when the gaze should change.

    Attributes:
        pan_rad: rotation about the robot's z axis, positive looks left.
        tilt_rad: rotation about the pan frame's y axis, positive looks down.
    """

    pan_rad: float
    tilt_rad: float

    def __post_init__(self) -> None:
        _require_finite(self, pan_rad=self.pan_rad, tilt_rad=self.tilt_rad)


@dataclass(frozen=True, slots=True, kw_only=True)
class Odometry:
    """Base-controller reading, produced at the firmware's fixed rate (50 Hz by default).

    Attributes:
        t_s: HAL-clock time the reading was taken.
        encoder_count: cumulative signed encoder count since start (204 counts/m).
        distance_m: cumulative signed distance, encoder_count / counts_per_m.
        speed_mps: the firmware's speed estimate from the encoder.
        yaw_rate_radps: gyro yaw rate, counter-clockwise positive, with its noise and bias.
    """

    t_s: float
    encoder_count: int
    distance_m: float
    speed_mps: float
    yaw_rate_radps: float

    def __post_init__(self) -> None:
        _require_finite(
            self,
            t_s=self.t_s,
            distance_m=self.distance_m,
            speed_mps=self.speed_mps,
            yaw_rate_radps=self.yaw_rate_radps,
        )


@dataclass(frozen=True, slots=True, kw_only=True)
class StereoFrame:
    """A synchronized left/right image pair, produced at the camera rate (15 Hz by default).

    Attributes:
        t_s: HAL-clock time of exposure.
        left: BGR uint8 image, shape (H, W, 3).
        right: BGR uint8 image, shape (H, W, 3), same shape as ``left``.
        pan_rad: mount pan angle at exposure, as measured by the mount.
        tilt_rad: mount tilt angle at exposure.
    """

    t_s: float
    left: np.ndarray
    right: np.ndarray
    pan_rad: float
    tilt_rad: float

    def __post_init__(self) -> None:
        _require_finite(self, t_s=self.t_s, pan_rad=self.pan_rad, tilt_rad=self.tilt_rad)
        for side in ("left", "right"):
            image = getattr(self, side)
            if image.dtype != np.uint8 or image.ndim != 3 or image.shape[2] != 3:
                raise ValueError(
                    f"StereoFrame.{side} must be a BGR uint8 (H, W, 3) image, got "
                    f"{image.dtype} {image.shape}"
                )
        if self.left.shape != self.right.shape:
            raise ValueError(
                f"StereoFrame images differ in shape: {self.left.shape} vs {self.right.shape}"
            )


@dataclass(frozen=True, slots=True, kw_only=True)
class MocapPose:
    """A pose from an external motion-capture system (the paper's Vicon, §V-C), at its rate.

    Only the twin makes these (``[sim] mocap``): a real robot has no such system on a tennis
    court. A driver uses them only when told to; the localization ignores them.

    Attributes:
        t_s: HAL-clock time of the measurement.
        pose: (x_m, y_m, theta_rad) of the rear-axle centre, with the system's noise.
    """

    t_s: float
    pose: tuple[float, float, float]

    def __post_init__(self) -> None:
        _require_finite(self, t_s=self.t_s, x=self.pose[0], y=self.pose[1], theta=self.pose[2])


Event = Odometry | StereoFrame | MocapPose
"""What a Robot delivers, in time order."""


class Estimator(enum.StrEnum):
    """Which of the stack's pose estimators a ``PoseEstimate`` comes from (a driver's keys)."""

    MCL = "mcl"  # the court-line particle filter (paper §IV)
    ODOMETRY = "odometry"  # dead reckoning alone, for comparison (Fig. 6)


@dataclass(frozen=True, slots=True, kw_only=True)
class PoseEstimate:
    """What one of the stack's pose estimators believes, as it reports it outward.

    Not a HAL event: the stack hands these to whoever runs it (the sim's referee, telemetry),
    never the other way round.

    Attributes:
        t_s: when (HAL clock).
        pose: (x_m, y_m, theta_rad) of the rear-axle centre, or None when it has no estimate.
        localized: whether the estimator trusts it.
        n_modes: how many distinct hypotheses it holds (the court's symmetry made visible).
        quality: how well what it senses has agreed with its pose lately (0-1; None: no such
            signal, or no evidence yet). ``localized`` already takes it into account.
    """

    t_s: float
    pose: tuple[float, float, float] | None
    localized: bool
    n_modes: int = 1
    quality: float | None = None
