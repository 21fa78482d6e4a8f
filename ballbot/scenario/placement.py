"""Where things can be put on a court: what no real court could hold is refused at load.

A ball, the robot or a kidnap's drop cannot overlap the net or a post; a ball cannot start
inside the robot or inside another ball; a player does not stand on the robot at its start and
walks around the net, not through it. The
checks are plain geometry in the court frame (metres): the robot is its planner footprint (an
oriented rectangle, ``Robot.footprint_m``), a ball a disc of its radius, the net a slab
``net_thickness_m`` thick from post to post, each post a disc. Each check returns what is
wrong, in words, or None; the loader names the key.
"""

from __future__ import annotations

import math

import numpy as np

import ballbot.products as pr
import ballbot.transcendental as tm
from ballbot.geometry import Court, Robot, ballbot_robot, itf_doubles_court, regulation_ball

# What scenario files are checked against (loader, the task readers).
COURT, ROBOT = itf_doubles_court(), ballbot_robot()
BALL_RADIUS_M = regulation_ball().diameter_m / 2.0

# The fastest serve on record is 263 km/h (73 m/s); nothing on a court moves faster.
MAX_BALL_SPEED_MPS = 75.0
# How far a standing player reaches from where they stand, on the ground: the shoes' corners
# (models/player: 28 x 11 cm, 12 cm either side of the centre) are 0.25 m out.
PLAYER_REACH_M = 0.26


def footprint_corners(robot: Robot, pose: tuple[float, float, float]) -> np.ndarray:
    """(4, 2) corners of the robot's footprint at ``pose`` (x, y, heading), court frame."""
    rear, front, half = robot.footprint_m
    local = np.array([[rear, -half], [front, -half], [front, half], [rear, half]])
    c, s = tm.cos(pose[2]), tm.sin(pose[2])
    return pr.matmul(local, np.array([[c, s], [-s, c]])) + np.asarray(pose[:2])


def _net_box(court: Court) -> np.ndarray:
    """(4, 2) corners of the net's slab, post centre to post centre."""
    half_t, half_y = court.net_thickness_m / 2.0, court.post_y_m
    return np.array([[-half_t, -half_y], [half_t, -half_y], [half_t, half_y], [-half_t, half_y]])


def _posts(court: Court) -> np.ndarray:
    return np.array([[0.0, -court.post_y_m], [0.0, court.post_y_m]])


def _polygons_overlap(a: np.ndarray, b: np.ndarray) -> bool:
    """Whether two convex polygons (N, 2) overlap (separating axis test)."""
    for poly in (a, b):
        edges = np.roll(poly, -1, axis=0) - poly
        normals = np.stack([-edges[:, 1], edges[:, 0]], axis=1)
        pa, pb = pr.matmul(a, normals.T), pr.matmul(b, normals.T)
        if np.any((pa.max(axis=0) < pb.min(axis=0)) | (pb.max(axis=0) < pa.min(axis=0))):
            return False
    return True


def _disc_in_polygon(centre: np.ndarray, radius: float, poly: np.ndarray) -> bool:
    """Whether a disc overlaps a convex polygon (counter-clockwise corners)."""
    edges = np.roll(poly, -1, axis=0) - poly
    to_centre = centre - poly
    cross = edges[:, 0] * to_centre[:, 1] - edges[:, 1] * to_centre[:, 0]
    if np.all(cross >= 0.0):
        return True
    t = np.clip(np.sum(to_centre * edges, axis=1) / np.sum(edges * edges, axis=1), 0.0, 1.0)
    nearest = poly + t[:, None] * edges
    return bool(np.min(pr.norm_rows(nearest - centre)) < radius)


def outside_area_problem(court: Court, xy: tuple[float, ...]) -> str | None:
    """What is wrong with a point outside the fenced area, or None."""
    half_x, half_y = court.area_half_extent_m
    if abs(xy[0]) > half_x or abs(xy[1]) > half_y:
        return (
            f"({xy[0]:g}, {xy[1]:g}) is outside the fenced area "
            f"|x| <= {half_x:g}, |y| <= {half_y:g} m"
        )
    return None


