"""Regulated pure pursuit (Macenski et al. 2023, Nav2's controller): the side-by-side baseline.

The rear axle aims at the path point a lookahead ahead of its own nearest point (the lookahead
grows with speed, ``lookahead_time_s`` x |v|, within bounds; past the segment's end the point
runs on along the end's heading, as Nav2 interpolates): the circle through the rear axle,
tangent to the heading, through that point has curvature 2 y / d^2 (y: the point's lateral
offset in the car's frame, d: its distance), and the steering is atan(L k), the same formula
reversing. Regulation: below ``regulated_radius_m`` the speed is scaled by radius / that
radius. Pure pursuit cuts corners by construction (it aims at a chord): that is what the
benchmark compares with Stanley.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

import ballbot.transcendental as tm
from ballbot.control.reference import Reference, Segment
from ballbot.control.steering import Steer


@dataclass(frozen=True, slots=True, kw_only=True)
class PurePursuitParams:
    """Tuning (Nav2's defaults, scaled to a 1:10 car).

    Attributes:
        lookahead_time_s: the lookahead is this much travel ...
        min_lookahead_m: ... but at least this ...
        max_lookahead_m: ... and at most this.
        regulated_radius_m: the speed is scaled down on curves tighter than this.
        cruise_mps: the speed the regulation scales.
    """

    lookahead_time_s: float = 0.6
    min_lookahead_m: float = 0.3
    max_lookahead_m: float = 0.9
    regulated_radius_m: float = 1.2
    cruise_mps: float = 1.0

    def __post_init__(self) -> None:
        for name in (
            "lookahead_time_s",
            "min_lookahead_m",
            "max_lookahead_m",
            "regulated_radius_m",
            "cruise_mps",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"PurePursuitParams.{name} must be positive, got {value!r}")
        if self.min_lookahead_m > self.max_lookahead_m:
            raise ValueError("min_lookahead_m must not exceed max_lookahead_m")


class PurePursuit:
    """Regulated pure pursuit over a ``Reference``."""

    name = "pure_pursuit"

    def __init__(self, params: PurePursuitParams | None = None) -> None:
        self.params = params or PurePursuitParams()

    def steer(
        self,
        ref: Reference,
        segment: Segment,
        around: int,
        pose: np.ndarray,
        speed_mps: float,
        yaw_rate_radps: float,
    ) -> Steer:
        """The steering towards the lookahead point (the yaw rate is not used)."""
        p = self.params
        x, y, theta = (float(v) for v in pose)
        projection = ref.project(np.array([x, y]), segment, around, rear=True)
        lookahead = min(
            max(p.lookahead_time_s * abs(speed_mps), p.min_lookahead_m), p.max_lookahead_m
        )
        target = self._point(ref, segment, projection.s_m + lookahead)
        dx, dy = target[0] - x, target[1] - y
        lateral = -tm.sin(theta) * dx + tm.cos(theta) * dy
        curvature = 2.0 * lateral / max(dx * dx + dy * dy, 1e-9)
        radius = 1.0 / max(abs(curvature), 1e-9)
        cap = p.cruise_mps * min(1.0, radius / p.regulated_radius_m)
        return Steer(
            steering_rad=tm.arctan(ref.wheelbase_m * curvature),
            projection=projection,
            cross_track_m=projection.lateral_m,
            target_xy=target,
            speed_cap_mps=cap,
        )

    @staticmethod
    def _point(ref: Reference, segment: Segment, s_m: float) -> np.ndarray:
        """The rear-axle path's point at arc length ``s_m`` of the segment.

        Past the segment's end the point runs on along the end's direction of travel.
        """
        s = ref.s_m[segment.start : segment.end + 1]
        xy = ref.poses[segment.start : segment.end + 1, :2]
        if s_m <= s[-1]:
            return np.array([np.interp(s_m, s, xy[:, 0]), np.interp(s_m, s, xy[:, 1])])
        heading = ref.poses[segment.end, 2] + (math.pi if segment.reverse else 0.0)
        beyond = s_m - s[-1]
        return xy[-1] + beyond * np.array([tm.cos(heading), tm.sin(heading)])
