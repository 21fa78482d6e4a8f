"""The ball boy's court geometry: where viewpoints stand, the keep-out, exits, what is fetched.

Pure functions of the court (``ballbot.geometry.Court``), the car's footprint and poses; one
place for where the ball boy may stand, look and drive while a match is on.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

import ballbot.products as pr
import ballbot.transcendental as tm
from ballbot.geometry import Court, Robot
from ballbot.planning.costmap import Circle, Polygon

# Viewpoints stand this far outside the doubles sideline, this far either side of the net
# (clear of the posts), and off each corner this far outside both lines: far enough out that
# the run-off between them and the fence is in view too (docs/ball_boy.md, "Search"). None
# stands behind a baseline: a look round from there is a look at the fence, no line in view,
# and the particle filter has drifted from there to the look-alike place 5.5 m nearer the net
# (the service line for the baseline); a corner shows two lines meeting.
SIDE_OFF_M = 1.8
SIDE_X_M = 6.4
CORNER_OFF_M = 1.5
# Across the net: this far from it along the sideline, this far outside it, facing the court:
# clear of a bench behind the post (where players' benches stand: one 1.8 m long, at any angle,
# 1.2 m behind the post and 2.5 m along, was backed into leaving a viewpoint 3.5 m along).
ACROSS_X_M, ACROSS_OFF_M = 4.6, 0.8
EXIT_MARGIN_M = 0.35  # an exit leaves the footprint this far outside the lines
FENCE_MARGIN_M = 0.3  # a dead ball nearer the fence than this is not fetched ...
NET_MARGIN_M = 0.12  # ... nor one this near the net's plane (the car's nose meets the net)
PLAY_MARGIN_M = (1.5, 4.0)  # players play this far past the sidelines and the baselines
# Balls within this of where an eject puts them are the delivered ones: they roll up to half a
# metre, and one seen from the parking spot 12-13 m away is ranged to +-0.3 m (twice that at
# 2 sigma; at 1.0 m the car once went back for a ball it had just delivered) ...
DELIVERED_M = 1.5
EJECTED_AHEAD_M = 1.0  # ... this far ahead of the delivery pose's rear axle (measured: 0.8 m)
# The ejected balls' zone, as an obstacle: a disc round the point EJECTED_AHEAD_M ahead, its near
# edge 0.6 m ahead, clear of the car's nose (0.38 m) and the cost map's inflation. Its radius:
# the balls land 0.8-1.0 m ahead and up to 0.25 m aside, plus a ball's radius and the
# follower's few centimetres off its path (a disc of 0.3 m round 0.9 m ahead once let the leg
# away sweep a ball 0.25 m aside into the tray and carry it to the parking spot:
# ball_boy_three; one of 0.4 m round 0.9 m covered the nose: the leg away never started).
EJECTED_RADIUS_M = 0.4


def keep_out(court: Court) -> Polygon:
    """The court's doubles rectangle, lines included: no footprint inside it while play is on."""
    hx, hy = court.half_length_m, court.doubles_width_m / 2.0
    return Polygon(((-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy)))


def footprint_corners(robot: Robot, pose: np.ndarray) -> np.ndarray:
    """(4, 2) the footprint's corners at ``pose`` (court frame)."""
    rear, front, half = robot.footprint_m
    local = np.array([[rear, -half], [front, -half], [front, half], [rear, half]])
    c, s = tm.cos(pose[2]), tm.sin(pose[2])
    return pose[:2] + pr.matmul(local, np.array([[c, s], [-s, c]]))


def footprint_on_court(court: Court, robot: Robot, pose: np.ndarray, margin_m: float = 0.0) -> bool:
    """Whether any of the footprint is inside the court's lines (its outer edges included).

    The footprint is a convex rectangle and the court an axis-aligned one: they overlap unless
    one of the four axes separates them (the court's two, the footprint's two). ``margin_m``
    grows the court on every side.
    """
    hx, hy = court.half_length_m + margin_m, court.doubles_width_m / 2.0 + margin_m
    corners = footprint_corners(robot, pose)
    if corners[:, 0].min() > hx or corners[:, 0].max() < -hx:
        return False
    if corners[:, 1].min() > hy or corners[:, 1].max() < -hy:
        return False
    court_corners = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
    c, s = tm.cos(pose[2]), tm.sin(pose[2])
    for axis in (np.array([c, s]), np.array([-s, c])):
        a, b = pr.matmul(corners, axis), pr.matmul(court_corners, axis)
        if a.min() > b.max() or a.max() < b.min():
            return False
    return True


