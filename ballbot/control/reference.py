"""The path a controller tracks: a planned path made exact at its end, split at its cusps.

A lattice path ends on a lattice state, up to a cell from the pose asked for, and a ball is
taken by driving into it. ``reference_path`` turns a ``planning.results.Path`` into what the
follower drives: optionally a straight forward run-in appended (the final approach to a ball, so
the rollers meet it head on whatever the search's last move was), then the end of the last
segment bent onto the exact goal pose (a smoothstep blend over ``blend_m``, so the heading at
the end is unchanged and the bend's curvature stays small), the headings and curvatures
recomputed from the bent positions.

A ``Reference`` keeps, for each sample, the rear axle's pose, whether it is driven in reverse,
the curvature, and the front axle's trace (where the front axle passes when the rear axle
follows the path, and its direction of travel: Stanley's reference, paper eq. 3). Its
``segments`` are the runs driven in one direction; consecutive segments share their cusp pose.
``project`` finds the nearest point of one segment to a point, searched in a window around the
last progress so that a path that loops back near itself is never jumped across.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

import ballbot.products as pr
import ballbot.transcendental as tm
from ballbot.planning.results import Path

SAMPLE_M = 0.02  # the spacing of appended samples (the planner's own)


def wrap(angle: np.ndarray | float) -> np.ndarray | float:
    """Angles into [-pi, pi)."""
    return (np.asarray(angle) + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True, slots=True)
class Segment:
    """Samples ``start`` to ``end`` (inclusive) of a reference, driven one way."""

    start: int
    end: int
    reverse: bool


@dataclass(frozen=True, slots=True, kw_only=True)
class Projection:
    """Where a point lies against a segment of the reference.

    Attributes:
        index: the sample at the start of the nearest step (``start <= index < end``).
        fraction: how far along that step (0-1).
        s_m: arc length of the nearest point.
        lateral_m: signed distance of the point from the path, positive to the left of the
            direction of travel.
        heading_rad: the tracked trace's direction of travel at the nearest point.
    """

    index: int
    fraction: float
    s_m: float
    lateral_m: float
    heading_rad: float


@dataclass(frozen=True, slots=True, kw_only=True)
class Reference:
    """A path to track.

    Attributes:
        poses: (K, 3) rear-axle x_m, y_m, theta_rad (the car's heading, also in reverse).
        reverse: (K,) whether the step from each sample is driven backwards (the last sample
            takes its predecessor's).
        curvature: (K,) signed curvature of the rear axle's path (1/m, left positive, as
            steering: tan(delta) / L), per sample.
        s_m: (K,) arc length.
        front: (K, 2) the front axle's trace (x_m, y_m).
        front_heading: (K,) the front axle's direction of travel going forwards (theta + delta).
        wheelbase_m: the car's, used to make ``front``.
    """

    poses: np.ndarray
    reverse: np.ndarray
    curvature: np.ndarray
    s_m: np.ndarray
    front: np.ndarray
    front_heading: np.ndarray
    wheelbase_m: float

    @property
    def length_m(self) -> float:
        """Total arc length."""
        return float(self.s_m[-1])

    @property
    def goal_pose(self) -> np.ndarray:
        """The last pose: where the car should stop."""
        return self.poses[-1].copy()

    @property
    def segments(self) -> tuple[Segment, ...]:
        """The runs driven one way, in order (a cusp sample ends one and starts the next)."""
        flips = np.nonzero(self.reverse[1:-1] != self.reverse[:-2])[0] + 1
        bounds = [0, *flips.tolist(), len(self.poses) - 1]
        return tuple(
            Segment(a, b, bool(self.reverse[a])) for a, b in zip(bounds, bounds[1:], strict=False)
        )

    def trace(self, reverse: bool, *, rear: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """The tracked point's path and its direction of travel.

        The front axle's going forwards (unless ``rear``), else the rear axle's (its heading,
        + pi in reverse).
        """
        if reverse:
            return self.poses[:, :2], wrap(self.poses[:, 2] + math.pi)
        if rear:
            return self.poses[:, :2], self.poses[:, 2]
        return self.front, self.front_heading

    def project(
        self,
        point: np.ndarray,
        segment: Segment,
        around: int,
        window: int = 40,
        *,
        rear: bool = False,
    ) -> Projection:
        """The nearest point of ``segment``'s trace to ``point``, searched near ``around``.

        From a quarter of ``window`` samples before ``around`` to ``window`` after it.

        Args:
            point: (2,) x_m, y_m of the tracked point (front axle forwards, rear in reverse).
            segment: which run of the path.
            around: the last progress (a sample index).
            window: samples searched ahead.
            rear: project onto the rear axle's path (else the trace ``steer`` tracks).
        """
        xy, heading = self.trace(segment.reverse, rear=rear)
        lo = max(segment.start, min(around, segment.end - 1) - window // 4)
        hi = min(segment.end, max(around, segment.start) + window)
        a, b = xy[lo:hi], xy[lo + 1 : hi + 1]
        d = b - a
        length2 = np.maximum(pr.dot_rows(d, d), 1e-12)
        t = np.clip(pr.dot_rows(point - a, d) / length2, 0.0, 1.0)
        foot = a + t[:, None] * d
        gap = tm.hypot(*(point - foot).T)
        best = int(np.argmin(gap))
        index, fraction = lo + best, float(t[best])
        direction = heading[index] + fraction * wrap(heading[index + 1] - heading[index])
        offset = point - foot[best]
        lateral = -tm.sin(direction) * offset[0] + tm.cos(direction) * offset[1]
        s = self.s_m[index] + fraction * (self.s_m[index + 1] - self.s_m[index])
        return Projection(
            index=index,
            fraction=fraction,
            s_m=float(s),
            lateral_m=float(lateral),
            heading_rad=float(wrap(direction)),
        )

    def curvature_at(self, projection: Projection) -> float:
        """The path's curvature at a projection."""
        return float(self.curvature[projection.index])


def reference_path(
    path: Path,
    wheelbase_m: float,
    *,
    goal_pose: np.ndarray | None = None,
    start_pose: np.ndarray | None = None,
    run_in_m: float = 0.0,
    blend_m: float = 1.0,
) -> Reference:
    """The reference for ``path``: a run-in appended, its end bent onto ``goal_pose``.

    Args:
        path: the planner's.
        wheelbase_m: the car's (the front axle's trace).
        goal_pose: (3,) where the rear axle should end, and its heading (None: the path's own
            end); the last segment's end is bent onto both (``bend_span_m`` of it).
        start_pose: (3,) where the rear axle is (None: the path's own start): the first
            segment's start is bent onto its position (over ``blend_m``).
        run_in_m: a straight forward run appended after the path's end (0: none).
        blend_m: the least span of a bend.

    A path of one pose (the start already in the goal region) with no run-in gives a reference
    of that pose twice: nothing to follow (``Reference.length_m`` 0).
    """
    poses = np.asarray(path.poses, dtype=float)
    steps = np.asarray(path.reverse, dtype=bool)
    reverse = np.append(steps, bool(steps[-1]) if steps.size else False)
    if run_in_m > 0.0:
        poses, reverse = _with_run_in(poses, reverse, run_in_m)
    poses, reverse = _without_repeats(poses, reverse)
    if len(poses) < 2:
        return _reference(np.vstack([poses, poses]), np.append(reverse, reverse), wheelbase_m)
    if goal_pose is not None:
        goal = np.asarray(goal_pose, dtype=float)
        turn = float(wrap(goal[2] - poses[-1, 2]))
        span = bend_span_m(float(tm.hypot(*(goal[:2] - poses[-1, :2]))), turn, blend_m)
        poses = _bent(poses, reverse, goal[:2], span, turn)
    if start_pose is not None:
        start = np.asarray(start_pose, dtype=float)[:2]
        poses = _bent(poses[::-1], reverse[::-1], start, blend_m, 0.0)[::-1].copy()
    return _reference(poses, reverse, wheelbase_m)


def straight_reference(pose: np.ndarray, to_xy: np.ndarray, wheelbase_m: float) -> Reference:
    """A straight line from the rear axle at ``pose`` to ``to_xy``, at the car's heading.

    Forwards if ``to_xy`` is ahead, in reverse if behind (its projection on the heading: a
    point beside the line is reached only to within that offset).
    """
    x, y, theta = (float(v) for v in pose)
    ahead = (to_xy[0] - x) * tm.cos(theta) + (to_xy[1] - y) * tm.sin(theta)
    n = max(1, math.ceil(abs(ahead) / SAMPLE_M))
    s = np.linspace(0.0, ahead, n + 1)
    poses = np.column_stack([x + s * tm.cos(theta), y + s * tm.sin(theta), np.full(n + 1, theta)])
    return _reference(poses, np.full(n + 1, ahead < 0.0), wheelbase_m)


def _with_run_in(poses: np.ndarray, reverse: np.ndarray, run_in_m: float) -> tuple:
    end = poses[-1]
    n = max(1, math.ceil(run_in_m / SAMPLE_M))
    steps = np.linspace(run_in_m / n, run_in_m, n)
    extra = np.column_stack(
        [end[0] + steps * tm.cos(end[2]), end[1] + steps * tm.sin(end[2]), np.full(n, end[2])]
    )
    reverse = reverse.copy()
    reverse[-1] = False  # the step from the old end is the run-in's: forwards
    return np.vstack([poses, extra]), np.append(reverse, np.zeros(n, dtype=bool))


def _without_repeats(poses: np.ndarray, reverse: np.ndarray) -> tuple:
    """Drop samples that repeat the previous position (primitives meet end to end)."""
    step = tm.hypot(*np.diff(poses[:, :2], axis=0).T)
    keep = np.append(True, step > 1e-6)
    keep_reverse = reverse.copy()
    # a dropped sample's outgoing direction passes to the kept one before it
    for i in np.nonzero(~keep)[0]:
        keep_reverse[i - 1] = reverse[i]
    return poses[keep], keep_reverse[keep]


BEND_CURVATURE = 0.7  # 1/m: the most a bend adds to the path's curvature (full lock: 1.43)


def bend_span_m(shift_m: float, turn_rad: float, least_m: float) -> float:
    """How much of the path a bend by ``shift_m`` and ``turn_rad`` at its end spans.

    The cubic blend's curvature at the end is at most 6 shift / L^2 + 4 tan(turn) / L: long
    enough that it stays within ``BEND_CURVATURE`` (the positive root of k L^2 - 4 tan L -
    6 shift), and at least ``least_m``.
    """
    k, t = BEND_CURVATURE, tm.tan(min(abs(turn_rad), 1.2))
    needed = (4.0 * t + math.sqrt(16.0 * t * t + 24.0 * k * shift_m)) / (2.0 * k)
    return max(least_m, needed)


def _bent(
    poses: np.ndarray,
    reverse: np.ndarray,
    goal_xy: np.ndarray,
    blend_m: float,
    turn_rad: float,
) -> np.ndarray:
    """The last segment bent so it ends on ``goal_xy`` turned by ``turn_rad``.

    A cubic Hermite blend over the last ``blend_m`` (within the segment) in arc length u: the
    shift to the goal times 3u^2 - 2u^3 (flat at both ends) plus, across the end's direction
    of travel, L tan(turn) (u^3 - u^2), whose slope at the end turns the path by ``turn_rad``.
    Each heading turns by as much as its step's direction did.
    """
    s = np.concatenate([[0.0], np.cumsum(tm.hypot(*np.diff(poses[:, :2], axis=0).T))])
    flips = np.nonzero(reverse[1:-1] != reverse[:-2])[0] + 1
    first = int(flips[-1]) if flips.size else 0
    start_s = max(s[first], s[-1] - blend_m)
    span = s[-1] - start_s
    if span <= 1e-9:
        return poses
    u = np.clip((s - start_s) / span, 0.0, 1.0)
    weight = u * u * (3.0 - 2.0 * u)
    bent = poses.copy()
    bent[:, :2] += weight[:, None] * (goal_xy - poses[-1, :2])
    if turn_rad != 0.0:
        travel = poses[-1, 2] + (math.pi if reverse[-1] else 0.0)
        normal = np.array([-tm.sin(travel), tm.cos(travel)])
        bent[:, :2] += (span * tm.tan(turn_rad) * (u**3 - u**2))[:, None] * normal
    turn = wrap(_travel(bent) - _travel(poses))
    bent[:-1, 2] += turn
    bent[-1, 2] += turn_rad  # the smoothstep is flat at the end: only the turn turns it
    return bent


def _travel(poses: np.ndarray) -> np.ndarray:
    d = np.diff(poses[:, :2], axis=0)
    return tm.arctan2(d[:, 1], d[:, 0])


def _reference(poses: np.ndarray, reverse: np.ndarray, wheelbase_m: float) -> Reference:
    """Curvature and the front axle's trace from the poses."""
    theta = np.unwrap(poses[:, 2])
    step = tm.hypot(*np.diff(poses[:, :2], axis=0).T)
    signed_ds = np.where(reverse[:-1], -1.0, 1.0) * np.maximum(step, 1e-9)
    per_step = np.diff(theta) / signed_ds
    curvature = np.append(per_step, per_step[-1])
    s = np.concatenate([[0.0], np.cumsum(step)])
    front = poses[:, :2] + wheelbase_m * np.column_stack([tm.cos(theta), tm.sin(theta)])
    return Reference(
        poses=np.column_stack([poses[:, :2], wrap(theta)]),
        reverse=reverse,
        curvature=curvature,
        s_m=s,
        front=front,
        front_heading=wrap(theta + tm.arctan(wheelbase_m * curvature)),
        wheelbase_m=wheelbase_m,
    )
