"""Where a goto's plan ends and how its reference meets the goal: a pose, or a ball's run-in.

Pure geometry for the ``goto`` driver. A pose goal is planned to the lattice states within
``GOAL_REGION_M`` and ``GOAL_REGION_RAD`` of it (every point of the 0.175 m lattice is within
0.124 m of one, every heading within 22.5 deg of one of the 8), and the plan's end is then bent
onto the goal itself (``reference_path``). A ball is planned to the start of a straight run-in
(``RUN_IN_M``) from any lattice heading, so the rollers meet it head on whatever the search's
last move was; the car stops with the ball ``Robot.intake_x_m`` ahead of its rear axle, past
the rollers' pinch, so the intake has it even if the car stops short.
"""

from __future__ import annotations

import math

import numpy as np

import ballbot.transcendental as tm
from ballbot.control.reference import Reference, reference_path
from ballbot.geometry import Robot, regulation_ball
from ballbot.planning.costmap import Circle
from ballbot.planning.goals import Goal, pose_goal
from ballbot.planning.results import Path

RUN_IN_M = 0.35  # a ball's final straight approach
GOAL_REGION_M, GOAL_REGION_RAD = 0.13, math.radians(23.0)
# 0.1 m: one of the 8 run-in starts is that near a lattice point all but always (each misses
# with about 1 chance in 6); the wider region let plans end up to 13 cm off, and the bend that
# made up for it left 2 of 50 approaches 5-8 deg off at the ball
RUN_IN_REGION_M = 0.1
BALL_RADIUS_M = regulation_ball().diameter_m / 2.0


def planning_goal(
    goal: tuple[float, float, float] | None,
    ball: np.ndarray | None,
    headings_rad: tuple[float, ...],
    robot: Robot,
) -> Goal:
    """A pose goal's region; a ball: the starts of the run-in, from each lattice heading."""
    if goal is not None:
        return pose_goal(*goal, GOAL_REGION_M, GOAL_REGION_RAD)
    assert ball is not None
    headings = np.array(headings_rad)
    back = robot.intake_x_m + RUN_IN_M
    bx, by = ball
    poses = np.column_stack([bx - back * tm.cos(headings), by - back * tm.sin(headings), headings])
    return Goal(poses=poses, tolerance_m=RUN_IN_REGION_M)


def approach_reference(
    goal: tuple[float, float, float] | None,
    ball: np.ndarray | None,
    path: Path,
    pose: np.ndarray,
    robot: Robot,
) -> Reference:
    """The plan made exact at both ends: from ``pose``, to the goal or into the ball."""
    if goal is not None:
        return reference_path(path, robot.wheelbase_m, goal_pose=np.array(goal), start_pose=pose)
    assert ball is not None
    heading = float(path.poses[-1, 2])
    ahead = robot.intake_x_m
    bx, by = ball
    end = np.array([bx - ahead * tm.cos(heading), by - ahead * tm.sin(heading), heading])
    return reference_path(
        path, robot.wheelbase_m, goal_pose=end, start_pose=pose, run_in_m=RUN_IN_M
    )


def contact_s_m(ref: Reference, robot: Robot) -> float:
    """Where along a ball's reference the pickup's mouth meets the ball."""
    front = robot.footprint_m[1]
    return ref.length_m - (front - robot.intake_x_m + BALL_RADIUS_M)


def settle(
    goal: np.ndarray, pose: np.ndarray, tolerance_m: float, tolerance_rad: float
) -> tuple[str, str]:
    """Stopped in the goal region, where no plan gets nearer: ("arrive" | "creep" | "fail", why).

    A creep: the goal lies on the car's line (within half the tolerance) and its heading is
    within the tolerance, so driving straight, forwards or backwards, reaches it.
    """
    distance = float(tm.hypot(*(pose[:2] - goal[:2])))
    heading = abs(math.remainder(float(pose[2] - goal[2]), 2.0 * math.pi))
    if distance <= tolerance_m and heading <= tolerance_rad:
        return "arrive", "arrived"
    d = goal[:2] - pose[:2]
    aside = abs(-tm.sin(pose[2]) * d[0] + tm.cos(pose[2]) * d[1])
    why = (
        f"stopped {distance:.3f} m and {math.degrees(heading):.1f} deg from the goal, inside "
        "the planner's goal region: no plan gets nearer"
    )
    if aside <= 0.5 * tolerance_m and heading <= tolerance_rad:
        return "creep", why
    return "fail", why


def ball_obstacle(ball: np.ndarray | None) -> Circle | None:
    """The ball as an obstacle for a plan's search (None: no ball)."""
    return None if ball is None else Circle((float(ball[0]), float(ball[1])), BALL_RADIUS_M)


def ball_taken(pose: np.ndarray, ball: np.ndarray | None, robot: Robot) -> bool:
    """Whether the ball is in the rollers' reach: the intake has it, or is taking it.

    In reach is ahead of the rear axle, nearer than where the top roller first touches a ball
    (``Robot.roller_reach_m``), and within the rollers' opening. A goto that leaves its path
    or is blocked (by the net it drove up to) there has its ball.
    """
    if ball is None:
        return False
    c, s = tm.cos(pose[2]), tm.sin(pose[2])
    dx, dy = ball[0] - pose[0], ball[1] - pose[1]
    along, across = c * dx + s * dy, -s * dx + c * dy
    inside = robot.roller_opening_m / 2.0 - BALL_RADIUS_M
    return 0.0 <= along <= robot.roller_reach_m and abs(across) <= inside
