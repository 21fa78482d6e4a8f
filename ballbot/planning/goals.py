"""Where a plan should end: a pose to reach, or a ball to drive over from any heading."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ballbot.geometry import Robot, ballbot_robot
from ballbot.planning.primitives import Lattice


@dataclass(frozen=True, slots=True, kw_only=True)
class Goal:
    """A goal region: lattice states near ``poses`` (any of them).

    Attributes:
        poses: (G, 3) x_m, y_m, theta_rad; one for a delivery or a parking pose, one per heading
            for a ball to approach (``approach_ball``).
        tolerance_m: a lattice state this near a pose ...
        tolerance_rad: ... and this near its heading is in the goal.
    """

    poses: np.ndarray
    tolerance_m: float = 0.1
    tolerance_rad: float = math.radians(10.0)

    def to_json(self) -> dict[str, Any]:
        """The poses and the position tolerance, for a report."""
        return {"poses": self.poses.tolist(), "tolerance_m": self.tolerance_m}


def pose_goal(x_m: float, y_m: float, theta_rad: float, tolerance_m: float = 0.1) -> Goal:
    """Reach a pose (delivery, parking)."""
    return Goal(poses=np.array([[x_m, y_m, theta_rad]]), tolerance_m=tolerance_m)


def approach_ball(
    ball_xy_m: tuple[float, float], robot: Robot | None = None, lattice: Lattice | None = None
) -> Goal:
    """Stop with the ball between the rollers, from any of the lattice's headings."""
    robot = robot or ballbot_robot()
    lattice = lattice or Lattice()
    ahead = robot.footprint_m[1] - robot.roller_opening_m / 4  # the ball just inside the funnel
    headings = np.array(lattice.headings_rad)
    poses = np.column_stack(
        [
            ball_xy_m[0] - ahead * np.cos(headings),
            ball_xy_m[1] - ahead * np.sin(headings),
            headings,
        ]
    )
    return Goal(poses=poses, tolerance_m=0.1)
