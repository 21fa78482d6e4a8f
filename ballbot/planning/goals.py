"""Where a plan should end: a pose to reach, or a ball to drive over from any heading.

A goal is a region: the lattice states within ``tolerance_m`` of one of its poses and within
``tolerance_rad`` of that pose's heading. A pose between the lattice's points or headings is
reached at the nearest ones inside the tolerances (the result says how far off, ``Goal.error``);
a region that holds no lattice state at all is a typed failure that says which tolerance is
too tight (``goal_position_unreachable``, ``goal_heading_unreachable``), not an obstacle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

import ballbot.transcendental as tm
from ballbot.geometry import Robot, ballbot_robot
from ballbot.planning.primitives import Lattice, wrap


@dataclass(frozen=True, slots=True, kw_only=True)
class Goal:
    """A goal region: lattice states near ``poses`` (any of them).

    Attributes:
        poses: (G, 3) x_m, y_m, theta_rad, finite, G >= 1; one for a delivery or a parking
            pose, one per heading for a ball to approach (``approach_ball``).
        tolerance_m: a lattice state this near a pose (positive) ...
        tolerance_rad: ... and this near its heading (0 to pi) is in the goal.

    Raises:
        ValueError: poses not (G, 3) finite numbers, or a tolerance out of its range.
    """

    poses: np.ndarray
    tolerance_m: float = 0.1
    tolerance_rad: float = math.radians(10.0)

    def __post_init__(self) -> None:
        poses = np.asarray(self.poses, dtype=float)
        if poses.ndim != 2 or poses.shape[1] != 3 or not len(poses):
            raise ValueError(f"goal poses must be (G >= 1, 3), got shape {poses.shape}")
        if not np.isfinite(poses).all():
            raise ValueError("goal poses must be finite")
        if not (math.isfinite(self.tolerance_m) and self.tolerance_m > 0.0):
            raise ValueError(f"tolerance_m must be positive, got {self.tolerance_m}")
        if not 0.0 <= self.tolerance_rad <= math.pi:
            raise ValueError(f"tolerance_rad must be in [0, pi], got {self.tolerance_rad}")
        object.__setattr__(self, "poses", poses)

    def error(self, pose: np.ndarray) -> tuple[float, float]:
        """(distance_m, heading error, rad) from ``pose`` to the nearest of the goal's poses.

        Nearest: the least distance among the poses whose heading is within the tolerance of
        ``pose``'s (all of them, if none is). The heading error is signed: ``pose``'s heading
        less the goal pose's, wrapped.
        """
        pose = np.asarray(pose, dtype=float)
        turns = np.array([wrap(pose[2] - theta) for theta in self.poses[:, 2]])
        distances = tm.hypot(*(self.poses[:, :2] - pose[:2]).T)
        within = np.abs(turns) <= self.tolerance_rad + 1e-9
        best = int(np.argmin(np.where(within, distances, np.inf) if within.any() else distances))
        return float(distances[best]), float(turns[best])

    def to_json(self) -> dict[str, Any]:
        """The poses and the tolerances, for a report."""
        return {
            "poses": self.poses.tolist(),
            "tolerance_m": self.tolerance_m,
            "tolerance_deg": round(math.degrees(self.tolerance_rad), 6),
        }


# A pose goal's default tolerances (the paper's delivery: 0.1 m, and 10 degrees).
POSE_TOLERANCE_M, POSE_TOLERANCE_RAD = 0.1, math.radians(10.0)


def pose_goal(
    x_m: float,
    y_m: float,
    theta_rad: float,
    tolerance_m: float = POSE_TOLERANCE_M,
    tolerance_rad: float = POSE_TOLERANCE_RAD,
) -> Goal:
    """Reach a pose (delivery, parking), within the tolerances."""
    return Goal(
        poses=np.array([[x_m, y_m, theta_rad]]),
        tolerance_m=tolerance_m,
        tolerance_rad=tolerance_rad,
    )


def approach_ball(
    ball_xy_m: tuple[float, float], robot: Robot | None = None, lattice: Lattice | None = None
) -> Goal:
    """Stop with the ball between the rollers, from any of the lattice's headings."""
    robot = robot or ballbot_robot()
    lattice = lattice or Lattice()
    ahead = robot.footprint_m[1] - robot.roller_opening_m / 4  # the ball just inside the mouth
    headings = np.array(lattice.headings_rad)
    poses = np.column_stack(
        [
            ball_xy_m[0] - ahead * tm.cos(headings),
            ball_xy_m[1] - ahead * tm.sin(headings),
            headings,
        ]
    )
    return Goal(poses=poses, tolerance_m=0.1)
