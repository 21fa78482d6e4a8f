"""The lattice planner (paper §V-A): A* on the state lattice over a cost map.

A ``Planner`` is three parts composed: the ``LatticeGraph`` (states, edges, the edge cache),
the ``LatticeHeuristic`` (its tables from the ``TableStore`` passed in) and ``astar``. It checks
the ends, builds h for the goal set, searches under a deadline and turns what the search found
into a ``PlanResult``. ``AdaptivePlanner`` (``mt_adaptive_astar``) runs Lazy MT-Adaptive A*
over the same parts. Time is read from the ``clock`` passed in (for the deadline and the
statistics) and nowhere else.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from ballbot.geometry import Robot
from ballbot.planning.astar import Search, astar
from ballbot.planning.costmap import CostMap
from ballbot.planning.goals import Goal
from ballbot.planning.heuristic import LatticeHeuristic
from ballbot.planning.lattice_graph import LatticeGraph
from ballbot.planning.params import PlannerParams
from ballbot.planning.primitives import Lattice, Primitive
from ballbot.planning.results import FailureKind, PlanFailure, PlanResult, SearchStats
from ballbot.planning.tables import TableStore

Clock = Callable[[], float]


class Planner:
    """A* on the state lattice over a cost map.

    Args:
        costmap: where the car may be (its changes are seen at the next ``plan``).
        lattice: the discretization (its spacing a multiple of the map's).
        primitives: the motion primitives (default: computed for the robot).
        robot: the footprint.
        params: tuning.
        tables: where the heuristic's one-time tables come from (None: computed, kept nowhere;
            pass one ``MemoryTables`` to planners that should share them).
        clock: seconds, monotonic: the deadline and the statistics' times.

    Raises:
        SettingError: primitives the car cannot drive, or a lattice the map cannot hold.
    """

    def __init__(
        self,
        costmap: CostMap,
        lattice: Lattice | None = None,
        primitives: tuple[Primitive, ...] | None = None,
        robot: Robot | None = None,
        params: PlannerParams | None = None,
        tables: TableStore | None = None,
        clock: Clock = time.perf_counter,
    ) -> None:
        self.params = params or PlannerParams()
        self.graph = LatticeGraph(costmap, lattice, primitives, robot, self.params)
        self.heuristic = LatticeHeuristic(self.graph, self.params, tables)
        self.clock = clock

    @property
    def costmap(self) -> CostMap:
        """The map planned on."""
        return self.graph.costmap

    @property
    def lattice(self) -> Lattice:
        """The lattice planned on."""
        return self.graph.lattice

    def plan(self, start_pose: np.ndarray, goal: Goal) -> PlanResult:
        """A* from the lattice state nearest ``start_pose`` to the goal region.

        Raises:
            ValueError: ``start_pose`` is not 3 finite numbers (a goal checks its own).
        """
        t0 = self.clock()
        self.graph.reset_checks()
        start, goals, failure = self.graph.ends(start_pose, goal)
        if failure is not None:
            return self.failed(failure, t0)
        h = self.heuristic.for_goals(goals, start)
        search = astar(
            self.graph,
            start,
            set(goals),
            h,
            deadline=self.deadline(t0),
            max_expansions=self.params.max_expansions,
        )
        return self.result(search, t0)

    def deadline(self, t0: float) -> Callable[[], bool]:
        """Whether ``params.timeout_s`` has passed since ``t0`` (on this planner's clock).

        Never, without a timeout: the expansion budget alone ends the search.
        """
        if self.params.timeout_s is None:
            return lambda: False
        end = t0 + self.params.timeout_s
        return lambda: self.clock() > end

    def failed(self, failure: PlanFailure, t0: float) -> PlanResult:
        """A failure before any search (the ends)."""
        return PlanResult(None, failure, self._stats(0, 0, t0))

    def result(self, search: Search, t0: float) -> PlanResult:
        """What a search started at ``t0`` found, as a path or a typed failure."""
        stats = self._stats(search.expansions, search.generated, t0)
        if search.goal is not None:
            path = self.graph.path(search.tree.edges_to(search.goal), search.goal, search.cost)
            return PlanResult(path, None, stats)
        if search.timed_out:
            budget = self.params.max_expansions
            within = (
                f"{budget} expansions"
                if search.expansions >= budget
                else f"{self.params.timeout_s:g} s ({search.expansions} expansions)"
            )
            failure = PlanFailure(FailureKind.TIMED_OUT, f"no path within {within}")
        else:
            failure = PlanFailure(
                FailureKind.NO_PATH,
                f"no path: the search ran out after {search.expansions} expansions",
            )
        return PlanResult(None, failure, stats)

    def _stats(self, expansions: int, generated: int, t0: float) -> SearchStats:
        edge_checks, swath_checks = self.graph.checks
        return SearchStats(
            expansions=expansions,
            generated=generated,
            edge_checks=edge_checks,
            swath_checks=swath_checks,
            time_s=self.clock() - t0,
        )
