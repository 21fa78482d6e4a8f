"""The car's footprint against the cost map: is a pose free, and how near is the nearest obstacle.

The follower's "blocked" check and the speed profile's clearance both ask this of the poses
ahead. The footprint is ``Robot.footprint_m``'s rectangle (the planner's), sampled along its
outline every 5 cm: an obstacle cell the outline touches is one the footprint overlaps, for
anything larger than the spacing (the map's cells are 2.5 cm, its obstacles inflated by 5 cm).
"""

from __future__ import annotations

import numpy as np

import ballbot.transcendental as tm
from ballbot.geometry import Robot
from ballbot.planning.costmap import CostMap


def footprint_points(poses: np.ndarray, robot: Robot, step_m: float = 0.05) -> np.ndarray:
    """(M, P, 2) points around the footprint's rectangle at each of ``poses`` (M, 3)."""
    rear, front, half = robot.footprint_m
    along = np.arange(rear, front + 1e-9, step_m)
    across = np.arange(-half, half + 1e-9, step_m)
    outline = np.concatenate(
        [
            np.column_stack([along, np.full_like(along, -half)]),
            np.column_stack([along, np.full_like(along, half)]),
            np.column_stack([np.full_like(across, rear), across]),
            np.column_stack([np.full_like(across, front), across]),
        ]
    )
    c, s = tm.cos(poses[:, 2])[:, None], tm.sin(poses[:, 2])[:, None]
    x = poses[:, 0:1] + c * outline[:, 0] - s * outline[:, 1]
    y = poses[:, 1:2] + s * outline[:, 0] + c * outline[:, 1]
    return np.stack([x, y], axis=-1)


def footprint_free(costmap: CostMap, poses: np.ndarray, robot: Robot) -> np.ndarray:
    """(M,) whether the footprint's outline at each pose lies in free cells."""
    points = footprint_points(np.asarray(poses, dtype=float), robot)
    occupied = costmap.occupied_at(points.reshape(-1, 2)).reshape(points.shape[:2])
    return ~occupied.any(axis=1)


def footprint_clearance_m(costmap: CostMap, poses: np.ndarray, robot: Robot) -> np.ndarray:
    """(M,) the least distance from the footprint's outline to an obstacle at each pose."""
    points = footprint_points(np.asarray(poses, dtype=float), robot)
    clearance = costmap.clearance_at(points.reshape(-1, 2)).reshape(points.shape[:2])
    return clearance.min(axis=1)
