"""The cost map: where the car may be, on a fine grid over the fenced area (§V-A2).

Static: the fence (everything outside the court and its run-off), the net and its posts, and
any fixed obstacles given (benches). Dynamic: obstacles that can be added, moved and removed
by name (players, unknown objects), as circles or polygons, inflated by a margin. The map keeps
a distance transform of the free space (OpenCV's), so the planner checks a motion's swath
against the grid only where the motion passes within reach of an obstacle: elsewhere the
distance alone proves it free (the paper's up-to-50x speedup).

Optionally, a soft cost keeps paths near the court lines, where the localization sees what it
needs ("coastal navigation", §IV): a cell's ``line_cost`` rises from 0 on a line to 1 at
``line_falloff_m`` and beyond.

Cells are indexed ``[ix, iy]``; cell (i, j) is centred at ((i - cx) res, (j - cy) res), so the
court's origin is a cell centre and every lattice point (a multiple of the lattice spacing,
itself a multiple of ``resolution_m``) falls on one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from ballbot.distance_map import distance_to_zero_px
from ballbot.geometry import Court, itf_doubles_court

# No shape reaches beyond this from the court's centre: far past any fence, and small enough
# that its cells index a grid (and fit OpenCV's 32-bit points). A shape is clipped to the map.
MAX_SHAPE_M = 10_000.0


def _check_point(xy: tuple[float, float], what: str) -> None:
    if len(xy) != 2 or not all(math.isfinite(v) and abs(v) <= MAX_SHAPE_M for v in xy):
        raise ValueError(f"{what} must be 2 finite numbers within +-{MAX_SHAPE_M:g} m, got {xy}")


@dataclass(frozen=True, slots=True)
class Circle:
    """A round obstacle: centre (x_m, y_m), radius_m (positive; both within ``MAX_SHAPE_M``).

    Raises:
        ValueError: a centre or radius that is not finite, or beyond ``MAX_SHAPE_M``.
    """

    centre: tuple[float, float]
    radius_m: float

    def __post_init__(self) -> None:
        _check_point(self.centre, "a circle's centre")
        if not (math.isfinite(self.radius_m) and 0.0 < self.radius_m <= MAX_SHAPE_M):
            raise ValueError(
                f"a circle's radius must be in (0, {MAX_SHAPE_M:g}] m, got {self.radius_m}"
            )


@dataclass(frozen=True, slots=True)
class Polygon:
    """A polygonal obstacle: vertices ((x_m, y_m), ...) in order, at least 3.

    Raises:
        ValueError: fewer than 3 vertices, or one not finite or beyond ``MAX_SHAPE_M``.
    """

    vertices: tuple[tuple[float, float], ...]

    def __post_init__(self) -> None:
        if len(self.vertices) < 3:
            raise ValueError(f"a polygon needs at least 3 vertices, got {len(self.vertices)}")
        for vertex in self.vertices:
            _check_point(vertex, "a polygon's vertex")


Shape = Circle | Polygon
NET_HALF_THICKNESS_M = 0.05  # the net's cord and band, and a little margin
# Distances to obstacles are kept up to this (beyond, this): what the planner's edges (1.5 m
# reach at most; a longer edge is then always swath-checked, never wrongly free) and the speed
# profile (0.4 m) ask, and what lets a change rebuild the grids near it only.
DISTANCE_CAP_M = 2.0


def _union(a: tuple, b: tuple) -> tuple[float, float, float, float]:
    return (min(a[0], b[0]), min(a[1], b[1]), max(a[2], b[2]), max(a[3], b[3]))


class CostMap:
    """Occupancy, distance to the nearest obstacle and the soft line cost, on one grid.

    Args:
        court: the court (ITF by default).
        resolution_m: cell size.
        fixed: static obstacles besides the net and the fence (benches).
        margin_m: every obstacle is inflated by this (the localization's uncertainty).
        line_falloff_m: distance from a line at which ``line_cost`` reaches 1.
    """

    def __init__(
        self,
        court: Court | None = None,
        *,
        resolution_m: float = 0.025,
        fixed: tuple[Shape, ...] = (),
        margin_m: float = 0.05,
        line_falloff_m: float = 1.5,
    ) -> None:
        self.court = court or itf_doubles_court()
        self.resolution_m = resolution_m
        self.margin_m = margin_m
        half_x, half_y = self.court.area_half_extent_m
        self.half_cells = (
            int(math.floor(half_x / resolution_m)),
            int(math.floor(half_y / resolution_m)),
        )
        self.shape = (2 * self.half_cells[0] + 1, 2 * self.half_cells[1] + 1)
        self._static = np.zeros(self.shape, dtype=bool)
        self._static[[0, -1], :] = True  # the fence
        self._static[:, [0, -1]] = True
        y_post = self.court.post_y_m
        net = Polygon(
            (
                (-NET_HALF_THICKNESS_M, -y_post),
                (NET_HALF_THICKNESS_M, -y_post),
                (NET_HALF_THICKNESS_M, y_post),
                (-NET_HALF_THICKNESS_M, y_post),
            )
        )
        posts = tuple(Circle((0.0, s * y_post), self.court.post_diameter_m / 2) for s in (-1, 1))
        for shape in (net, *posts, *fixed):
            self._static |= self._rasterize(shape)
        self._dynamic: dict[str, Shape] = {}
        self.version = 0  # bumped by every change
        self.relaxations = 0  # bumped by changes that can make a cell free (move, remove)
        self._changes: list[tuple[float, float, float, float]] = []  # the box of each version
        self._cache: tuple[int, np.ndarray, np.ndarray] | None = None
        self._static_distance: np.ndarray | None = None
        self.line_cost = self._line_cost(line_falloff_m)

    # --- coordinates -------------------------------------------------------------------------

    def to_cell(self, xy_m: np.ndarray) -> np.ndarray:
        """Cell indices (..., 2) of points (..., 2) (may be outside the grid).

        Points far off the grid (or not finite) get an index just off it, never a wrapped one.
        """
        cells = self._float_cells(xy_m)
        limit = np.array(self.shape, dtype=float)
        return np.clip(np.nan_to_num(cells, nan=-1.0), -1.0, limit).astype(np.int64)

    def _float_cells(self, xy_m: np.ndarray) -> np.ndarray:
        return np.rint(np.asarray(xy_m, dtype=float) / self.resolution_m) + self.half_cells

    def to_xy(self, cells: np.ndarray) -> np.ndarray:
        """Centres (..., 2) of cells (..., 2)."""
        return (np.asarray(cells) - self.half_cells) * self.resolution_m

    def inside(self, xy_m: np.ndarray) -> np.ndarray:
        """Whether points lie on the grid (not: NaN, inf)."""
        cells = self._float_cells(xy_m)
        return (
            (cells[..., 0] >= 0)
            & (cells[..., 0] < self.shape[0])
            & (cells[..., 1] >= 0)
            & (cells[..., 1] < self.shape[1])
        )

    # --- obstacles ---------------------------------------------------------------------------

    def add(self, name: str, shape: Shape) -> None:
        """Add (or replace) a named obstacle."""
        box = self._bounds(shape)
        if name in self._dynamic:
            self.relaxations += 1
            box = _union(box, self._bounds(self._dynamic[name]))
        self._dynamic[name] = shape
        self._changed(box)

    def move(self, name: str, shape: Shape) -> None:
        """Move a named obstacle (its new shape)."""
        if name not in self._dynamic:
            raise KeyError(f"no obstacle named {name!r}; have {sorted(self._dynamic)}")
        self.add(name, shape)

    def remove(self, name: str) -> None:
        """Remove a named obstacle."""
        shape = self._dynamic.pop(name, None)
        if shape is None:
            raise KeyError(f"no obstacle named {name!r}; have {sorted(self._dynamic)}")
        self.relaxations += 1
        self._changed(self._bounds(shape))

    def changed_since(self, version: int) -> tuple[float, float, float, float] | None:
        """The box (x0, y0, x1, y1, metres) outside which nothing changed after ``version``.

        Inflation included: no cell outside it changed occupancy. None if nothing changed.
        """
        if not 0 <= version <= self.version:
            raise ValueError(f"version {version} is not one of this map's (0 to {self.version})")
        boxes = self._changes[version:]
        if not boxes:
            return None
        out = boxes[0]
        for box in boxes[1:]:
            out = _union(out, box)
        return out

    def _changed(self, box: tuple[float, float, float, float]) -> None:
        self._changes.append(box)
        self.version += 1

    def _bounds(self, shape: Shape) -> tuple[float, float, float, float]:
        """A shape's box, grown by the inflation and a cell's rounding."""
        grow = self.margin_m + self.resolution_m
        if isinstance(shape, Circle):
            (x, y), r = shape.centre, shape.radius_m + grow
            return (x - r, y - r, x + r, y + r)
        xs, ys = zip(*shape.vertices, strict=True)
        return (min(xs) - grow, min(ys) - grow, max(xs) + grow, max(ys) + grow)

    @property
    def obstacles(self) -> dict[str, Shape]:
        """The named obstacles now."""
        return dict(self._dynamic)

    # --- the grids ---------------------------------------------------------------------------

    @property
    def occupied(self) -> np.ndarray:
        """(W, H) bool: obstacle cells, inflated by the margin."""
        return self._grids()[0]

    @property
    def distance_m(self) -> np.ndarray:
        """(W, H) distance from each cell's centre to the nearest occupied cell (capped).

        At most ``DISTANCE_CAP_M``.
        """
        return self._grids()[1]

    def occupied_at(self, xy_m: np.ndarray) -> np.ndarray:
        """Whether points (..., 2) are in an obstacle (off the grid counts as one)."""
        cells = self.to_cell(xy_m)
        inside = self.inside(xy_m)
        out = np.ones(cells.shape[:-1], dtype=bool)
        out[inside] = self.occupied[cells[inside][:, 0], cells[inside][:, 1]]
        return out

    def clearance_at(self, xy_m: np.ndarray) -> np.ndarray:
        """Distance (m) from points (..., 2) to the nearest obstacle (0 off the grid)."""
        cells = self.to_cell(xy_m)
        inside = self.inside(xy_m)
        out = np.zeros(cells.shape[:-1])
        out[inside] = self.distance_m[cells[inside][:, 0], cells[inside][:, 1]]
        return out

    def static_distance_at(self, xy_m: np.ndarray) -> np.ndarray:
        """Distance (m) from points (..., 2) to the nearest static obstacle, not inflated.

        The fence, the net, its posts and the fixed obstacles: what the map knows for good (0
        off the grid, past the fence). What the cameras see there is not a new obstacle.
        """
        if self._static_distance is None:
            free = (~self._static).astype(np.uint8)
            self._static_distance = distance_to_zero_px(free) * self.resolution_m
        cells = self.to_cell(xy_m)
        inside = self.inside(xy_m)
        out = np.zeros(cells.shape[:-1])
        out[inside] = self._static_distance[cells[inside][:, 0], cells[inside][:, 1]]
        return out

    def _grids(self) -> tuple[np.ndarray, np.ndarray]:
        """The inflated occupancy and the capped distance, rebuilt where changes reach.

        After a change only a window is rebuilt: the changed box grown by twice the distance
        cap and the margin (what the cells within the cap of the box can see), written back
        over the box grown by the cap (beyond it no capped distance can change).
        """
        if self._cache is None:
            window = (0, self.shape[0], 0, self.shape[1])
            occupied, distance = self._window_grids(window)
            self._cache = (self.version, occupied, distance)
        elif self._cache[0] != self.version:
            version, occupied, distance = self._cache
            occupied, distance = occupied.copy(), distance.copy()  # the last ones stay as they were
            box = self.changed_since(version)
            window = None if box is None else self._window(box, 0.0)
            if window is not None and window[0] < window[1] and window[2] < window[3]:
                reach = 2.0 * DISTANCE_CAP_M + self.margin_m + 2.0 * self.resolution_m
                window = self._window(box, reach)
                new_occupied, new_distance = self._window_grids(window)
                x0, x1, y0, y1 = window
                keep = self._window(box, DISTANCE_CAP_M + self.resolution_m)
                kx0, kx1, ky0, ky1 = keep
                part = (slice(kx0 - x0, kx1 - x0), slice(ky0 - y0, ky1 - y0))
                occupied[kx0:kx1, ky0:ky1] = new_occupied[part]
                distance[kx0:kx1, ky0:ky1] = new_distance[part]
            self._cache = (self.version, occupied, distance)
        return self._cache[1], self._cache[2]

    def _window(self, box: tuple[float, float, float, float], grow_m: float) -> tuple:
        """Cells (x0, x1, y0, y1), end exclusive, of ``box`` grown by ``grow_m``, on the grid."""
        low = np.floor(self._float_cells(np.array(box[:2])) - grow_m / self.resolution_m)
        high = np.ceil(self._float_cells(np.array(box[2:])) + grow_m / self.resolution_m) + 1
        low = np.clip(low, 0, self.shape).astype(int)
        high = np.clip(high, 0, self.shape).astype(int)
        return int(low[0]), int(high[0]), int(low[1]), int(high[1])

    def _window_grids(self, window: tuple) -> tuple[np.ndarray, np.ndarray]:
        """Inflated occupancy and distance (capped at ``DISTANCE_CAP_M``) over a window."""
        x0, x1, y0, y1 = window
        occupied = self._static[x0:x1, y0:y1].copy()
        for shape in self._dynamic.values():
            occupied |= self._shape_cells(shape, window)
        if self.margin_m > 0:
            free = (~occupied).astype(np.uint8)
            occupied = distance_to_zero_px(free) * self.resolution_m <= self.margin_m
        free = (~occupied).astype(np.uint8)
        cap_px = DISTANCE_CAP_M / self.resolution_m + 1.0
        distance = distance_to_zero_px(free, cap_px)
        return occupied, np.minimum(distance * self.resolution_m, DISTANCE_CAP_M)

    def _rasterize(self, shape: Shape) -> np.ndarray:
        """Cells whose centre lies in the shape, over the whole grid."""
        return self._shape_cells(shape, (0, self.shape[0], 0, self.shape[1]))

    def _shape_cells(self, shape: Shape, window: tuple) -> np.ndarray:
        """Cells of a window (x0, x1, y0, y1) whose centre lies in the shape."""
        x0, x1, y0, y1 = window
        if isinstance(shape, Circle):
            return self._disc(shape, window)
        mask = np.zeros((y1 - y0, x1 - x0), dtype=np.uint8)  # OpenCV draws rows = y
        points = self._float_cells(np.array(shape.vertices, dtype=float)) - (x0, y0)
        cv2.fillPoly(mask, [points.astype(np.int32).reshape(-1, 1, 2)], 1)  # not clipped
        return mask.T.astype(bool)

    def _disc(self, circle: Circle, window: tuple) -> np.ndarray:
        """Cells of a window whose centres are within the circle (clipped to the window)."""
        x0, x1, y0, y1 = window
        centre = self._float_cells(np.array(circle.centre))
        radius = circle.radius_m / self.resolution_m
        out = np.zeros((x1 - x0, y1 - y0), dtype=bool)
        low = np.maximum(np.floor(centre - radius), (x0, y0)).astype(np.int64)
        high = np.minimum(np.ceil(centre + radius), (x1 - 1, y1 - 1)).astype(np.int64)
        if (low > high).any():
            return out  # off the window
        ix = np.arange(low[0], high[0] + 1)[:, None]
        iy = np.arange(low[1], high[1] + 1)[None, :]
        out[low[0] - x0 : high[0] + 1 - x0, low[1] - y0 : high[1] + 1 - y0] = (
            ix - centre[0]
        ) ** 2 + (iy - centre[1]) ** 2 <= radius**2
        return out

    def _line_cost(self, falloff_m: float) -> np.ndarray:
        lines = np.ones(self.shape[::-1], dtype=np.uint8)
        for line in self.court.lines:
            a, b = (self.to_cell(np.array(p)) for p in (line.start_m, line.end_m))
            cv2.line(lines, tuple(int(v) for v in a), tuple(int(v) for v in b), 0, 1)
        cap_px = falloff_m / self.resolution_m + 1.0
        distance = distance_to_zero_px(lines, cap_px).T * self.resolution_m
        return np.clip(distance / falloff_m, 0.0, 1.0)