def nearest_exit(court: Court, robot: Robot, pose: np.ndarray) -> tuple[float, float, float]:
    """The nearest pose with the footprint off the court, across the nearest side.

    Straight across the nearest sideline or baseline, the footprint ``EXIT_MARGIN_M`` past it,
    at the car's own heading (it backs out or drives out, whichever way it faces; the planner
    turns it where it must), inside the fence and clear of the net posts.
    """
    hx, hy = court.half_length_m, court.doubles_width_m / 2.0
    rear, front, half = robot.footprint_m
    reach = math.hypot(max(front, -rear), half) + EXIT_MARGIN_M
    x, y, heading = float(pose[0]), float(pose[1]), float(pose[2])
    ax, ay = court.area_half_extent_m
    candidates = [(hx + reach, y), (-hx - reach, y), (x, hy + reach), (x, -hy - reach)]
    if abs(x) < 0.8:  # beside the net: out past a sideline, clear of the post
        candidates[2:] = [(math.copysign(1.0, x or 1.0), cy) for _, cy in candidates[2:]]
    inside = [
        (min(max(cx, -ax + 0.6), ax - 0.6), min(max(cy, -ay + 0.6), ay - 0.6))
        for cx, cy in candidates
    ]
    best = min(inside, key=lambda p: math.hypot(p[0] - x, p[1] - y))
    return (best[0], best[1], heading)


class View(NamedTuple):
    """A viewpoint: the rear axle's pose there, and the mount's pans to look from it (deg)."""

    pose: tuple[float, float, float]
    pans_deg: tuple[float, ...]


FACING_PANS_DEG = (-90.0, -30.0, 30.0, 90.0)  # facing the court: from one side round to the other

ACROSS_PANS_DEG = (0.0, 45.0, 80.0, -40.0)  # across the net: the other half on the left first


def fetchable(court: Court, deliver: tuple[float, float, float], xy_m: np.ndarray) -> np.ndarray:
    """(N,) whether each court point is a ball to fetch.

    Inside the fence by ``FENCE_MARGIN_M``, off the net's plane by ``NET_MARGIN_M`` (between the
    posts), and not among the delivered balls (within ``DELIVERED_M`` of where an eject at the
    delivery pose puts them).
    """
    xy = np.asarray(xy_m, dtype=float).reshape(-1, 2)
    ax, ay = court.area_half_extent_m
    inside = (np.abs(xy[:, 0]) < ax - FENCE_MARGIN_M) & (np.abs(xy[:, 1]) < ay - FENCE_MARGIN_M)
    at_net = (np.abs(xy[:, 0]) < NET_MARGIN_M) & (np.abs(xy[:, 1]) <= court.post_y_m + 0.1)
    return inside & ~at_net & ~delivered(deliver, xy)


def delivered(deliver: tuple[float, float, float], xy_m: np.ndarray) -> np.ndarray:
    """(N,) whether each court point is among the delivered balls.

    Within ``DELIVERED_M`` of where an eject at the delivery pose puts them.
    """
    xy = np.asarray(xy_m, dtype=float).reshape(-1, 2)
    heading = np.array([tm.cos(deliver[2]), tm.sin(deliver[2])])
    front = np.array(deliver[:2]) + EJECTED_AHEAD_M * heading
    return tm.hypot(*(xy - front).T) < DELIVERED_M


def delivered_zone(deliver: tuple[float, float, float]) -> Circle:
    """Where an eject at the delivery pose puts the balls (an obstacle to drive off round)."""
    heading = np.array([tm.cos(deliver[2]), tm.sin(deliver[2])])
    centre = np.array(deliver[:2]) + EJECTED_AHEAD_M * heading
    return Circle((float(centre[0]), float(centre[1])), EJECTED_RADIUS_M)


def mark(xy_m: np.ndarray, radius_m: float = 0.25) -> np.ndarray:
    """(5, 2) a small closed square round a point (telemetry's mark for a known ball)."""
    r = radius_m
    square = np.array([[-r, -r], [r, -r], [r, r], [-r, r], [-r, -r]])
    return np.asarray(xy_m, dtype=float)[:2] + square


def near(pose: np.ndarray, goal: tuple[float, float, float], gap_m: float, turn_rad: float) -> bool:
    """Whether ``pose`` is within ``gap_m`` and ``turn_rad`` of ``goal``."""
    turn = abs(math.remainder(float(pose[2] - goal[2]), math.tau))
    return math.hypot(float(pose[0] - goal[0]), float(pose[1] - goal[1])) <= gap_m and (
        turn <= turn_rad
    )


def in_play(court: Court, xy_m: np.ndarray) -> bool:
    """Whether a court point is where players play a point: the court and ``PLAY_MARGIN_M``.

    A player chasing a wide ball runs a metre or two past a sideline, and plays from well behind
    a baseline; what stands farther out (a bench by the net post, a tree past the fence) is no
    sign of play.
    """
    side, back = PLAY_MARGIN_M
    hx, hy = court.half_length_m, court.doubles_width_m / 2.0
    return abs(float(xy_m[0])) <= hx + back and abs(float(xy_m[1])) <= hy + side
