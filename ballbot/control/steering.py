"""The steering law's interface: what the follower asks of Stanley and of pure pursuit alike."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from ballbot.control.reference import Projection, Reference, Segment


@dataclass(frozen=True, slots=True, kw_only=True)
class Steer:
    """What a steering law says for one control step.

    Attributes:
        steering_rad: the ideal steering (before full lock and the servo's slew).
        projection: where the law's tracked point lies against the segment.
        cross_track_m: the law's own error (signed, left of the direction of travel positive).
        target_xy: (2,) the point the law aims with: the front axle (Stanley forwards), the rear
            axle (in reverse), the lookahead point (pure pursuit); for telemetry.
        speed_cap_mps: what the law allows for itself (pure pursuit's curvature regulation;
            ``inf``: no cap).
    """

    steering_rad: float
    projection: Projection
    cross_track_m: float
    target_xy: np.ndarray
    speed_cap_mps: float


class SteeringLaw(Protocol):
    """A path-tracking steering law (pure: no state but its parameters)."""

    name: str

    def steer(
        self,
        ref: Reference,
        segment: Segment,
        around: int,
        pose: np.ndarray,
        speed_mps: float,
        yaw_rate_radps: float,
    ) -> Steer:
        """The steering for the rear-axle ``pose`` moving at ``speed_mps`` (signed).

        On ``segment``, the search for the nearest point starting at sample ``around``.
        """
        ...
