"""Where the robot may start, as particle sets (paper §IV-C2).

- The corner start: the robot is put down outside the court behind a corner of the near
  baseline, beside the doubles sideline, facing along it towards the service line with the
  corner in view (Fig. 3); placed by hand, so known to about 0.3 m and 8 degrees.
- Two zones: it is in one of two starting boxes, here the corner start and the far end of the
  same sideline facing back (the mirror image, which the lines tell apart, unlike a half turn).
  The paper needed about 200 particles for this.
- Unknown: anywhere in the fenced area, any heading; the paper needed about 5000.
- Parked: at the robot's parking spot beside the court, surveyed once (the ball boy's home,
  where it waits and returns); known as well as the corner start.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np

from ballbot.geometry import Court, itf_doubles_court


class StartPrior(enum.Enum):
    """What the stack is told about where it starts (§IV-C2)."""

    CORNER = "corner"  # placed by the sideline facing the service line, a corner in view
    ZONE = "zone"  # in one of two starting zones
    UNKNOWN = "unknown"  # anywhere on the court or run-off
    PARKED = "parked"  # at its parking spot, surveyed once (given with the prior)


KNOWN_POSE_PRIORS = (StartPrior.CORNER, StartPrior.PARKED)  # a pose, spread about it

CORNER_SETBACK_M = 1.1  # behind the baseline
CORNER_OUTSIDE_M = 0.6  # outside the doubles sideline


@dataclass(frozen=True, slots=True, kw_only=True)
class StartZone:
    """A box of start poses: centre (x_m, y_m, theta_rad) and half extents."""

    name: str
    centre: tuple[float, float, float]
    half_size_m: tuple[float, float]
    half_heading_rad: float

    def contains(self, pose: np.ndarray) -> bool:
        """Whether a pose lies in the zone."""
        dx, dy = abs(pose[0] - self.centre[0]), abs(pose[1] - self.centre[1])
        dtheta = abs((pose[2] - self.centre[2] + math.pi) % (2 * math.pi) - math.pi)
        return (
            dx <= self.half_size_m[0]
            and dy <= self.half_size_m[1]
            and dtheta <= self.half_heading_rad
        )


def corner_start_pose(court: Court | None = None) -> tuple[float, float, float]:
    """The nominal corner start: behind the near baseline's right corner, facing +x."""
    court = court or itf_doubles_court()
    return (
        -court.half_length_m - CORNER_SETBACK_M,
        -court.doubles_width_m / 2 - CORNER_OUTSIDE_M,
        0.0,
    )


def start_zones(court: Court | None = None) -> tuple[StartZone, StartZone]:
    """The two starting zones: the corner start, and its mirror at the far baseline."""
    x, y, _ = corner_start_pose(court)
    half, heading = (0.75, 0.5), math.radians(15.0)
    return (
        StartZone(
            name="near_corner", centre=(x, y, 0.0), half_size_m=half, half_heading_rad=heading
        ),
        StartZone(
            name="far_corner", centre=(-x, y, math.pi), half_size_m=half, half_heading_rad=heading
        ),
    )


def pose_particles(
    n: int,
    rng: np.random.Generator,
    pose: tuple[float, float, float],
    position_std_m: float = 0.3,
    heading_std_rad: float = math.radians(8.0),
) -> np.ndarray:
    """(n, 3) around a pose the robot was put down at by hand (or parked at)."""
    spread = np.array([position_std_m, position_std_m, heading_std_rad])
    return np.asarray(pose, dtype=float) + spread * rng.standard_normal((n, 3))


def corner_particles(n: int, rng: np.random.Generator, court: Court | None = None) -> np.ndarray:
    """(n, 3) around the corner start."""
    return pose_particles(n, rng, corner_start_pose(court))


def zone_particles(n: int, rng: np.random.Generator, court: Court | None = None) -> np.ndarray:
    """(n, 3) uniform over both start zones, half in each."""
    out = []
    for zone, count in zip(start_zones(court), (n - n // 2, n // 2), strict=True):
        low = np.array(
            [
                zone.centre[0] - zone.half_size_m[0],
                zone.centre[1] - zone.half_size_m[1],
                zone.centre[2] - zone.half_heading_rad,
            ]
        )
        high = np.array(
            [
                zone.centre[0] + zone.half_size_m[0],
                zone.centre[1] + zone.half_size_m[1],
                zone.centre[2] + zone.half_heading_rad,
            ]
        )
        out.append(rng.uniform(low, high, size=(count, 3)))
    return np.vstack(out)


def uniform_particles(n: int, rng: np.random.Generator, court: Court | None = None) -> np.ndarray:
    """(n, 3) uniform over the fenced area and every heading, on a jittered grid.

    Evenly spaced, as the paper's 5000 were: a stratified draw (one per cell of a grid over
    x, y and theta) leaves no region of the court without a particle.
    """
    court = court or itf_doubles_court()
    half_x, half_y = court.area_half_extent_m
    # Cells: as square as n allows, with a few headings per position.
    headings = 8
    positions = max(1, n // headings)
    nx = max(1, int(round(math.sqrt(positions * half_x / half_y))))
    ny = max(1, positions // nx)
    ix, iy, it = np.meshgrid(np.arange(nx), np.arange(ny), np.arange(headings), indexing="ij")
    cells = np.column_stack([ix.ravel(), iy.ravel(), it.ravel()]).astype(float)
    jitter = rng.random(cells.shape)
    size = np.array([2 * half_x / nx, 2 * half_y / ny, 2 * math.pi / headings])
    grid = np.array([-half_x, -half_y, -math.pi]) + (cells + jitter) * size
    extra = n - len(grid)
    if extra > 0:
        grid = np.vstack(
            [grid, rng.uniform([-half_x, -half_y, -math.pi], [half_x, half_y, math.pi], (extra, 3))]
        )
    return grid[:n]
