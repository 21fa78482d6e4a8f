"""An edge of the lattice graph: a motion primitive on the cost map's grid.

What the graph needs of a primitive, computed once: the cells the car's footprint covers along
it (its swath, swept densely enough that no cell between two of the primitive's poses is
missed), how far from its start the swath reaches, the cells of its poses (for the line cost)
and its cost (length times the multipliers).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

import ballbot.products as pr
import ballbot.transcendental as tm
from ballbot.config import SettingError
from ballbot.geometry import Robot
from ballbot.planning.params import PlannerParams
from ballbot.planning.primitives import Primitive, wrap

SQRT2_MINUS_1 = math.sqrt(2.0) - 1.0

Move = tuple[int, int, int, int, float]  # start angle, end angle, dx, dy, cost


def octile(dx: float, dy: float) -> float:
    """Distance moving along the 8 lattice directions."""
    ax, ay = abs(dx), abs(dy)
    return max(ax, ay) + SQRT2_MINUS_1 * min(ax, ay)


@dataclass(frozen=True, slots=True)
class Edge:
    """A primitive, ready for the search: what it covers of the grid, what it costs."""

    primitive: Primitive
    cost: float
    swath: tuple[np.ndarray, np.ndarray]  # x and y fine-grid offsets the footprint covers
    reach_m: float  # farthest swath cell from the start point
    samples: np.ndarray  # (K, 2) fine-grid cell offsets of the poses (for the line cost)
    centres: tuple[np.ndarray, np.ndarray]  # offsets of the footprint's centre along the way
    swath_box: tuple[int, int, int, int] = (0, 0, 0, 0)  # min x, max x, min y, max y offsets
    centres_box: tuple[int, int, int, int] = (0, 0, 0, 0)


def footprint_points(robot: Robot, step_m: float) -> np.ndarray:
    """(N, 2) points every ``step_m`` or closer over the car's rectangle, robot frame."""
    rear, front, half_width = robot.footprint_m
    xs = np.linspace(rear, front, int(math.ceil((front - rear) / step_m)) + 1)
    ys = np.linspace(-half_width, half_width, int(math.ceil(2 * half_width / step_m)) + 1)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    return np.column_stack([gx.ravel(), gy.ravel()])


def _box(offsets: np.ndarray) -> tuple[int, int, int, int]:
    low, high = offsets.min(axis=0), offsets.max(axis=0)
    return (int(low[0]), int(high[0]), int(low[1]), int(high[1]))


def swept_poses(poses: np.ndarray, step_m: float, radius_m: float) -> np.ndarray:
    """(K', 3) the poses, and more between two that are too far apart to sweep.

    Between two poses a point ``radius_m`` from the axle moves at most the distance plus the
    turn times the radius; where that is over ``step_m``, poses are put in between (linear in
    x, y and the wrapped heading change). A file's primitive may give its poses far apart
    (SBPL's format allows two per primitive): the footprint swept at those alone would leave
    cells between them unchecked.
    """
    turns = np.array([wrap(b - a) for a, b in zip(poses[:-1, 2], poses[1:, 2], strict=True)])
    moved = tm.hypot(*np.diff(poses[:, :2], axis=0).T) + np.abs(turns) * radius_m
    counts = np.maximum(1, np.ceil(moved / step_m - 1e-9).astype(np.int64))
    if (counts == 1).all():
        return poses  # close enough already (the built-in primitives)
    out = [poses[:1]]
    for a, b, turn, n in zip(poses[:-1], poses[1:], turns, counts, strict=True):
        t = np.arange(1, n + 1)[:, None] / n
        out.append(np.column_stack([a[:2] + t * (b[:2] - a[:2]), a[2] + t[:, 0] * turn]))
    return np.vstack(out)


def make_edge(
    prim: Primitive, footprint: np.ndarray, res: float, robot: Robot, params: PlannerParams
) -> Edge:
    """The edge of a primitive on a grid of ``res`` metres: its swath, reach and cost."""
    # Between two close poses the car covers the union of its footprints at both, but for a
    # sliver at the corners as it turns (r (1 - cos(turn / 2))): under a millimetre when no
    # point moves more than two cells. The built-in primitives' poses, 2 cm apart, need no
    # more; a file's far-apart poses get them.
    radius = float(tm.hypot(*footprint.T).max())
    swept = swept_poses(prim.poses, 2.0 * res, radius)
    points = []
    for x, y, theta in swept:
        c, s = tm.cos(theta), tm.sin(theta)
        points.append(pr.matmul(footprint, np.array([[c, s], [-s, c]])) + (x, y))
    cells = np.unique(np.rint(np.vstack(points) / res).astype(np.int64), axis=0)
    reach = float(tm.hypot(*cells.T).max() * res + res)
    cost = prim.length_m * prim.cost_mult
    if prim.turns:
        cost *= params.turn_mult
    if prim.reverse:
        cost *= params.reverse_mult
    samples = np.rint(prim.poses[:, :2] / res).astype(np.int64)
    rear, front, _ = robot.footprint_m
    middle = 0.5 * (rear + front)
    centres = swept[:, :2] + middle * np.column_stack([tm.cos(swept[:, 2]), tm.sin(swept[:, 2])])
    centres = np.unique(np.rint(centres / res).astype(np.int64), axis=0)
    return Edge(
        prim,
        cost,
        (cells[:, 0].copy(), cells[:, 1].copy()),
        reach,
        samples,
        (centres[:, 0].copy(), centres[:, 1].copy()),
        _box(cells),
        _box(centres),
    )


def refuse_bad_costs(edges: list[Edge]) -> None:
    """Every edge must cost a finite, non-negative amount (a negative one never converges)."""
    bad = [e for e in edges if not (math.isfinite(e.cost) and e.cost >= 0.0)]
    if bad:
        p = bad[0].primitive
        raise SettingError(
            f"primID {p.primitive_id} from angle {p.start_angle} costs {bad[0].cost!r}: every "
            "primitive must cost a finite, non-negative amount",
            key="primitives",
        )


def octile_scale(edges: list[Edge]) -> float:
    """The largest k with k * (octile length of the curve) <= cost for every edge.

    Then k * octile distance, even around the net, never overestimates (and is consistent). A
    turn on the spot goes nowhere and bounds nothing.
    """
    travel = [
        (e.cost, sum(octile(dx, dy) for dx, dy in np.diff(e.primitive.poses[:, :2], axis=0)))
        for e in edges
    ]
    return min((c / d for c, d in travel if d > 1e-9), default=0.0)
