"""State lattice and motion primitives for a car that cannot turn tighter than 0.7 m (§V-A1).

The lattice: a grid of ``resolution_m`` cells over the court and run-off, and ``num_angles``
headings (8: every 45 degrees; 16 as an option, pointing at lattice points as Nav2's lattice
generator makes them, so 22.5 deg apart only on average). A motion primitive is a short,
drivable curve from the origin at one of the headings to a lattice point at a lattice heading;
the planner translates it to every lattice point. Primitives are computed once:

- straight: one step along the heading (the shortest lattice vector that way: (1, 0), (1, 1),
  (2, 1) ...), and a long one of ``long_cells`` cells along the heading's major axis;
- turns: to each neighbouring heading (16 headings: and to the next but one, 37 to 45 deg), a
  straight line, an arc and a straight line (Nav2's lattice generator does the same), ending on
  the nearest lattice point from which the arc's radius is at least the car's minimum (the
  largest radius that fits is used: the gentlest turn that ends there);
- reverse: each of the above driven backwards.

Each primitive carries intermediate poses every ~2 cm and its segments' curvature, so the
planner can sweep the car's footprint along it and the controller can follow it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

import ballbot.products as pr
import ballbot.transcendental as tm

SAMPLE_STEP_M = 0.02


def wrap(angle: float) -> float:
    """Angle into [-pi, pi)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


_GRID_STEPS = {
    8: ((1, 0), (1, 1)),
    16: ((1, 0), (2, 1), (1, 1), (1, 2)),
}  # the lattice directions from 0 up to 90 deg (not included); the rest by quarter turns


def grid_headings(num_angles: int) -> tuple[float, ...]:
    """Headings that point at lattice points, counterclockwise from 0.

    8: every 45 deg. 16: those of (1, 0), (2, 1), (1, 1), (1, 2), (0, 1) and so on round (as
    Nav2's lattice generator makes them): evenly spaced 22.5 deg headings would point between
    lattice points, so no straight motion could end on one.
    """
    if num_angles not in _GRID_STEPS:
        raise ValueError(
            f"{num_angles} headings: grid-aligned sets have 8 or 16 (give headings_rad "
            "for another set)"
        )
    quadrant = [tm.arctan2(dy, dx) for dx, dy in _GRID_STEPS[num_angles]]
    return tuple(wrap(q + k * math.pi / 2) for k in range(4) for q in quadrant)


def uniform_headings(num_angles: int) -> tuple[float, ...]:
    """Evenly spaced headings (SBPL's sets)."""
    return tuple(wrap(2.0 * math.pi * k / num_angles) for k in range(num_angles))


@dataclass(frozen=True, slots=True, kw_only=True)
class Lattice:
    """The discretization.

    Attributes:
        resolution_m: cell size (the paper: 0.175 m, about 40% of the car's length).
        num_angles: headings (8, or 16 as an option).
        headings_rad: the heading of each angle index, counterclockwise from 0; None (the
            default): ``grid_headings``, which point at lattice points.
    """

    resolution_m: float = 0.175
    num_angles: int = 8
    headings_rad: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        if not self.resolution_m > 0:
            raise ValueError(f"resolution_m must be positive, got {self.resolution_m}")
        if self.headings_rad is None:
            object.__setattr__(self, "headings_rad", grid_headings(self.num_angles))
        headings = tuple(float(wrap(h)) for h in self.headings_rad)
        object.__setattr__(self, "headings_rad", headings)
        if len(headings) != self.num_angles or self.num_angles < 4:
            raise ValueError(
                f"{len(headings)} headings given for {self.num_angles} angles (at least 4)"
            )
        around = [h % (2.0 * math.pi) for h in headings]
        if abs(headings[0]) > 1e-9 or any(b <= a for a, b in zip(around, around[1:], strict=False)):
            raise ValueError("headings_rad must start at 0 and increase counterclockwise")

    def angle(self, index: int) -> float:
        """Heading (rad) of an angle index, in [-pi, pi)."""
        return self.headings_rad[index % self.num_angles]

    def angle_index(self, theta_rad: float) -> int:
        """The nearest angle index."""
        gaps = [abs(wrap(theta_rad - h)) for h in self.headings_rad]
        return int(np.argmin(gaps))

    def step(self, index: int) -> tuple[int, int] | None:
        """The shortest lattice vector along a heading (None: none within 4 cells)."""
        theta = self.angle(index)
        best = None
        for dx in range(-4, 5):
            for dy in range(-4, 5):
                along = (dx, dy) != (0, 0) and abs(wrap(tm.arctan2(dy, dx) - theta)) < 1e-9
                if along and (best is None or math.hypot(dx, dy) < math.hypot(*best)):
                    best = (dx, dy)
        return best

    def cell(self, xy_m: tuple[float, float]) -> tuple[int, int]:
        """The nearest lattice point."""
        return (int(round(xy_m[0] / self.resolution_m)), int(round(xy_m[1] / self.resolution_m)))


