"""Odometry motion model: encoder distance and integrated gyro yaw, sampled with noise.

Between two camera frames the stack integrates the odometry events into a path length d (the
rear axle's, from the encoder) and a heading change dtheta (the gyro's yaw rate, integrated).
Over so short an interval the rear axle moves on an arc: its chord is d sinc(dtheta / 2) long
and points dtheta / 2 off the starting heading. Each particle moves by its own noisy copy:
d, dtheta and a sideways slip drawn with spreads that grow with the distance and the turn
(Thrun, Burgard and Fox, Probabilistic Robotics, ch. 5).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ballbot.localization.court_model import wrap_angle


@dataclass(frozen=True, slots=True, kw_only=True)
class MotionNoise:
    """Standard deviations of the odometry's errors over one interval.

    Attributes:
        distance_per_m: of the distance, per metre driven (tyre wear, slip, the 204 counts/m).
        heading_per_rad: of the heading change, per radian turned (gyro scale error).
        heading_per_m: of the heading, per metre driven (gyro bias and noise, wheel scrub).
        lateral_per_m: sideways slip, per metre driven.
        distance_floor_m: at least this much (vibration, a stationary jolt).
        heading_floor_rad: and this much heading.
    """

    distance_per_m: float = 0.05
    heading_per_rad: float = 0.05
    heading_per_m: float = 0.02
    lateral_per_m: float = 0.02
    distance_floor_m: float = 0.002
    heading_floor_rad: float = 0.002


def arc_step(pose: np.ndarray, distance_m, turn_rad, lateral_m=0.0) -> np.ndarray:
    """Poses (..., 3) moved along an arc of length ``distance_m`` turning by ``turn_rad``.

    Arguments broadcast against ``pose[..., 0]``; ``lateral_m`` is a sideways offset (left
    positive) added at the middle of the arc.
    """
    pose = np.asarray(pose, dtype=float)
    half = 0.5 * np.asarray(turn_rad, dtype=float)
    chord = np.asarray(distance_m, dtype=float) * np.sinc(half / np.pi)
    mid = pose[..., 2] + half
    cos, sin = np.cos(mid), np.sin(mid)
    out = np.empty(np.broadcast_shapes(pose.shape, np.shape(mid) + (3,)))
    out[..., 0] = pose[..., 0] + chord * cos - lateral_m * sin
    out[..., 1] = pose[..., 1] + chord * sin + lateral_m * cos
    out[..., 2] = wrap_angle(pose[..., 2] + turn_rad)
    return out


def sample_motion(
    particles: np.ndarray,
    distance_m: float,
    turn_rad: float,
    noise: MotionNoise,
    rng: np.random.Generator,
) -> np.ndarray:
    """Particles (N, 3) moved by the odometry (d, dtheta), each with its own error draw."""
    n = len(particles)
    d, turn = abs(distance_m), abs(turn_rad)
    sigma_d = noise.distance_floor_m + noise.distance_per_m * d
    sigma_turn = noise.heading_floor_rad + noise.heading_per_rad * turn + noise.heading_per_m * d
    sigma_lateral = noise.lateral_per_m * d
    distances = distance_m + sigma_d * rng.standard_normal(n)
    turns = turn_rad + sigma_turn * rng.standard_normal(n)
    lateral = sigma_lateral * rng.standard_normal(n)
    return arc_step(particles, distances, turns, lateral)


class OdometryIntegrator:
    """Accumulates odometry events into (distance, turn) since the last ``take``.

    The encoder's cumulative distance is differenced; the gyro's yaw rate is integrated by the
    trapezoid rule over the events' own timestamps.
    """

    def __init__(self) -> None:
        self._last: tuple[float, float, float] | None = None  # t_s, distance_m, yaw rate
        self._distance_m = 0.0
        self._turn_rad = 0.0

    def add(self, t_s: float, distance_m: float, yaw_rate_radps: float) -> None:
        """One odometry reading."""
        if self._last is not None:
            last_t, last_d, last_rate = self._last
            dt = max(0.0, t_s - last_t)
            self._distance_m += distance_m - last_d
            self._turn_rad += 0.5 * (yaw_rate_radps + last_rate) * dt
        self._last = (t_s, distance_m, yaw_rate_radps)

    def peek(self) -> tuple[float, float]:
        """(distance_m, turn_rad) since the last take, leaving it there."""
        return (self._distance_m, self._turn_rad)

    def take(self) -> tuple[float, float]:
        """(distance_m, turn_rad) since the last take, and start again."""
        out = (self._distance_m, self._turn_rad)
        self._distance_m = self._turn_rad = 0.0
        return out
