"""The state lattice as a graph over a cost map: states, edges, their costs and what is cached.

States are lattice points (ix, iy) with a heading index; edges are the motion primitives
translated there. An edge's cost is its length times the primitive's multiplier, times
``turn_mult`` if it turns and ``reverse_mult`` if it reverses (the paper's straighter, easier
paths, §V-A), times ``1 + line_weight * line_cost`` averaged along it (optional coastal
navigation). An edge is free when the car's footprint swept along it touches no occupied cell;
the swath is checked against the grid only when the edge's start lies within the swath's reach
of an obstacle (the distance transform says so), and each result is cached until the map
changes, and then only where the change can reach. An edge's swath and cost are made once per
primitive (``edge.py``); the goal region's states come from ``goal_region.py``.
"""

from __future__ import annotations

import math

import numpy as np

import ballbot.products as pr
import ballbot.transcendental as tm
from ballbot.config import SettingError
from ballbot.geometry import Robot, ballbot_robot
from ballbot.planning.costmap import CostMap
from ballbot.planning.edge import (
    Edge,
    Move,
    footprint_points,
    make_edge,
    octile_scale,
    refuse_bad_costs,
)
from ballbot.planning.goal_region import empty_region_failure, goal_states, on_map
from ballbot.planning.goals import Goal
from ballbot.planning.params import PlannerParams
from ballbot.planning.primitives import Lattice, Primitive, motion_primitives
from ballbot.planning.results import FailureKind, Path, PlanFailure, State


