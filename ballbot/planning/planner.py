"""Search on the state lattice: A*, and Lazy MT-Adaptive A* for a moving goal (§V-A3).

States are lattice points (ix, iy) with a heading index; edges are the motion primitives
translated there. An edge's cost is its length times the primitive's multiplier, times
``turn_mult`` if it turns and ``reverse_mult`` if it reverses (the paper's straighter, easier
paths), times ``1 + line_weight * line_cost`` averaged along it (optional coastal navigation).
An edge is free when the car's footprint swept along it touches no occupied cell; the swath is
checked against the grid only when the edge's start lies within the swath's reach of an
obstacle (the distance transform says so), and each result is cached until the map changes.

The heuristic is admissible and consistent: the larger of

- the obstacle-free lattice cost-to-go, exact (value iteration over the primitives, once per
  goal heading, over every offset between two states of the map, or within
  ``heuristic_window_m`` of the goal and capped to stay consistent at the window's edge): what
  Reeds-Shepp distance is to a continuous car, for this lattice and these costs, and
- the shortest distance in the plane around the net, the court's one big obstacle (the Smac
  planners use a 2D Dijkstra over the whole map; on a court the net is all that matters, and
  a closed form costs nothing per state).

``AdaptivePlanner`` is Lazy MT-Adaptive A* (Koenig, Likhachev and Sun, AAMAS 2007): after each
search the h-values of the states it expanded become g(goal) - g(s) (eq. 1); when the goal moves
they are corrected by the h-value of the new goal (eq. 2); both lazily, when a later search
first meets a state. From the same start it also goes on from the last search's tree (fringe
retrieval, as G-FRA* does on state lattices: Sun, Yeoh and Koenig, AAMAS 2010): its closed
states' g-values are exact, so a search that wants the goal nearby finishes almost at once; when
edges became dearer, the part of the tree that hangs on them is dropped and its rim regrown
first. Edge costs may only rise between searches (obstacles added); a removed or moved obstacle
makes it start over.
"""

from __future__ import annotations

import enum
import heapq
import math
import time
from dataclasses import dataclass, field

import numpy as np

from ballbot.geometry import Robot, ballbot_robot
from ballbot.planning.costmap import CostMap
from ballbot.planning.primitives import Lattice, Primitive, motion_primitives, wrap
from ballbot.planning.tables import Crossing, TableStore, cost_to_go_tables, crossing_tables

HEURISTIC_MARGIN_M = 3.0
CAP_SHARE = 0.5  # the table's consistent cap: (1 - share) around-net bound + share exit cost
_TABLES: dict[tuple, np.ndarray] = {}
_CROSSINGS: dict[tuple, dict] = {}
# The bound where no path leads to the goal: more than any path costs, and finite, so that
# the adaptive planner's differences of h-values stay defined.
NO_WAY = 1e9


SQRT2_MINUS_1 = math.sqrt(2.0) - 1.0


def _octile(dx: float, dy: float) -> float:
    """Distance moving along the 8 lattice directions."""
    ax, ay = abs(dx), abs(dy)
    return max(ax, ay) + SQRT2_MINUS_1 * min(ax, ay)


class FailureKind(enum.Enum):
    """Why no path came back."""

    OUTSIDE_MAP = "outside_map"
    START_OCCUPIED = "start_occupied"
    GOAL_OCCUPIED = "goal_occupied"
    NO_PATH = "no_path"
    TIMED_OUT = "timed_out"


@dataclass(frozen=True, slots=True)
class PlanFailure:
    """A typed failure: what went wrong, in words too."""

    kind: FailureKind
    message: str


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


@dataclass(frozen=True, slots=True)
class Path:
    """A planned path.

    Attributes:
        poses: (K, 3) x_m, y_m, theta_rad, every ~2 cm, from the start state to the goal state.
        reverse: (K - 1,) whether each step is driven backwards.
        curvature: (K - 1,) steering curvature of each step (1/m, left positive).
        arc_length_m: (K,) distance along the path.
        cost: the search's cost of the path.
        primitives: the (state, primitive) edges, in order.
    """

    poses: np.ndarray
    reverse: np.ndarray
    curvature: np.ndarray
    arc_length_m: np.ndarray
    cost: float
    primitives: tuple[tuple[tuple[int, int, int], int], ...] = field(repr=False)

    @property
    def length_m(self) -> float:
        """Total arc length."""
        return float(self.arc_length_m[-1])


@dataclass(frozen=True, slots=True)
class SearchStats:
    """What the search did."""

    expansions: int
    generated: int
    edge_checks: int
    swath_checks: int
    time_s: float


@dataclass(frozen=True, slots=True)
class PlanResult:
    """A path and the statistics, or a failure and the statistics."""

    path: Path | None
    failure: PlanFailure | None
    stats: SearchStats

    @property
    def ok(self) -> bool:
        """Whether a path came back."""
        return self.path is not None


