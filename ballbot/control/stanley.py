"""Stanley steering (Hoffmann, Tomlin, Montemerlo, Thrun 2007; the paper's eq. 3).

Going forwards the error is measured at the centre of the front axle against the front axle's
trace of the path (``Reference.front``): the steering is the heading error to the trace's
direction of travel (which already holds the curvature's feedforward, theta + atan(L k)) plus
the correction of the cross-track error x, delta = psi + atan(k x / (u_soft + u)), k = 2 as in
the paper; the softening speed keeps the correction from saturating the steering at low speed.
An optional yaw-rate damping term, k_r (r_path - r), adds what the gyro says the path's curve
does not.

In reverse the rear axle leads: the same law, mirrored about it. Seen from the direction of
travel the car is a forward car whose leading axle (the rear one) cannot slip and whose steered
axle trails, with yaw rate -u tan(delta) / L: the steering is delta = atan(L k) - psi +
atan(k_rev x / (u_soft + u)), x and psi taken at the rear axle against the reversed heading.

The output is the ideal steering; the follower clamps it to full lock and to the servo's slew.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

import ballbot.transcendental as tm
from ballbot.control.reference import Reference, Segment, wrap
from ballbot.control.steering import Steer


@dataclass(frozen=True, slots=True, kw_only=True)
class StanleyParams:
    """Gains of the Stanley law.

    Attributes:
        gain: k, 1/s (the paper: 2).
        reverse_gain: k in reverse (the rear axle's loop is second order: gentler).
        softening_mps: added to the speed in the correction term.
        yaw_rate_gain: k_r (s), 0: no yaw-rate damping.
    """

    gain: float = 2.0
    reverse_gain: float = 1.0
    softening_mps: float = 0.1
    yaw_rate_gain: float = 0.0

    def __post_init__(self) -> None:
        for name in ("gain", "reverse_gain", "softening_mps"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"StanleyParams.{name} must be positive, got {value!r}")
        if not (math.isfinite(self.yaw_rate_gain) and self.yaw_rate_gain >= 0.0):
            raise ValueError(f"yaw_rate_gain must be non-negative, got {self.yaw_rate_gain!r}")


class Stanley:
    """The Stanley steering law over a ``Reference``."""

    name = "stanley"

    def __init__(self, params: StanleyParams | None = None) -> None:
        self.params = params or StanleyParams()

    def steer(
        self,
        ref: Reference,
        segment: Segment,
        around: int,
        pose: np.ndarray,
        speed_mps: float,
        yaw_rate_radps: float,
    ) -> Steer:
        """The steering for ``pose`` (rear axle) moving at ``speed_mps`` along ``segment``."""
        p = self.params
        x, y, theta = (float(v) for v in pose)
        u = abs(speed_mps)
        if segment.reverse:
            point = np.array([x, y])
            projection = ref.project(point, segment, around)
            psi = float(wrap(projection.heading_rad - (theta + math.pi)))
            correction = tm.arctan2(p.reverse_gain * projection.lateral_m, p.softening_mps + u)
            feedforward = tm.arctan(ref.wheelbase_m * ref.curvature_at(projection))
            steering = feedforward - psi + correction
        else:
            point = np.array([x, y]) + ref.wheelbase_m * np.array([tm.cos(theta), tm.sin(theta)])
            projection = ref.project(point, segment, around)
            psi = float(wrap(projection.heading_rad - theta))
            correction = tm.arctan2(p.gain * projection.lateral_m, p.softening_mps + u)
            steering = psi - correction
            if p.yaw_rate_gain > 0.0:
                path_rate = speed_mps * ref.curvature_at(projection)
                steering += p.yaw_rate_gain * (path_rate - yaw_rate_radps)
        return Steer(
            steering_rad=steering,
            projection=projection,
            cross_track_m=projection.lateral_m,
            target_xy=point,
            speed_cap_mps=math.inf,
        )