@dataclass(frozen=True, slots=True, kw_only=True)
class Primitive:
    """One motion primitive, from the origin at ``start_angle``.

    Attributes:
        primitive_id: its number among those of its start angle.
        start_angle: start heading index.
        end_cell: (dx, dy) lattice cells of the end point.
        end_angle: end heading index.
        cost_mult: SBPL's additionalactioncostmult.
        poses: (K, 3) intermediate poses x_m, y_m, theta_rad from (0, 0, start) to the end; the
            heading is the car's (reversing, it points against the motion).
        reverse: driven backwards.
        curvature: (K - 1,) curvature of each step between poses: heading change over signed
            distance (1/m; positive steers left, forward or reversing).
    """

    primitive_id: int
    start_angle: int
    end_cell: tuple[int, int]
    end_angle: int
    cost_mult: int
    poses: np.ndarray
    reverse: bool
    curvature: np.ndarray = field(repr=False)

    @property
    def length_m(self) -> float:
        """Arc length of the path."""
        return float(np.sum(tm.hypot(*np.diff(self.poses[:, :2], axis=0).T)))

    @property
    def turns(self) -> bool:
        """Whether it changes heading."""
        return self.start_angle != self.end_angle


def _sample_straight(p: np.ndarray, direction: float, length: float) -> list[tuple]:
    n = max(1, int(math.ceil(length / SAMPLE_STEP_M)))
    u = np.array([tm.cos(direction), tm.sin(direction)])
    return [(*(p + u * length * k / n), direction, 0.0) for k in range(1, n + 1)]


def _sample_arc(p: np.ndarray, heading: float, radius: float, turn: float) -> list[tuple]:
    """Points along an arc of ``radius`` turning by ``turn`` (signed), from p at heading."""
    side = math.copysign(1.0, turn)
    centre = p + side * radius * np.array([-tm.sin(heading), tm.cos(heading)])
    n = max(1, int(math.ceil(radius * abs(turn) / SAMPLE_STEP_M)))
    out = []
    for k in range(1, n + 1):
        h = heading + turn * k / n
        point = centre + side * radius * np.array([tm.sin(h), -tm.cos(h)])
        out.append((point[0], point[1], h, side / radius))
    return out


def curve_to(
    end_m: np.ndarray, start_heading: float, end_heading: float, min_radius_m: float
) -> tuple[np.ndarray, np.ndarray] | None:
    """Straight-arc-straight from the origin at ``start_heading`` to ``end_m`` at ``end_heading``.

    The arc is tangent to the ray out of the origin and to the ray into the end point; its
    radius is the largest that fits between them. Returns (poses (K, 3), curvature (K - 1,)),
    or None if no such curve with radius >= ``min_radius_m`` exists.
    """
    turn = wrap(end_heading - start_heading)
    u0 = np.array([tm.cos(start_heading), tm.sin(start_heading)])
    u1 = np.array([tm.cos(end_heading), tm.sin(end_heading)])
    start = np.zeros(2)
    if abs(turn) < 1e-9:
        along = pr.dot_rows(end_m, u0)
        if along <= 0 or abs(u0[0] * end_m[1] - u0[1] * end_m[0]) > 1e-9:
            return None
        samples = _sample_straight(start, start_heading, along)
    else:
        # start + s u0 = end - t u1
        matrix = np.column_stack([u0, u1])
        if abs(matrix[0, 0] * matrix[1, 1] - matrix[0, 1] * matrix[1, 0]) < 1e-12:
            return None
        s, t = pr.solve_2x2(matrix, end_m - start)
        if s <= 0 or t <= 0:
            return None
        tangent = tm.tan(abs(turn) / 2.0)
        radius = min(s, t) / tangent
        if radius < min_radius_m - 1e-9:
            return None
        reach = radius * tangent
        corner = start + s * u0
        samples = []
        if s - reach > 1e-9:
            samples += _sample_straight(start, start_heading, s - reach)
        arc_start = corner - reach * u0
        samples += _sample_arc(arc_start, start_heading, radius, turn)
        if t - reach > 1e-9:
            samples += _sample_straight(corner + reach * u1, end_heading, t - reach)
    poses = np.array([(0.0, 0.0, start_heading)] + [s[:3] for s in samples])
    curvature = np.array([s[3] for s in samples])
    poses[-1, :2] = end_m  # exact, not the sum of float steps
    poses[:, 2] = [wrap(h) for h in poses[:, 2]]
    return np.round(poses, 12) + 0.0, curvature  # no -0.0 or 1e-17 noise in files