def robot_pose_problem(court: Court, robot: Robot, pose: tuple) -> str | None:
    """What is wrong with the robot put down at ``pose``, or None.

    Outside the fence (any of it), a heading beyond a turn either way, on the net or a post.
    """
    problem = outside_area_problem(court, pose[:2])
    if problem is not None:
        return problem
    if abs(pose[2]) > 2.0 * math.pi + 1e-9:
        return f"heading {math.degrees(pose[2]):g} deg: give one in [-360, 360]"
    half_x, half_y = court.area_half_extent_m
    corners = footprint_corners(robot, pose)
    if np.any(np.abs(corners[:, 0]) > half_x) or np.any(np.abs(corners[:, 1]) > half_y):
        return f"({pose[0]:g}, {pose[1]:g}): the robot's footprint there reaches past the fence"
    problem = robot_placement_problem(court, robot, pose)
    return None if problem is None else f"({pose[0]:g}, {pose[1]:g}): {problem}"


def ball_position_problem(court: Court, radius_m: float, xy: tuple[float, float]) -> str | None:
    """What is wrong with a ball resting at ``xy`` (outside the fence, in the net), or None."""
    problem = outside_area_problem(court, xy)
    if problem is not None:
        return problem
    problem = ball_placement_problem(court, radius_m, xy)
    return None if problem is None else f"({xy[0]:g}, {xy[1]:g}): {problem}"


def robot_placement_problem(court: Court, robot: Robot, pose: tuple) -> str | None:
    """What is wrong with the robot standing at ``pose``, or None."""
    corners = footprint_corners(robot, pose)
    for post in _posts(court):
        if _disc_in_polygon(post, court.post_diameter_m / 2.0, corners):
            return f"the robot's footprint there overlaps the net post at y = {post[1]:+.2f} m"
    if _polygons_overlap(corners, _net_box(court)):
        return "the robot's footprint there overlaps the net"
    return None


def ball_placement_problem(court: Court, radius_m: float, xy: tuple[float, float]) -> str | None:
    """What is wrong with a ball resting at ``xy``, or None."""
    centre = np.asarray(xy, dtype=float)
    posts = _posts(court)
    if np.min(pr.norm_rows(posts - centre)) < radius_m + court.post_diameter_m / 2.0:
        return "the ball would be inside a net post"
    if _disc_in_polygon(centre, radius_m, _net_box(court)):
        return "the ball would be inside the net"
    return None


def ball_on_robot(robot: Robot, pose: tuple, radius_m: float, xy: tuple[float, float]) -> bool:
    """Whether a ball at ``xy`` overlaps the robot's footprint at ``pose``."""
    return _disc_in_polygon(np.asarray(xy, dtype=float), radius_m, footprint_corners(robot, pose))


def player_on_robot(robot: Robot, pose: tuple, xy: tuple[float, float]) -> bool:
    """Whether a player standing at ``xy`` overlaps the robot's footprint at ``pose``."""
    return _disc_in_polygon(
        np.asarray(xy, dtype=float), PLAYER_REACH_M, footprint_corners(robot, pose)
    )


def path_crosses_net(court: Court, a: tuple[float, float], b: tuple[float, float]) -> bool:
    """Whether walking straight from ``a`` to ``b`` goes through the net or a post."""
    (ax, ay), (bx, by) = a, b
    margin = court.post_diameter_m / 2.0
    if ax * bx < 0.0:  # from one side to the other: where it crosses x = 0
        y = ay + (by - ay) * (-ax) / (bx - ax)
        return abs(y) <= court.post_y_m + margin
    reach = court.post_y_m + margin
    if ax == 0.0 and bx == 0.0:  # along the net's line: through the net if it meets it
        return min(ay, by) <= reach and max(ay, by) >= -reach
    if ax == 0.0 or bx == 0.0:  # a waypoint on the net's line
        return abs(ay if ax == 0.0 else by) <= reach
    return False
