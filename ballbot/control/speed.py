"""Speed regulation along a path: the paper's 0.25 m lookahead, done as a speed profile.

The paper slowed the car only where the path changed direction. Here each sample's speed is the
least of what every limit allows there (``SpeedLimits``):

- the cruise speed;
- the curvature: a lateral acceleration of at most ``lateral_accel_mps2`` (v = sqrt(a / |k|));
- the clearance: within ``slow_clearance_m`` of an obstacle in the cost map the speed falls
  linearly to ``near_obstacle_mps``;
- a contact (the pickup meeting a ball): at most ``contact_mps`` from ``contact_window_m``
  before it;
- cusps and the goal: a full stop.

Then the car's acceleration and deceleration are imposed both ways along each segment (so the
firmware's PID, which ramps at 1.5 m/s^2, can follow): the largest profile under all the limits
with |d(v^2)/ds| <= 2a, computed in closed form as running minima (vectorized, no loop):
backwards, v_i^2 = min_j>=i (v_j^2 + 2 a_dec (s_j - s_i)); forwards from the start speed,
v_i^2 = min_j<=i (v_j^2 + 2 a_acc (s_i - s_j)).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, slots=True, kw_only=True)
class SpeedLimits:
    """What bounds the speed along a path (SI; the defaults suit the 4 kg car on hard court).

    Attributes:
        cruise_mps: the speed on a straight, clear path.
        reverse_mps: the most when reversing.
        lateral_accel_mps2: in curves (the twin's tyres hold about 6.5 m/s^2; a third of it).
        accel_mps2: speeding up.
        decel_mps2: slowing down.
        contact_mps: the speed at which the pickup meets a ball.
        contact_window_m: from this far before the contact.
        slow_clearance_m: nearer an obstacle than this (footprint to obstacle), slow down ...
        near_obstacle_mps: ... linearly to this at no clearance.
    """

    cruise_mps: float = 1.0
    reverse_mps: float = 0.5
    lateral_accel_mps2: float = 1.5
    accel_mps2: float = 0.8
    decel_mps2: float = 0.8
    contact_mps: float = 0.4
    contact_window_m: float = 0.3
    slow_clearance_m: float = 0.4
    near_obstacle_mps: float = 0.3

    def __post_init__(self) -> None:
        for name in (
            "cruise_mps",
            "reverse_mps",
            "lateral_accel_mps2",
            "accel_mps2",
            "decel_mps2",
            "contact_mps",
            "near_obstacle_mps",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"SpeedLimits.{name} must be positive, got {value!r}")
        for name in ("contact_window_m", "slow_clearance_m"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"SpeedLimits.{name} must be non-negative, got {value!r}")


def speed_caps(
    s_m: np.ndarray,
    curvature: np.ndarray,
    reverse: bool,
    limits: SpeedLimits,
    *,
    clearance_m: np.ndarray | None = None,
    contact_s_m: float | None = None,
) -> np.ndarray:
    """Each sample's speed limit before acceleration is considered (m/s, non-negative)."""
    cap = np.full(len(s_m), limits.reverse_mps if reverse else limits.cruise_mps)
    bend = np.abs(curvature)
    with np.errstate(divide="ignore"):
        cap = np.minimum(cap, np.sqrt(limits.lateral_accel_mps2 / np.maximum(bend, 1e-9)))
    if clearance_m is not None and limits.slow_clearance_m > 0.0:
        share = np.clip(np.asarray(clearance_m) / limits.slow_clearance_m, 0.0, 1.0)
        near = limits.near_obstacle_mps + share * (cap - limits.near_obstacle_mps)
        cap = np.minimum(cap, np.maximum(near, 0.0))
    if contact_s_m is not None:
        before = s_m >= contact_s_m - limits.contact_window_m
        cap = np.where(before, np.minimum(cap, limits.contact_mps), cap)
    return cap


def accel_limited(
    s_m: np.ndarray,
    cap_mps: np.ndarray,
    limits: SpeedLimits,
    *,
    start_mps: float,
    end_mps: float = 0.0,
) -> np.ndarray:
    """The largest profile under ``cap_mps`` within the acceleration and braking limits.

    It starts at ``start_mps`` (or less, if the cap is lower) and ends at ``end_mps``.
    """
    v2 = np.square(np.asarray(cap_mps, dtype=float))
    v2[-1] = min(v2[-1], end_mps**2)
    v2[0] = min(v2[0], start_mps**2)
    a_dec, a_acc = 2.0 * limits.decel_mps2, 2.0 * limits.accel_mps2
    backward = np.minimum.accumulate((v2 + a_dec * s_m)[::-1])[::-1] - a_dec * s_m
    forward = np.minimum.accumulate(backward - a_acc * s_m) + a_acc * s_m
    return np.sqrt(np.maximum(forward, 0.0))


def speed_profile(
    s_m: np.ndarray,
    curvature: np.ndarray,
    reverse: bool,
    limits: SpeedLimits,
    *,
    start_mps: float,
    clearance_m: np.ndarray | None = None,
    contact_s_m: float | None = None,
) -> np.ndarray:
    """The speed at each sample of one segment, stopping at its end.

    Non-negative (m/s): the segment's direction gives the sign.
    """
    s = np.asarray(s_m, dtype=float) - float(s_m[0])
    cap = speed_caps(
        s,
        np.asarray(curvature, dtype=float),
        reverse,
        limits,
        clearance_m=clearance_m,
        contact_s_m=None if contact_s_m is None else contact_s_m - float(s_m[0]),
    )
    return accel_limited(s, cap, limits, start_mps=start_mps)