@dataclass(frozen=True, slots=True, kw_only=True)
class PlannerParams:
    """Tuning of the search.

    Attributes:
        turn_mult: cost multiplier of a turning primitive.
        reverse_mult: cost multiplier of a reversing one.
        line_weight: weight of the coastal cost (0: off).
        timeout_s: give up after this long.
        heuristic_window_m: half size of the obstacle-free heuristic's table; None (the
            default): the whole map, exact everywhere.
        allow_tight_turns: accept primitives the car cannot drive (turning on the spot, say:
            SBPL's sets for a differential drive), to compare with them.
    """

    turn_mult: float = 1.2
    reverse_mult: float = 2.0
    line_weight: float = 0.0
    timeout_s: float = 2.0
    heuristic_window_m: float | None = None
    allow_tight_turns: bool = False


@dataclass(frozen=True, slots=True)
class _Edge:
    """A primitive, ready for the search: what it covers of the grid, what it costs."""

    primitive: Primitive
    cost: float
    swath: tuple[np.ndarray, np.ndarray]  # x and y fine-grid offsets the footprint covers
    reach_m: float  # farthest swath cell from the start point
    samples: np.ndarray  # (K, 2) fine-grid cell offsets of the poses (for the line cost)
    centres: tuple[np.ndarray, np.ndarray]  # offsets of the footprint's centre along the way
    swath_box: tuple[int, int, int, int] = (0, 0, 0, 0)  # min x, max x, min y, max y offsets
    centres_box: tuple[int, int, int, int] = (0, 0, 0, 0)


def _footprint_points(robot: Robot, step_m: float) -> np.ndarray:
    rear, front, half_width = robot.footprint_m
    xs = np.linspace(rear, front, int(math.ceil((front - rear) / step_m)) + 1)
    ys = np.linspace(-half_width, half_width, int(math.ceil(2 * half_width / step_m)) + 1)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    return np.column_stack([gx.ravel(), gy.ravel()])


