"""Odometry motion model: encoder distance and integrated gyro yaw, sampled with noise.

Between two camera frames the stack integrates the odometry events into a path length d (the
rear axle's, from the encoder) and a heading change dtheta (the gyro's yaw rate, integrated).
Over so short an interval the rear axle moves on an arc: its chord is d sinc(dtheta / 2) long
and points dtheta / 2 off the starting heading. Each particle moves by its own noisy copy:
d, dtheta and a sideways slip drawn with spreads that grow with the distance and the turn
(Thrun, Burgard and Fox, Probabilistic Robotics, ch. 5).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

import ballbot.transcendental as tm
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
        distance_per_gap_s: of the distance, per second of odometry missing (frames lost on
            the link: the interval is bridged from the last reading's speed).
        heading_per_gap_s: of the heading, per second missing (the gyro's rate bridged).
    """

    distance_per_m: float = 0.05
    heading_per_rad: float = 0.05
    heading_per_m: float = 0.02
    lateral_per_m: float = 0.02
    distance_floor_m: float = 0.002
    heading_floor_rad: float = 0.002
    distance_per_gap_s: float = 0.1
    heading_per_gap_s: float = 0.2


def arc_step(pose: np.ndarray, distance_m, turn_rad, lateral_m=0.0) -> np.ndarray:
    """Poses (..., 3) moved along an arc of length ``distance_m`` turning by ``turn_rad``.

    Arguments broadcast against ``pose[..., 0]``; ``lateral_m`` is a sideways offset (left
    positive) added at the middle of the arc.
    """
    pose = np.asarray(pose, dtype=float)
    half = 0.5 * np.asarray(turn_rad, dtype=float)
    chord = np.asarray(distance_m, dtype=float) * np.sinc(half / np.pi)
    mid = pose[..., 2] + half
    cos, sin = tm.cos(mid), tm.sin(mid)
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
    gap_s: float = 0.0,
) -> np.ndarray:
    """Particles (N, 3) moved by the odometry (d, dtheta), each with its own error draw.

    ``gap_s``: seconds of the interval with no odometry (bridged), which widen the spreads.
    """
    n = len(particles)
    d, turn = abs(distance_m), abs(turn_rad)
    sigma_d = noise.distance_floor_m + noise.distance_per_m * d + noise.distance_per_gap_s * gap_s
    sigma_turn = (
        noise.heading_floor_rad
        + noise.heading_per_rad * turn
        + noise.heading_per_m * d
        + noise.heading_per_gap_s * gap_s
    )
    sigma_lateral = noise.lateral_per_m * d
    distances = distance_m + sigma_d * rng.standard_normal(n)
    turns = turn_rad + sigma_turn * rng.standard_normal(n)
    lateral = sigma_lateral * rng.standard_normal(n)
    return arc_step(particles, distances, turns, lateral)


class Travel(NamedTuple):
    """Odometry over an interval: path length, heading change, and how much of it was bridged."""

    distance_m: float
    turn_rad: float
    gap_s: float = 0.0


class OdometryIntegrator:
    """Accumulates odometry events into a ``Travel`` since the last ``take``.

    The encoder's cumulative distance is differenced; the gyro's yaw rate is integrated by the
    trapezoid rule over the events' own timestamps. Readings lost on the link leave a gap:
    the encoder's count is cumulative, so the distance comes right with the next reading, and
    the yaw is integrated across the gap from the readings either side; the time missing
    (beyond the usual period) is counted as ``gap_s``. ``bridge_to`` carries the last reading
    on to a later time (a camera frame between readings, or after a gap) at its speed and yaw
    rate; the next reading takes back what was bridged.

    An Ackermann car cannot turn on the spot: once the encoder's count has not changed for
    ``still_s`` (at the slowest speed the stack drives, 0.15 m/s, it ticks every 33 ms), the
    car is standing and what the gyro reads is its bias. Standing, the yaw is not integrated
    and the bias is learnt (an exponential average over ``bias_time_s``); moving, the learnt
    bias is taken off every reading. A parked robot's heading no longer drifts by the gyro's
    bias (0.2 deg/s after its startup calibration: 12 deg a minute).
    """

    def __init__(self, *, still_s: float = 0.25, bias_time_s: float = 2.0) -> None:
        self.still_s, self.bias_time_s = still_s, bias_time_s
        self.bias_radps = 0.0
        self._count_changed_s: float | None = None
        self._last: tuple[float, float, float, float] | None = None  # t, d, rate, speed
        self._distance_m = 0.0
        self._turn_rad = 0.0
        self._gap_s = 0.0
        self._period_s = math.inf  # the shortest interval seen: the firmware's rate
        self._bridged = (0.0, 0.0, 0.0)  # (until t_s, distance_m, turn_rad) past the last

    def add(
        self, t_s: float, distance_m: float, yaw_rate_radps: float, speed_mps: float = 0.0
    ) -> None:
        """One odometry reading (its speed is what bridges the time after it)."""
        yaw_rate_radps = self._unbiased(t_s, distance_m, yaw_rate_radps)
        if self._last is not None:
            last_t, last_d, last_rate, _ = self._last
            dt = max(0.0, t_s - last_t)
            if dt > 0.0:
                self._period_s = min(self._period_s, dt)
            if dt > 1.5 * self._period_s:
                self._gap_s += dt - self._period_s
            _, bridged_d, bridged_turn = self._bridged
            self._distance_m += distance_m - last_d - bridged_d
            self._turn_rad += 0.5 * (yaw_rate_radps + last_rate) * dt - bridged_turn
        self._last = (t_s, distance_m, yaw_rate_radps, speed_mps)
        self._bridged = (t_s, 0.0, 0.0)

    def _unbiased(self, t_s: float, distance_m: float, yaw_rate_radps: float) -> float:
        """The reading less the learnt bias; 0 while standing (the bias learnt from it)."""
        if self._last is None or distance_m != self._last[1] or self._count_changed_s is None:
            self._count_changed_s = t_s
        if t_s - self._count_changed_s < self.still_s:
            return yaw_rate_radps - self.bias_radps
        dt = t_s - self._last[0] if self._last is not None else 0.0
        share = min(1.0, max(dt, 0.0) / self.bias_time_s)
        self.bias_radps += share * (yaw_rate_radps - self.bias_radps)
        return 0.0

    def bridge_to(self, t_s: float) -> None:
        """Carry the last reading on to ``t_s`` at its speed and yaw rate (if later)."""
        if self._last is None:
            return
        _, _, rate, speed = self._last
        until, distance, turn = self._bridged
        dt = t_s - until
        if dt <= 0.0:
            return
        self._distance_m += speed * dt
        self._turn_rad += rate * dt
        self._bridged = (t_s, distance + speed * dt, turn + rate * dt)

    def peek(self) -> Travel:
        """The travel since the last take, leaving it there."""
        return Travel(self._distance_m, self._turn_rad, self._gap_s)

    def take(self) -> Travel:
        """The travel since the last take, and start again."""
        out = self.peek()
        self._distance_m = self._turn_rad = self._gap_s = 0.0
        return out