@dataclass(frozen=True, slots=True, kw_only=True)
class PrimitiveSpec:
    """How the primitive set is made.

    Attributes:
        min_radius_m: the car's minimum turning radius.
        long_cells: cells of the long straight (0: none).
        search_cells: how far to look for a turn's end point.
        reverse: include the reverse primitives.
        turn_steps: how many headings a turn turns through, each way; None: 1 (45 deg) for
            8 headings, 1 and 2 for 16 (so every 8-heading primitive is among them).
    """

    min_radius_m: float = 0.70
    long_cells: int = 4
    search_cells: int = 12
    reverse: bool = True
    turn_steps: tuple[int, ...] | None = None


def _turn_end(
    lattice: Lattice, start: int, end: int, spec: PrimitiveSpec
) -> tuple[tuple[int, int], tuple[np.ndarray, np.ndarray]] | None:
    """The shortest curve to any lattice point at heading ``end`` with a large enough radius."""
    best = None
    r = spec.search_cells
    for dx in range(-r, r + 1):
        for dy in range(-r, r + 1):
            end_m = np.array([dx, dy], dtype=float) * lattice.resolution_m
            curve = curve_to(end_m, lattice.angle(start), lattice.angle(end), spec.min_radius_m)
            if curve is None:
                continue
            length = float(np.sum(tm.hypot(*np.diff(curve[0][:, :2], axis=0).T)))
            if best is None or length < best[0] - 1e-9:
                best = (length, (dx, dy), curve)
    return None if best is None else (best[1], best[2])


def _straight_cells(lattice: Lattice, angle: int, cells: int) -> tuple[int, int]:
    """A straight's end: ``cells`` cells along the heading's major axis (at least one step)."""
    step = lattice.step(angle)
    if step is None:
        raise ValueError(
            f"heading {angle} ({math.degrees(lattice.angle(angle)):.2f} deg) points at no "
            "lattice point: straight primitives need grid-aligned headings"
        )
    steps = max(1, cells // max(abs(step[0]), abs(step[1])))
    return (step[0] * steps, step[1] * steps)


def _forward(lattice: Lattice, start: int, spec: PrimitiveSpec) -> list[tuple]:
    """(end_cell, end_angle, poses, curvature) of the forward primitives of one start angle."""
    out = []
    lengths = [1] + ([spec.long_cells] if spec.long_cells > 1 else [])
    for end_cell in dict.fromkeys(_straight_cells(lattice, start, cells) for cells in lengths):
        end_m = np.array(end_cell, dtype=float) * lattice.resolution_m
        poses, curvature = curve_to(end_m, lattice.angle(start), lattice.angle(start), 0.0)
        out.append((end_cell, start, poses, curvature))
    turns = spec.turn_steps or ((1,) if lattice.num_angles <= 8 else (1, 2))
    for step in [s * k for k in turns for s in (1, -1)]:
        end = (start + step) % lattice.num_angles
        found = _turn_end(lattice, start, end, spec)
        if found is None:
            raise ValueError(
                f"no turn from heading {start} to {end} with radius >= {spec.min_radius_m} m "
                f"within {spec.search_cells} cells"
            )
        end_cell, (poses, curvature) = found
        out.append((end_cell, end, poses, curvature))
    return out


def motion_primitives(
    lattice: Lattice = Lattice(), spec: PrimitiveSpec = PrimitiveSpec()
) -> tuple[Primitive, ...]:
    """The primitive set for every start angle (forward, then reverse)."""
    n = lattice.num_angles
    prims: list[Primitive] = []
    for start in range(n):
        forward = _forward(lattice, start, spec)
        entries = [(e, False) for e in forward]
        if spec.reverse:
            # Backwards is forwards for a car turned round: plan the motion's direction from
            # the opposite heading and keep the car's heading.
            for end_cell, end, poses, curvature in _forward(lattice, (start + n // 2) % n, spec):
                car = poses.copy()
                car[:, 2] = [wrap(h + math.pi) for h in poses[:, 2]]
                # The car's curvature: the same path backwards turns the other way.
                entries.append(((end_cell, (end + n // 2) % n, car, -curvature), True))
        for k, ((end_cell, end, poses, curvature), reverse) in enumerate(entries):
            prims.append(
                Primitive(
                    primitive_id=k,
                    start_angle=start,
                    end_cell=end_cell,
                    end_angle=end,
                    cost_mult=1,
                    poses=poses,
                    reverse=reverse,
                    curvature=curvature,
                )
            )
    return tuple(prims)