class Planner:
    """A* on the state lattice over a cost map.

    Args:
        costmap: where the car may be.
        lattice: the discretization (its spacing a multiple of the map's).
        primitives: the motion primitives (default: computed for the robot).
        robot: the footprint.
        params: tuning.
    """

    def __init__(
        self,
        costmap: CostMap,
        lattice: Lattice | None = None,
        primitives: tuple[Primitive, ...] | None = None,
        robot: Robot | None = None,
        params: PlannerParams | None = None,
        table_store: TableStore | None = None,
    ) -> None:
        self.costmap = costmap
        self.table_store = table_store
        self.lattice = lattice or Lattice()
        self.robot = robot or ballbot_robot()
        self.params = params or PlannerParams()
        ratio = self.lattice.resolution_m / costmap.resolution_m
        if abs(ratio - round(ratio)) > 1e-9:
            raise ValueError(
                f"the lattice spacing {self.lattice.resolution_m} m must be a multiple of the "
                f"cost map's {costmap.resolution_m} m"
            )
        self._ratio = int(round(ratio))
        prims = primitives or motion_primitives(self.lattice)
        limit = 1.0 / self.robot.min_turning_radius_m + 1e-6
        tight = [p for p in prims if np.abs(p.curvature).max(initial=0.0) > limit]
        if tight and not self.params.allow_tight_turns:
            worst = tight[0]
            raise ValueError(
                f"{len(tight)} primitives turn tighter than the car's "
                f"{self.robot.min_turning_radius_m} m (e.g. primID {worst.primitive_id} from angle "
                f"{worst.start_angle}); set allow_tight_turns to plan with them anyway"
            )
        self._edges: list[list[_Edge]] = [[] for _ in range(self.lattice.num_angles)]
        footprint = _footprint_points(self.robot, costmap.resolution_m)
        for prim in prims:
            self._edges[prim.start_angle].append(self._edge(prim, footprint))
        half_x, half_y = costmap.court.area_half_extent_m
        self.extent = (
            int(math.floor(half_x / self.lattice.resolution_m)),
            int(math.floor(half_y / self.lattice.resolution_m)),
        )
        rear, front, half_width = self.robot.footprint_m
        self._circumradius = math.hypot(0.5 * (front - rear), half_width) + costmap.resolution_m
        # The largest k with k * (octile length of the curve) <= cost for every edge: then
        # k * octile distance, even around the net, never overestimates (and is consistent).
        # (A turn on the spot goes nowhere and bounds nothing.)
        travel = [
            (e.cost, sum(_octile(dx, dy) for dx, dy in np.diff(e.primitive.poses[:, :2], axis=0)))
            for edges in self._edges
            for e in edges
        ]
        self._octile_scale = min((c / d for c, d in travel if d > 1e-9), default=0.0)
        self._max_reach = max(e.reach_m for edges in self._edges for e in edges)
        # (start angle, end angle, dx, dy, cost) of every edge: what the tables are made of.
        self._moves = tuple(
            (e.primitive.start_angle, e.primitive.end_angle, *e.primitive.end_cell, e.cost)
            for edges in self._edges
            for e in edges
        )
        # Per end heading: (start heading, primitive index, dx, dy) of the edges that end there.
        self._predecessors: list[list[tuple[int, int, int, int]]] = [
            [] for _ in range(self.lattice.num_angles)
        ]
        for angle, edges in enumerate(self._edges):
            for index, e in enumerate(edges):
                dx, dy = e.primitive.end_cell
                self._predecessors[e.primitive.end_angle].append((angle, index, dx, dy))
        self._edge_cache: dict[tuple[tuple[int, int, int], int], float] = {}
        self._successors: dict[tuple[int, int, int], list] = {}
        self._lattice_clearance: list[list[float]] | None = None
        self._cache_version = -1
        self._tables: dict[int, np.ndarray] = {}
        self._table(0)  # every heading's, once, like the primitives
        self._net = self._crossings()  # once: every search across the net reads them
        self._checks = [0, 0]

    # --- edges -------------------------------------------------------------------------------

    def _edge(self, prim: Primitive, footprint: np.ndarray) -> _Edge:
        res = self.costmap.resolution_m
        points = []
        for x, y, theta in prim.poses:
            c, s = math.cos(theta), math.sin(theta)
            points.append(footprint @ np.array([[c, s], [-s, c]]) + (x, y))
        cells = np.unique(np.rint(np.vstack(points) / res).astype(np.int64), axis=0)
        reach = float(np.hypot(*cells.T).max() * res + res)
        cost = prim.length_m * prim.cost_mult
        if prim.turns:
            cost *= self.params.turn_mult
        if prim.reverse:
            cost *= self.params.reverse_mult
        samples = np.rint(prim.poses[:, :2] / res).astype(np.int64)
        rear, front, _ = self.robot.footprint_m
        middle = 0.5 * (rear + front)
        centres = prim.poses[:, :2] + middle * np.column_stack(
            [np.cos(prim.poses[:, 2]), np.sin(prim.poses[:, 2])]
        )
        centres = np.unique(np.rint(centres / res).astype(np.int64), axis=0)

        def box(offsets: np.ndarray) -> tuple[int, int, int, int]:
            low, high = offsets.min(axis=0), offsets.max(axis=0)
            return (int(low[0]), int(high[0]), int(low[1]), int(high[1]))

        return _Edge(
            prim,
            cost,
            (cells[:, 0].copy(), cells[:, 1].copy()),
            reach,
            samples,
            (centres[:, 0].copy(), centres[:, 1].copy()),
            box(cells),
            box(centres),
        )

    def edge_cost(self, state: tuple[int, int, int], index: int) -> float:
        """Cost of primitive ``index`` of the state's heading from ``state``.

        inf if it is blocked or leaves the lattice.
        """
        self._sync_caches()
        key = (state, index)
        cost = self._edge_cache.get(key)
        if cost is None:
            edge = self._edges[state[2]][index]
            found = self._successors.get(state)
            end_x, end_y = (
                state[0] + edge.primitive.end_cell[0],
                state[1] + edge.primitive.end_cell[1],
            )
            if abs(end_x) > self.extent[0] or abs(end_y) > self.extent[1]:
                cost = math.inf
            elif found is not None:  # its free edges, already costed
                cost = next((c for _, i, c in found if i == index), math.inf)
            else:
                cost = self._compute_edge_cost(state, edge)
            self._edge_cache[key] = cost
        return cost

    def _compute_edge_cost(self, state: tuple[int, int, int], edge: _Edge) -> float:
        cm = self.costmap
        self._checks[0] += 1
        ox = state[0] * self._ratio + cm.half_cells[0]
        oy = state[1] * self._ratio + cm.half_cells[1]
        if cm.distance_m[ox, oy] <= edge.reach_m and not self._clear_of_circles(ox, oy, edge):
            self._checks[1] += 1
            x0, x1, y0, y1 = edge.swath_box
            if (
                ox + x0 < 0
                or oy + y0 < 0
                or ox + x1 >= cm.shape[0]
                or oy + y1 >= cm.shape[1]
                or cm.occupied[edge.swath[0] + ox, edge.swath[1] + oy].any()
            ):
                return math.inf
        cost = edge.cost
        if self.params.line_weight > 0:
            samples = edge.samples + (ox, oy)
            inside = (
                (samples[:, 0] >= 0)
                & (samples[:, 0] < cm.shape[0])
                & (samples[:, 1] >= 0)
                & (samples[:, 1] < cm.shape[1])
            )
            line = cm.line_cost[samples[inside, 0], samples[inside, 1]].mean()
            cost *= 1.0 + self.params.line_weight * float(line)
        return cost

    def _clear_of_circles(self, ox: int, oy: int, edge: _Edge) -> bool:
        """Whether the footprint's circumscribed circle, all along the edge, is clear."""
        cm = self.costmap
        x0, x1, y0, y1 = edge.centres_box
        if ox + x0 < 0 or oy + y0 < 0 or ox + x1 >= cm.shape[0] or oy + y1 >= cm.shape[1]:
            return False
        return bool(
            cm.distance_m[edge.centres[0] + ox, edge.centres[1] + oy].min() > self._circumradius
        )

    def successors(
        self, state: tuple[int, int, int]
    ) -> list[tuple[tuple[int, int, int], int, float]]:
        """(next state, primitive index, cost) of every free edge out of ``state``.

        Cached per state until the map changes. Where the map's clearance at the state exceeds
        an edge's reach, the edge is free without looking further (the common case).
        """
        self._sync_caches()
        found = self._successors.get(state)
        if found is not None:
            return found
        if self._lattice_clearance is None:
            self._lattice_clearance = self._clearance_on_lattice()
        ex, ey = self.extent
        clearance = self._lattice_clearance[state[0] + ex][state[1] + ey]
        found = []
        for index, edge in enumerate(self._edges[state[2]]):
            prim = edge.primitive
            nx, ny = state[0] + prim.end_cell[0], state[1] + prim.end_cell[1]
            if abs(nx) > ex or abs(ny) > ey:
                continue
            if clearance > edge.reach_m and self.params.line_weight == 0:
                self._checks[0] += 1
                cost = edge.cost
            else:
                cost = self.edge_cost(state, index)
            if cost < math.inf:
                found.append(((nx, ny, prim.end_angle), index, cost))
        self._successors[state] = found
        return found

    def _sync_caches(self) -> None:
        """Forget the cached edges the map's changes may touch (all of them after a reset).

        An edge's cost depends only on the cells its swath covers, within ``reach_m`` of its
        start: the edges of states that far from everything that changed keep theirs.
        """
        cm = self.costmap
        if self._cache_version == cm.version:
            return
        if self._cache_version < 0:
            self._edge_cache.clear()
            self._successors.clear()
        else:
            near = self._near_change(self._cache_version)
            self._successors = {k: v for k, v in self._successors.items() if not near(k)}
            self._edge_cache = {k: v for k, v in self._edge_cache.items() if not near(k[0])}
        self._lattice_clearance = None
        self._cache_version = cm.version

    def _near_change(self, since: int):
        """near(state): whether its edges' costs may have changed after version ``since``.

        True when the map changed within an edge's reach of the state.
        """
        box = self.costmap.changed_since(since)
        if box is None:
            return lambda state: False
        res = self.lattice.resolution_m
        reach = self._max_reach + res
        x0, y0 = (box[0] - reach) / res, (box[1] - reach) / res
        x1, y1 = (box[2] + reach) / res, (box[3] + reach) / res
        return lambda state: x0 <= state[0] <= x1 and y0 <= state[1] <= y1

    def _clearance_on_lattice(self) -> list[list[float]]:
        """The map's clearance at every lattice point, as nested lists (fast to index)."""
        ex, ey = self.extent
        cx, cy = self.costmap.half_cells
        r = self._ratio
        grid = self.costmap.distance_m[
            cx - ex * r : cx + ex * r + 1 : r, cy - ey * r : cy + ey * r + 1 : r
        ]
        return grid.tolist()

    def state_free(self, state: tuple[int, int, int]) -> bool:
        """Whether the car's footprint at a lattice state is clear."""
        pose = self.pose_of(state)
        c, s = math.cos(pose[2]), math.sin(pose[2])
        points = _footprint_points(self.robot, self.costmap.resolution_m)
        world = points @ np.array([[c, s], [-s, c]]) + pose[:2]
        return not self.costmap.occupied_at(world).any()

    # --- states ------------------------------------------------------------------------------

    def state_of(self, pose: np.ndarray) -> tuple[int, int, int]:
        """The nearest lattice state."""
        ix, iy = self.lattice.cell((float(pose[0]), float(pose[1])))
        return (ix, iy, self.lattice.angle_index(float(pose[2])))

    def pose_of(self, state: tuple[int, int, int]) -> np.ndarray:
        """The pose of a lattice state."""
        res = self.lattice.resolution_m
        return np.array([state[0] * res, state[1] * res, self.lattice.angle(state[2])])

    def goal_states(self, goal: Goal) -> list[tuple[int, int, int]]:
        """Lattice states in the goal region, on the map."""
        res = self.lattice.resolution_m
        out = []
        reach = int(math.ceil(goal.tolerance_m / res))
        for x, y, theta in goal.poses:
            cx, cy = self.lattice.cell((x, y))
            for ix in range(cx - reach, cx + reach + 1):
                for iy in range(cy - reach, cy + reach + 1):
                    if math.hypot(ix * res - x, iy * res - y) > goal.tolerance_m + 1e-9:
                        continue
                    if abs(ix) > self.extent[0] or abs(iy) > self.extent[1]:
                        continue
                    for a in range(self.lattice.num_angles):
                        if abs(wrap(self.lattice.angle(a) - theta)) <= goal.tolerance_rad + 1e-9:
                            out.append((ix, iy, a))
        return sorted(set(out))

    # --- heuristic ---------------------------------------------------------------------------

    def _window(self) -> tuple[int, int, int]:
        """(inner half width x, inner half width y, margin) of the tables, in cells.

        By default the inner part covers every offset between two states of the map, so no
        search ever leaves it; a ``heuristic_window_m`` makes it a square that size.
        """
        res = self.lattice.resolution_m
        margin = int(math.ceil(HEURISTIC_MARGIN_M / res))
        if self.params.heuristic_window_m is None:
            return 2 * self.extent[0], 2 * self.extent[1], margin
        w = int(math.ceil(self.params.heuristic_window_m / res))
        return w, w, margin

    def _table(self, goal_angle: int) -> np.ndarray:
        """Obstacle-free cost-to-go to (0, 0, goal_angle) within the window and a margin.

        Paths are confined to the table; the margin (3 m, four turning circles) leaves every
        optimal path from the window room, so the window's values are exact. Shared by every
        planner with the same lattice, primitives, costs and window.
        """
        if goal_angle not in self._tables:
            wx, wy, margin = self._window()
            key = (self.lattice, self._moves, wx + margin, wy + margin)
            if key not in _TABLES:
                _TABLES[key] = cost_to_go_tables(
                    self._moves,
                    self.lattice.headings_rad,
                    wx + margin,
                    wy + margin,
                    self.table_store,
                )
            self._tables = dict(enumerate(_TABLES[key]))
        return self._tables[goal_angle]

    def _gate_y(self) -> float:
        """How near the middle the rear axle can cross the net's line (m).

        Beyond a post, as far as the footprint's nearest edge is from the axle, beyond the map's
        margin (less the grid's rounding).
        """
        court = self.costmap.court
        return (
            court.post_y_m
            + court.post_diameter_m / 2
            + self.costmap.margin_m
            + min(-self.robot.footprint_m[0], self.robot.footprint_m[2])
            - 1.5 * self.costmap.resolution_m
        )

    def _crossings(self) -> dict[tuple[int, int, int], Crossing]:
        """The net-crossing tables (``crossing_tables``), shared like the cost-to-go tables."""
        shapes = tuple(e.primitive.poses[:, :2] for edges in self._edges for e in edges)
        gate_y = self._gate_y()
        key = (
            self.lattice,
            self._moves,
            tuple(s.tobytes() for s in shapes),
            self.extent,
            round(gate_y, 9),
        )
        if key not in _CROSSINGS:
            _CROSSINGS[key] = crossing_tables(
                self._moves,
                shapes,
                self.lattice.headings_rad,
                self.extent,
                self.lattice.resolution_m,
                gate_y,
                self.table_store,
            )
        return _CROSSINGS[key]

    def _around_net(self, goals: list[tuple[int, int, int]]) -> np.ndarray:
        """A lower bound on the cost to the goal set around the net, at every lattice point.

        Octile distance (8-direction lattice motion) times ``_octile_scale`` bounds every
        edge's cost, so it bounds any path's. The net (with its posts, as far as the rear axle
        can never come) is a segment on x = 0: a path to the other side crosses x = 0 beyond
        one of its ends, and octile distance is a norm, so the cheapest crossing is the end, or
        anywhere if the straight line already passes outside the net. Measured to the goal
        set's centre, less its radius. Players are left out, which only lowers it.

        Returns:
            (2ex+1, 2ey+1): the bound at lattice point (ix, iy) at [ix + ex, iy + ey].
        """
        y_end = self._gate_y()
        points = np.array([self.pose_of(g)[:2] for g in goals])
        cx, cy = points.mean(axis=0)
        radius = max(_octile(px - cx, py - cy) for px, py in points)
        ex, ey = self.extent
        res = self.lattice.resolution_m
        x, y = np.meshgrid(
            np.arange(-ex, ex + 1) * res, np.arange(-ey, ey + 1) * res, indexing="ij"
        )

        def octile(dx: np.ndarray, dy: np.ndarray) -> np.ndarray:
            ax, ay = np.abs(dx), np.abs(dy)
            return np.maximum(ax, ay) + SQRT2_MINUS_1 * np.minimum(ax, ay)

        d = octile(x - cx, y - cy)
        across = ((x > 0) != (cx > 0)) & (x != cx)
        with np.errstate(divide="ignore", invalid="ignore"):
            crossing = y + x / (x - cx) * (cy - y)
        blocked = across & (np.abs(crossing) < y_end)
        round_post = np.minimum(*(octile(x, y - e) + _octile(cx, cy - e) for e in (y_end, -y_end)))
        d = np.where(blocked, round_post, d)
        return self._octile_scale * np.maximum(0.0, d - radius)

    def heuristic(
        self, goals: list[tuple[int, int, int]], start: tuple[int, int, int] | None = None
    ):
        """h(state) for a goal set: consistent and admissible (see the module docstring).

        The bound through the net's gates is built only when ``start`` (if given) is on the
        other side of the net from the goal: a search on one side seldom needs it.
        """
        far = self._around_net(goals)
        res = self.lattice.resolution_m
        wx, wy, m = self._window()
        ex, ey = self.extent
        # The tables' minimum over the goals, where every goal's window covers (0 elsewhere),
        # over the map's states.
        xs = np.array([g[0] for g in goals])
        ys = np.array([g[1] for g in goals])
        x0, x1 = max(int(xs.max()) - wx, -ex), min(int(xs.min()) + wx, ex)
        y0, y1 = max(int(ys.max()) - wy, -ey), min(int(ys.min()) + wy, ey)
        n = self.lattice.num_angles
        combined = np.full((max(0, x1 - x0 + 1), max(0, y1 - y0 + 1), n), math.inf)
        for gx, gy, ga in goals:
            table = self._table(ga)
            ox, oy = x0 - gx + wx + m, y0 - gy + wy + m
            view = table[ox : ox + combined.shape[0], oy : oy + combined.shape[1]]
            np.minimum(combined, view, out=combined)
        nx, ny = combined.shape[:2]
        covers = x0 == -ex and x1 == ex and y0 == -ey and y1 == ey
        if covers:
            np.maximum(combined, far[:, :, None], out=combined)
            through = self._through_gates(goals, start, combined, None)
            if through is not None:
                np.maximum(combined, through, out=combined)
            value = combined.item  # a Python float, without copying the table into lists

            def h_whole(state: tuple[int, int, int]) -> float:
                return value(state[0] + ex, state[1] + ey, state[2])

            return h_whole

        # A table that ends inside the map would not be consistent at its edge: capped there
        # so that it falls to the around-net bound's share no faster than an edge costs.
        exit_cost = self._octile_scale * res
        far_value, near_value = far.item, combined.item

        def h_window(state: tuple[int, int, int]) -> float:
            dx, dy = state[0] - x0, state[1] - y0
            near = 0.0
            bound = far_value(state[0] + ex, state[1] + ey)
            if 0 <= dx < nx and 0 <= dy < ny:
                leave = exit_cost * (min(dx, nx - 1 - dx, dy, ny - 1 - dy) + 1)
                cap = (1.0 - CAP_SHARE) * bound + CAP_SHARE * leave
                near = min(near_value(dx, dy, state[2]), cap)
            return max(near, bound)

        through = self._through_gates(goals, start, None, h_window)
        if through is None:
            return h_window
        through_value = through.item
        return lambda state: max(
            h_window(state), through_value(state[0] + ex, state[1] + ey, state[2])
        )

    def _through_gates(self, goals: list, start, table: np.ndarray | None, h):
        """The net-crossing bound over the map's states, for a goal set on one side of the net.

        min over the gates of (cost to pass the gate + the least cost-to-go from the gate's
        ends), from ``table`` (the cost-to-go over the map) or else from ``h``; 0 on the goal's
        side, ``NO_WAY`` where no gate can be reached. None when the goal set straddles x = 0 or
        ``start`` is on its side.
        """
        if all(g[0] >= 0 for g in goals):
            side = 1
        elif all(g[0] <= 0 for g in goals):
            side = -1
        else:
            return None
        if start is not None and start[0] * side >= 0:
            return None
        ex, ey = self.extent
        bound = np.zeros((2 * ex + 1, 2 * ey + 1, self.lattice.num_angles))
        start_side = slice(0, ex) if side == 1 else slice(ex + 1, None)
        part = np.full_like(bound[start_side], np.inf)
        for (from_side, _, _), crossing in self._net.items():
            if from_side != side:
                continue
            xs, ys, angles = crossing.ends
            if table is not None:
                beyond = float(table[xs + ex, ys + ey, angles].min())
            else:
                beyond = min(
                    h(end) for end in zip(xs.tolist(), ys.tolist(), angles.tolist(), strict=True)
                )
            np.minimum(part, crossing.to_gate[start_side] + beyond, out=part)
        part[np.isinf(part)] = NO_WAY
        bound[start_side] = part
        return bound

    # --- search ------------------------------------------------------------------------------

    def _check_ends(
        self, start_pose: np.ndarray, goal: Goal
    ) -> tuple[tuple[int, int, int] | None, list[tuple[int, int, int]], PlanFailure | None]:
        start_pose = np.asarray(start_pose, dtype=float)
        outside = [p for p in [start_pose, *goal.poses] if not self.costmap.inside(np.array(p[:2]))]
        if outside:
            where = ", ".join(f"({p[0]:.2f}, {p[1]:.2f})" for p in outside)
            return None, [], PlanFailure(FailureKind.OUTSIDE_MAP, f"{where} is outside the map")
        start = self.state_of(start_pose)
        if not self.state_free(start):
            return (
                None,
                [],
                PlanFailure(
                    FailureKind.START_OCCUPIED,
                    f"the car at the start ({start_pose[0]:.2f}, {start_pose[1]:.2f}) overlaps an "
                    "obstacle",
                ),
            )
        goals = [g for g in self.goal_states(goal) if self.state_free(g)]
        if not goals:
            return (
                None,
                [],
                PlanFailure(
                    FailureKind.GOAL_OCCUPIED, "every pose of the goal region overlaps an obstacle"
                ),
            )
        return start, goals, None

    def plan(self, start_pose: np.ndarray, goal: Goal) -> PlanResult:
        """A* from the lattice state nearest ``start_pose`` to the goal region."""
        t0 = time.perf_counter()
        self._checks = [0, 0]
        start, goals, failure = self._check_ends(start_pose, goal)
        if failure is not None:
            return PlanResult(None, failure, self._stats(0, 0, t0))
        h = self.heuristic(goals, start)
        return self._astar(start, set(goals), t0, {}, h)

    def _astar(self, start, goals, t0: float, g: dict, h, touch=None, tree=None) -> PlanResult:
        """A* (ties: the deeper state first) with g-values in ``g`` and h-values from ``h``.

        ``touch(state)`` runs before a state's g- or h-value is first read in this search (the
        adaptive planner's lazy update); g-values missing from ``g`` are infinite. ``tree``
        (parent, closed, open heap) continues an earlier search from the same start: closed
        states keep their g-values, which are exact, and a goal state among them is a
        candidate from the outset.
        """
        if tree is None:
            tree = self._root(start, g, h, touch)
        parent, closed, heap = tree
        self._last_tree = (parent, closed)
        done = min(((g[s], s) for s in goals if s in closed), default=(math.inf, None))
        expansions = generated = 0
        deadline = t0 + self.params.timeout_s
        while heap:
            if heap[0][0] >= done[0] - 1e-12:  # nothing left open can beat a closed goal
                break
            _, neg_g, state = heapq.heappop(heap)
            gs = -neg_g
            if state in closed or gs > g.get(state, math.inf):
                continue
            if state in goals:
                path = self._path(state, parent, gs)
                return PlanResult(path, None, self._stats(expansions, generated, t0))
            closed.add(state)
            expansions += 1
            if expansions % 256 == 0 and time.perf_counter() > deadline:
                failure = PlanFailure(
                    FailureKind.TIMED_OUT,
                    f"no path within {self.params.timeout_s:g} s ({expansions} expansions)",
                )
                return PlanResult(None, failure, self._stats(expansions, generated, t0))
            generated += self._relax(state, gs, g, h, touch, parent, heap)
        if done[1] is not None:
            path = self._path(done[1], parent, done[0])
            return PlanResult(path, None, self._stats(expansions, generated, t0))
        failure = PlanFailure(
            FailureKind.NO_PATH, f"no path: the search ran out after {expansions} expansions"
        )
        return PlanResult(None, failure, self._stats(expansions, generated, t0))

    def _relax(self, state, gs: float, g: dict, h, touch, parent: dict, heap: list) -> int:
        """Push every successor whose g-value ``state`` improves; how many were."""
        improved = 0
        for nxt, index, cost in self.successors(state):
            if touch is not None:
                touch(nxt)
            ng = gs + cost
            if ng < g.get(nxt, math.inf) - 1e-12:
                g[nxt] = ng
                parent[nxt] = (state, index)
                improved += 1
                heapq.heappush(heap, (ng + h(nxt), -ng, nxt))
        return improved

    @staticmethod
    def _root(start, g: dict, h, touch) -> tuple[dict, set, list]:
        """A new search's (parent, closed, open heap)."""
        if touch is not None:
            touch(start)
        g[start] = 0.0
        return {start: None}, set(), [(h(start), -0.0, start)]

    def _stats(self, expansions: int, generated: int, t0: float) -> SearchStats:
        return SearchStats(
            expansions=expansions,
            generated=generated,
            edge_checks=self._checks[0],
            swath_checks=self._checks[1],
            time_s=time.perf_counter() - t0,
        )

    def _path(self, state, parent, cost: float) -> Path:
        edges = []
        while parent[state] is not None:
            prev, index = parent[state]
            edges.append((prev, index))
            state = prev
        edges.reverse()
        res = self.lattice.resolution_m
        poses, reverse, curvature = [], [], []
        for (ix, iy, a), index in edges:
            prim = self._edges[a][index].primitive
            shifted = prim.poses + (ix * res, iy * res, 0.0)
            poses.append(shifted if not poses else shifted[1:])
            reverse += [prim.reverse] * (len(prim.poses) - 1)
            curvature.append(prim.curvature)
        if not poses:  # already in the goal
            poses = [self.pose_of(state)[None]]
        poses = np.vstack(poses)
        steps = np.hypot(*np.diff(poses[:, :2], axis=0).T)
        return Path(
            poses=poses,
            reverse=np.array(reverse, dtype=bool),
            curvature=np.concatenate(curvature) if curvature else np.zeros(0),
            arc_length_m=np.concatenate([[0.0], np.cumsum(steps)]),
            cost=cost,
            primitives=tuple(edges),
        )