class LatticeGraph:
    """The lattice's states and edges over a cost map, with the edge costs cached.

    Args:
        costmap: where the car may be (read, never changed).
        lattice: the discretization (its spacing a multiple of the map's).
        primitives: the motion primitives (default: computed for the robot).
        robot: the footprint and the turning radius.
        params: the edge costs' multipliers; whether tight turns are allowed.

    Raises:
        SettingError: the lattice's spacing is not a multiple of the map's (key
            ``lattice.resolution_m``), or primitives turn tighter than the car can
            (key ``allow_tight_turns``).
    """

    def __init__(
        self,
        costmap: CostMap,
        lattice: Lattice | None = None,
        primitives: tuple[Primitive, ...] | None = None,
        robot: Robot | None = None,
        params: PlannerParams | None = None,
    ) -> None:
        self.costmap = costmap
        self.lattice = lattice or Lattice()
        self.robot = robot or ballbot_robot()
        self.params = params or PlannerParams()
        self._ratio = self._grid_ratio()
        prims = motion_primitives(self.lattice) if primitives is None else tuple(primitives)
        self._refuse_tight_turns(prims)
        self._refuse_unusable(prims)
        self.edges: list[list[Edge]] = [[] for _ in range(self.lattice.num_angles)]
        footprint = footprint_points(self.robot, costmap.resolution_m)
        for prim in prims:
            self.edges[prim.start_angle].append(
                make_edge(prim, footprint, costmap.resolution_m, self.robot, self.params)
            )
        half_x, half_y = costmap.court.area_half_extent_m
        self.extent = (
            int(math.floor(half_x / self.lattice.resolution_m)),
            int(math.floor(half_y / self.lattice.resolution_m)),
        )
        if min(self.extent) < 1:
            raise SettingError(
                f"a lattice spacing of {self.lattice.resolution_m:g} m leaves the map "
                f"({2 * half_x:.2f} x {2 * half_y:.2f} m) no lattice point but its centre",
                key="lattice.resolution_m",
            )
        rear, front, half_width = self.robot.footprint_m
        self._circumradius = math.hypot(0.5 * (front - rear), half_width) + costmap.resolution_m
        every = [e for edges in self.edges for e in edges]
        refuse_bad_costs(every)
        self.octile_scale = octile_scale(every)
        self.max_reach_m = max(e.reach_m for e in every)
        # (start angle, end angle, dx, dy, cost) of every edge: what the tables are made of.
        self.moves: tuple[Move, ...] = tuple(
            (e.primitive.start_angle, e.primitive.end_angle, *e.primitive.end_cell, e.cost)
            for e in every
        )
        self.shapes: tuple[np.ndarray, ...] = tuple(e.primitive.poses[:, :2] for e in every)
        # Per end heading: (start heading, primitive index, dx, dy) of the edges that end there.
        self.predecessors: list[list[tuple[int, int, int, int]]] = [
            [] for _ in range(self.lattice.num_angles)
        ]
        for angle, edges in enumerate(self.edges):
            for index, e in enumerate(edges):
                dx, dy = e.primitive.end_cell
                self.predecessors[e.primitive.end_angle].append((angle, index, dx, dy))
        self._edge_cache: dict[tuple[State, int], float] = {}
        self._successors: dict[State, list] = {}
        self._lattice_clearance: list[list[float]] | None = None
        self._cache_version = -1
        self._checks = [0, 0]

    def _grid_ratio(self) -> int:
        ratio = self.lattice.resolution_m / self.costmap.resolution_m
        if abs(ratio - round(ratio)) > 1e-9:
            raise SettingError(
                f"the lattice spacing {self.lattice.resolution_m} m must be a multiple of the "
                f"cost map's {self.costmap.resolution_m} m",
                key="lattice.resolution_m",
            )
        return int(round(ratio))

    def _refuse_tight_turns(self, prims: tuple[Primitive, ...]) -> None:
        limit = 1.0 / self.robot.min_turning_radius_m + 1e-6
        tight = [p for p in prims if np.abs(p.curvature).max(initial=0.0) > limit]
        if tight and not self.params.allow_tight_turns:
            worst = tight[0]
            raise SettingError(
                f"{len(tight)} primitives turn tighter than the car's "
                f"{self.robot.min_turning_radius_m} m (e.g. primID {worst.primitive_id} from angle "
                f"{worst.start_angle})",
                key="allow_tight_turns",
                hint="set allow_tight_turns to plan with them anyway",
            )

    def _refuse_unusable(self, prims: tuple[Primitive, ...]) -> None:
        """A set the search cannot use: empty, off the lattice's angles, or missing a heading."""
        n = self.lattice.num_angles
        if not prims:
            raise SettingError("no motion primitives: the car could not move", key="primitives")
        stray = [p for p in prims if not (0 <= p.start_angle < n and 0 <= p.end_angle < n)]
        if stray:
            p = stray[0]
            raise SettingError(
                f"primID {p.primitive_id} goes from angle {p.start_angle} to {p.end_angle}, "
                f"not angles of the lattice's {n}",
                key="primitives",
            )
        missing = sorted(set(range(n)) - {p.start_angle for p in prims})
        if missing:
            raise SettingError(
                f"no primitive starts at angle(s) {missing} of {n}: the car could not move at "
                "those headings",
                key="primitives",
            )

    # --- what the searches did ---------------------------------------------------------------

    def reset_checks(self) -> None:
        """Zero the edge and swath check counters (at the start of a search)."""
        self._checks = [0, 0]

    @property
    def checks(self) -> tuple[int, int]:
        """(edges costed, swaths looked up in the grid) since ``reset_checks``."""
        return self._checks[0], self._checks[1]

    @property
    def cached_states(self) -> int:
        """How many states' successors are cached now."""
        return len(self._successors)

    def forget_edges(self) -> None:
        """Forget every cached edge (not the map): the next search costs each edge anew."""
        self._cache_version = -1

    # --- edges -------------------------------------------------------------------------------

    def edge_cost(self, state: State, index: int) -> float:
        """Cost of primitive ``index`` of the state's heading from ``state``.

        inf if it is blocked or leaves the lattice.
        """
        self._sync_caches()
        key = (state, index)
        cost = self._edge_cache.get(key)
        if cost is None:
            edge = self.edges[state[2]][index]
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

    def _compute_edge_cost(self, state: State, edge: Edge) -> float:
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
            cost *= 1.0 + self.params.line_weight * self._line_cost(ox, oy, edge)
        return cost

    def _line_cost(self, ox: int, oy: int, edge: Edge) -> float:
        cm = self.costmap
        samples = edge.samples + (ox, oy)
        inside = (
            (samples[:, 0] >= 0)
            & (samples[:, 0] < cm.shape[0])
            & (samples[:, 1] >= 0)
            & (samples[:, 1] < cm.shape[1])
        )
        return float(cm.line_cost[samples[inside, 0], samples[inside, 1]].mean())

    def _clear_of_circles(self, ox: int, oy: int, edge: Edge) -> bool:
        """Whether the footprint's circumscribed circle, all along the edge, is clear."""
        cm = self.costmap
        x0, x1, y0, y1 = edge.centres_box
        if ox + x0 < 0 or oy + y0 < 0 or ox + x1 >= cm.shape[0] or oy + y1 >= cm.shape[1]:
            return False
        return bool(
            cm.distance_m[edge.centres[0] + ox, edge.centres[1] + oy].min() > self._circumradius
        )

    def successors(self, state: State) -> list[tuple[State, int, float]]:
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
        for index, edge in enumerate(self.edges[state[2]]):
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
            near = self.near_change(self._cache_version)
            self._successors = {k: v for k, v in self._successors.items() if not near(k)}
            self._edge_cache = {k: v for k, v in self._edge_cache.items() if not near(k[0])}
        self._lattice_clearance = None
        self._cache_version = cm.version

    def near_change(self, since: int):
        """near(state): whether its edges' costs may have changed after map version ``since``.

        True when the map changed within an edge's reach of the state.
        """
        box = self.costmap.changed_since(since)
        if box is None:
            return lambda state: False
        res = self.lattice.resolution_m
        reach = self.max_reach_m + res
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

    # --- states ------------------------------------------------------------------------------

    def state_free(self, state: State) -> bool:
        """Whether the car's footprint at a lattice state is clear."""
        pose = self.pose_of(state)
        c, s = tm.cos(pose[2]), tm.sin(pose[2])
        points = footprint_points(self.robot, self.costmap.resolution_m)
        world = pr.matmul(points, np.array([[c, s], [-s, c]])) + pose[:2]
        return not self.costmap.occupied_at(world).any()

    def state_of(self, pose: np.ndarray) -> State:
        """The nearest lattice state."""
        ix, iy = self.lattice.cell((float(pose[0]), float(pose[1])))
        return (ix, iy, self.lattice.angle_index(float(pose[2])))

    def pose_of(self, state: State) -> np.ndarray:
        """The pose of a lattice state."""
        res = self.lattice.resolution_m
        return np.array([state[0] * res, state[1] * res, self.lattice.angle(state[2])])

    def goal_states(self, goal: Goal) -> list[State]:
        """Lattice states in the goal region, on the map."""
        return goal_states(goal, self.lattice, self.extent)

    def _outside(self, points: np.ndarray) -> str:
        half_x, half_y = self.costmap.court.area_half_extent_m
        where = ", ".join(f"({x:.6g}, {y:.6g})" for x, y in points[:3])
        more = f" and {len(points) - 3} more" if len(points) > 3 else ""
        return f"{where}{more} outside the map (|x| <= {half_x:.2f} m, |y| <= {half_y:.2f} m)"

    def ends(
        self, start_pose: np.ndarray, goal: Goal
    ) -> tuple[State | None, list[State], PlanFailure | None]:
        """(start state, free goal states, None), or (None, [], why a search cannot start).

        The goal's poses off the map are left out (a ball near the fence is approached from
        the court); the goal is outside the map only when all of them are.

        Raises:
            ValueError: ``start_pose`` is not 3 finite numbers.
        """
        start_pose = np.asarray(start_pose, dtype=float)
        if start_pose.shape != (3,) or not np.isfinite(start_pose).all():
            raise ValueError(f"start_pose must be 3 finite numbers, got {start_pose!r}")
        if not self.costmap.inside(start_pose[:2]):
            message = f"the start {self._outside(start_pose[None, :2])}"
            return None, [], PlanFailure(FailureKind.OUTSIDE_MAP, message)
        inside = on_map(goal, self.costmap.inside(goal.poses[:, :2]))
        if inside is None:
            message = f"the goal {self._outside(goal.poses[:, :2])}"
            return None, [], PlanFailure(FailureKind.OUTSIDE_MAP, message)
        start = self.state_of(start_pose)
        if not self.state_free(start):
            message = (
                f"the car at the start ({start_pose[0]:.2f}, {start_pose[1]:.2f}) overlaps an "
                "obstacle"
            )
            return None, [], PlanFailure(FailureKind.START_OCCUPIED, message)
        region = self.goal_states(inside)
        if not region:
            return None, [], empty_region_failure(inside, self.lattice, self.extent)
        goals = [g for g in region if self.state_free(g)]
        if not goals:
            message = f"every pose of the goal region ({len(region)} states) overlaps an obstacle"
            return None, [], PlanFailure(FailureKind.GOAL_OCCUPIED, message)
        return start, goals, None

    def path(self, edges: list[tuple[State, int]], end: State, cost: float) -> Path:
        """The path along ``edges`` (state, primitive index), in order, ending at ``end``."""
        res = self.lattice.resolution_m
        poses, reverse, curvature = [], [], []
        for (ix, iy, a), index in edges:
            prim = self.edges[a][index].primitive
            shifted = prim.poses + (ix * res, iy * res, 0.0)
            poses.append(shifted if not poses else shifted[1:])
            reverse += [prim.reverse] * (len(prim.poses) - 1)
            curvature.append(prim.curvature)
        if not poses:  # already in the goal
            poses = [self.pose_of(end)[None]]
        poses = np.vstack(poses)
        steps = tm.hypot(*np.diff(poses[:, :2], axis=0).T)
        return Path(
            poses=poses,
            reverse=np.array(reverse, dtype=bool),
            curvature=np.concatenate(curvature) if curvature else np.zeros(0),
            arc_length_m=np.concatenate([[0.0], np.cumsum(steps)]),
            cost=cost,
            primitives=tuple(edges),
        )
