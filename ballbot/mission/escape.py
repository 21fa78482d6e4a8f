"""Out of an obstacle's margin: the straight way to where the planner can start from.

The lattice planner plans only from a start whose footprint is clear (``START_OCCUPIED``). A
car standing in an obstacle's margin has no plan: with its nose at the net after taking a ball
against it (sweep run 9), every leg failed there for 33 s, two balls aboard, never delivered.
It drives straight out first, the shorter way (backwards on a tie: where it came from), to
``past_m`` beyond the first pose the planner can start from. The stretch up to that pose is
where the car already overlaps the margin and is allowed; the rest is checked as any path is.

Only out of the margin of what the map holds for good (the net, its posts, the fence:
``static_margin_only``), where a fetch drives the car on purpose and the way it came is clear.
A start that overlaps what the cameras saw, or the court's keep-out, is not driven out of: in
``ball_boy_far`` the car stood between the players' bench, half seen, and the keep-out; driven
out, its next plan ran round the bench's unseen end and hit it. That start fails as before.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import ballbot.transcendental as tm
from ballbot.control.clearance import footprint_free, footprint_points
from ballbot.control.reference import Reference, straight_reference
from ballbot.geometry import Robot
from ballbot.planning.lattice_graph import LatticeGraph

STEP_M = 0.02  # the way out is checked every this far
MAX_ESCAPES = 3  # drives out of a margin a goto may make


@dataclass(frozen=True, slots=True)
class Escape:
    """A straight way out.

    Attributes:
        ref: the line to drive, from the car's pose.
        free_from_m: how far along it the footprint (and the lattice state there) is clear;
            before that it overlaps the margin it is leaving.
    """

    ref: Reference
    free_from_m: float

    def clear(self, free: np.ndarray, poses: np.ndarray) -> np.ndarray:
        """``free`` (the map's answer at ``poses``), with the stretch being left counted clear."""
        start = self.ref.poses[0]
        along = tm.hypot(poses[:, 0] - start[0], poses[:, 1] - start[1])
        return free | (along < self.free_from_m + 0.5 * STEP_M)


def static_margin_only(graph: LatticeGraph, pose: np.ndarray, robot: Robot) -> bool:
    """Whether all the car overlaps, at its pose and its lattice start, is the static map's margin.

    The net, its posts and the fence inflated by the cost map's margin (and two cells): what a
    fetch into a ball against them leaves the car's nose in. False if it overlaps nothing.
    """
    costmap = graph.costmap
    poses = np.stack([np.asarray(pose, dtype=float), graph.pose_of(graph.state_of(pose))])
    points = footprint_points(poses, robot).reshape(-1, 2)
    hit = points[costmap.occupied_at(points)]
    reach = costmap.margin_m + 2.0 * costmap.resolution_m
    return bool(len(hit)) and bool((costmap.static_distance_at(hit) <= reach).all())


def escape(
    graph: LatticeGraph, pose: np.ndarray, robot: Robot, reach_m: float = 0.8, past_m: float = 0.1
) -> Escape | None:
    """The shorter straight way, within ``reach_m``, to ``past_m`` beyond a start the planner takes.

    None: the car is not in the static map's margin alone (``static_margin_only``), or neither
    way frees it within ``reach_m`` (it stands inside something).
    """
    if not static_margin_only(graph, pose, robot):
        return None
    x, y, theta = (float(v) for v in pose)
    s = STEP_M * np.arange(1, round(reach_m / STEP_M) + 1)
    extra = round(past_m / STEP_M)
    best: tuple[float, float, np.ndarray] | None = None
    for sign in (-1.0, 1.0):  # backwards first: a tie goes back the way the car came
        poses = np.column_stack(
            [x + sign * s * tm.cos(theta), y + sign * s * tm.sin(theta), np.full(len(s), theta)]
        )
        free = footprint_free(graph.costmap, poses, robot)
        free &= np.array([graph.state_free(graph.state_of(p)) for p in poses], dtype=bool)
        if not free.any():
            continue
        k = int(np.argmax(free))
        end = k + extra
        if end >= len(s) or not free[k : end + 1].all():
            continue
        if best is None or s[k] < best[0]:
            best = (float(s[k]), float(s[end]), poses[end, :2])
    if best is None:
        return None
    free_from_m, _, to_xy = best
    return Escape(straight_reference(np.asarray(pose, dtype=float), to_xy, robot.wheelbase_m),
                  free_from_m)  # fmt: skip