class AdaptivePlanner(Planner):
    """Lazy MT-Adaptive A*: A* that learns from its earlier searches (see the module docstring).

    Call ``plan`` again as the robot moves, the goal moves or obstacles appear; every search
    returns a path as cheap as A* from scratch would. From a new start it searches afresh with
    the learnt h-values; from the same start it also goes on from the last search's tree
    (fringe retrieval), repaired where edges became dearer.
    """

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self._reset()

    def _reset(self) -> None:
        self._counter = 0
        self._search: dict[tuple[int, int, int], int] = {}
        self._g: dict[tuple[int, int, int], float] = {}
        self._h: dict[tuple[int, int, int], float] = {}
        self._pathcost: list[float] = [math.inf]
        self._deltah: list[float] = [0.0]
        self._goals: frozenset | None = None
        self._user_h = None  # the last search's user-supplied heuristic
        self._relaxations = self.costmap.relaxations
        self._tree = None  # (start, map version, parent, closed) of the last search

    def _initialize(self, state, user_h) -> None:
        """Koenig et al.'s InitializeState: the lazy eq. 1 and eq. 2 updates."""
        seen = self._search.get(state, 0)
        if seen == self._counter:
            return
        if seen:
            h = self._h[state]
            if self._g[state] + h < self._pathcost[seen]:  # expanded in search ``seen``
                h = self._pathcost[seen] - self._g[state]  # eq. 1
            h -= self._deltah[self._counter] - self._deltah[seen]  # eq. 2, the goal moved
            self._h[state] = max(h, user_h(state))
        else:
            self._h[state] = user_h(state)
        self._g[state] = math.inf
        self._search[state] = self._counter

    def _refresh(self, state, user_h) -> None:
        """``_initialize`` for a state of a reused search tree: new h-value, same g-value."""
        seen = self._search.get(state, 0)
        if seen == self._counter:
            return
        if seen:
            h = self._h[state]
            if self._g[state] + h < self._pathcost[seen]:
                h = self._pathcost[seen] - self._g[state]
            h -= self._deltah[self._counter] - self._deltah[seen]
            self._h[state] = max(h, user_h(state))
        else:
            self._h[state] = user_h(state)
        self._search[state] = self._counter

    def _hanging_on_dearer_edges(self, parent: dict, near) -> set:
        """The tree's states whose path from the start uses an edge that became dearer.

        ``near(state)``: whether the map changed within an edge's reach of it (elsewhere no
        edge's cost can have changed).
        """
        g = self._g
        children: dict = {}
        invalid = set()
        for state, link in parent.items():
            if link is None:
                continue
            prev, index = link
            children.setdefault(prev, []).append(state)
            if near(prev) and self.edge_cost(prev, index) > g[state] - g[prev] + 1e-9:
                invalid.add(state)
        stack = list(invalid)
        while stack:
            for child in children.get(stack.pop(), ()):
                if child not in invalid:
                    invalid.add(child)
                    stack.append(child)
        return invalid

    def _repair(self, parent: dict, closed: set, since: int) -> None:
        """Costs rose since the tree was grown (at map version ``since``): mend it.

        What hangs on an edge that became dearer is dropped and hung again where it can be. A
        state whose path in the tree uses no edge that became dearer keeps its g-value, and it
        is still exact (costs only rose). The others are forgotten, then linked again to their
        best surviving closed predecessor (found by the primitives run backwards), if any: the
        new rim. The surviving open states keep their links, which no lower cost can beat now.
        """
        g = self._g
        near = self._near_change(since)
        dropped = self._hanging_on_dearer_edges(parent, near)
        for state in dropped:
            del parent[state]
            closed.discard(state)
            g[state] = math.inf
        for state in dropped:
            best, link = math.inf, None
            for angle, index, dx, dy in self._predecessors[state[2]]:
                prev = (state[0] - dx, state[1] - dy, angle)
                if prev in closed and g[prev] < best:
                    cost = g[prev] + self.edge_cost(prev, index)
                    if cost < best - 1e-12:
                        best, link = cost, (prev, index)
            if link is not None:
                g[state] = best
                parent[state] = link

    def _goal_moved_by(self, goal_set: frozenset) -> float:
        """Eq. 2's h(s'): the largest old h-value of a new goal state (0 if the goal stayed)."""
        if not self._counter or self._goals is None or goal_set == self._goals:
            return 0.0
        moved = 0.0
        for g in goal_set:
            self._initialize(g, self._user_h)  # h as the old goal's search saw it
            h = self._h[g]
            if self._g[g] + h < self._pathcost[self._counter]:
                h = self._pathcost[self._counter] - self._g[g]  # eq. 1, stored
                self._h[g] = h
            moved = max(moved, h)
        return moved

    def _reused_tree(self, start, user_h) -> tuple[dict, set, list] | None:
        """The last search's tree to go on from, when the start is the same.

        Fringe retrieval (Sun, Yeoh and Koenig 2010): repaired if edges became dearer, its
        open states re-ranked by the new h-values.
        """
        if self._tree is None or self._tree[0] != start:
            return None
        _, version, parent, closed = self._tree
        # The h-values first: eq. 1 needs each state's g-value from the search that learnt it,
        # which the repair may change.
        for state in parent:
            self._refresh(state, user_h)
        if version != self.costmap.version:
            self._repair(parent, closed, version)
        heap = []
        for state in parent:
            g = self._g[state]
            if state not in closed and g < math.inf:
                heap.append((g + self._h[state], -g, state))
        heapq.heapify(heap)
        return parent, closed, heap

    def plan(self, start_pose: np.ndarray, goal: Goal) -> PlanResult:
        """Plan from the state nearest ``start_pose``, reusing what earlier searches learnt."""
        t0 = time.perf_counter()
        self._checks = [0, 0]
        if self.costmap.relaxations != self._relaxations:
            self._reset()  # an obstacle moved or went: costs may have fallen, h may overestimate
        start, goals, failure = self._check_ends(start_pose, goal)
        if failure is not None:
            return PlanResult(None, failure, self._stats(0, 0, t0))
        user_h = self.heuristic(goals, start)
        goal_set = frozenset(goals)
        correction = self._deltah[self._counter] + self._goal_moved_by(goal_set)
        self._counter += 1
        self._deltah.append(correction)
        self._pathcost.append(math.inf)
        self._goals = goal_set
        self._user_h = user_h
        tree = self._reused_tree(start, user_h)
        result = self._astar(
            start,
            goal_set,
            t0,
            self._g,
            self._h.__getitem__,
            touch=lambda state: self._initialize(state, user_h),
            tree=tree,
        )
        if result.ok:
            self._pathcost[self._counter] = result.path.cost
            self._tree = (start, self.costmap.version, *self._last_tree)
        else:
            self._reset()  # nothing to learn from a failed search
        return result
