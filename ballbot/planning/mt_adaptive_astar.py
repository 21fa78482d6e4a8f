"""Lazy MT-Adaptive A* (Koenig, Likhachev and Sun, AAMAS 2007) for a moving goal (§V-A3).

After each search the h-values of the states it expanded become g(goal) - g(s) (eq. 1); when
the goal moves they are corrected by the h-value of the new goal (eq. 2); both lazily, when a
later search first meets a state. From the same start it also goes on from the last search's
tree (fringe retrieval, as G-FRA* does on state lattices: Sun, Yeoh and Koenig, AAMAS 2010):
its closed states' g-values are exact, so a search that wants the goal nearby finishes almost
at once; when edges became dearer, the part of the tree that hangs on them is dropped and its
rim regrown first.

When edges became cheaper (an obstacle removed or moved), the learnt h-values may overestimate.
Two ways are implemented (``after_decrease``): ``"consistency"``, Generalized Adaptive A*'s
consistency procedure (Sun, Koenig and Yeoh, AAMAS 2008: lower h(s) to c(s, s') + h(s') from
the states beside the change, then on through their predecessors, Dijkstra-like, and drop the
old tree, whose g-values are stale), and ``"restart"``, forgetting everything learnt. The
user heuristic is consistent whatever the obstacles (it ignores them), so only learnt states
can need lowering. benchmarks/obstacles.py measures both; docs/obstacles.md says which wins.

Composed over a ``Planner``'s parts (its graph, heuristic and A*), never reaching inside it.
"""

from __future__ import annotations

import heapq
import math
import time

import numpy as np

from ballbot.geometry import Robot
from ballbot.planning.astar import SearchTree, astar
from ballbot.planning.costmap import CostMap
from ballbot.planning.goals import Goal
from ballbot.planning.heuristic import Heuristic
from ballbot.planning.params import PlannerParams
from ballbot.planning.planner import Clock, Planner
from ballbot.planning.primitives import Lattice, Primitive
from ballbot.planning.results import PlanResult, State
from ballbot.planning.tables import TableStore


class AdaptivePlanner:
    """Lazy MT-Adaptive A*: A* that learns from its earlier searches (see the module docstring).

    Call ``plan`` again as the robot moves, the goal moves or obstacles appear; every search
    returns a path as cheap as A* from scratch would. From a new start it searches afresh with
    the learnt h-values; from the same start it also goes on from the last search's tree
    (fringe retrieval), repaired where edges became dearer. Arguments as ``Planner``'s.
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
        after_decrease: str = "restart",
    ) -> None:
        if after_decrease not in ("restart", "consistency"):
            raise ValueError(
                f"after_decrease must be 'restart' or 'consistency', got {after_decrease!r}"
            )
        self.after_decrease = after_decrease
        self.planner = Planner(costmap, lattice, primitives, robot, params, tables, clock)
        self.graph = self.planner.graph
        self.heuristic = self.planner.heuristic
        self._reset()

    @property
    def costmap(self) -> CostMap:
        """The map planned on."""
        return self.graph.costmap

    @property
    def lattice(self) -> Lattice:
        """The lattice planned on."""
        return self.graph.lattice

    def _reset(self) -> None:
        self._counter = 0
        self._search: dict[State, int] = {}
        self._g: dict[State, float] = {}
        self._h: dict[State, float] = {}
        self._pathcost: list[float] = [math.inf]
        self._deltah: list[float] = [0.0]
        self._goals: frozenset | None = None
        self._user_h: Heuristic | None = None  # the last search's user-supplied heuristic
        self._relaxations = self.costmap.relaxations
        self._tree: tuple[State, int, SearchTree] | None = None  # start, map version, tree
        self._version = self.costmap.version  # the map when the last search ran

    def _restore_consistency(self, since: int) -> None:
        """GAA*'s consistency procedure after costs fell (map version ``since`` on).

        Every learnt h-value is first brought up to date (eq. 1 and 2) and stored as of the
        last search, with an infinite g-value, so later searches apply nothing again but a goal
        move. Then each learnt state beside the change whose h exceeds an edge's cost plus its
        successor's h is lowered, and the lowering is carried back through the predecessors
        (only learnt states can need it).
        """
        user_h = self._user_h
        assert user_h is not None
        h = self._h
        for state in list(self._search):
            h[state] = self._learnt_h(state, user_h)
            self._g[state] = math.inf
            self._search[state] = self._counter
        near = self.graph.near_change(since)
        heap: list[tuple[float, State]] = []
        for state in [s for s in h if near(s)]:
            for nxt, _, cost in self.graph.successors(state):
                lowered = cost + h.get(nxt, user_h(nxt))
                if lowered < h[state] - 1e-12:
                    h[state] = lowered
                    heapq.heappush(heap, (lowered, state))
        while heap:
            value, state = heapq.heappop(heap)
            if value > h[state] + 1e-12:
                continue  # superseded
            for angle, index, dx, dy in self.graph.predecessors[state[2]]:
                prev = (state[0] - dx, state[1] - dy, angle)
                if prev in h:
                    lowered = self.graph.edge_cost(prev, index) + value
                    if lowered < h[prev] - 1e-12:
                        h[prev] = lowered
                        heapq.heappush(heap, (lowered, prev))
        self._relaxations = self.costmap.relaxations
        self._tree = None  # its g-values may be too high now

    def _learnt_h(self, state: State, user_h: Heuristic) -> float:
        """The lazy eq. 1 and eq. 2 updates of a state met in an earlier search."""
        seen = self._search.get(state, 0)
        if not seen:
            return user_h(state)
        h = self._h[state]
        if self._g[state] + h < self._pathcost[seen]:  # expanded in search ``seen``
            h = self._pathcost[seen] - self._g[state]  # eq. 1
        h -= self._deltah[self._counter] - self._deltah[seen]  # eq. 2, the goal moved
        return max(h, user_h(state))

    def _initialize(self, state: State, user_h: Heuristic) -> None:
        """Koenig et al.'s InitializeState: the learnt h-value, an infinite g-value."""
        if self._search.get(state, 0) == self._counter:
            return
        self._h[state] = self._learnt_h(state, user_h)
        self._g[state] = math.inf
        self._search[state] = self._counter

    def _refresh(self, state: State, user_h: Heuristic) -> None:
        """``_initialize`` for a state of a reused search tree: new h-value, same g-value."""
        if self._search.get(state, 0) == self._counter:
            return
        self._h[state] = self._learnt_h(state, user_h)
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
            if near(prev) and self.graph.edge_cost(prev, index) > g[state] - g[prev] + 1e-9:
                invalid.add(state)
        stack = list(invalid)
        while stack:
            for child in children.get(stack.pop(), ()):
                if child not in invalid:
                    invalid.add(child)
                    stack.append(child)
        return invalid

    def _repair(self, tree: SearchTree, since: int) -> None:
        """Costs rose since the tree was grown (at map version ``since``): mend it.

        What hangs on an edge that became dearer is dropped and hung again where it can be. A
        state whose path in the tree uses no edge that became dearer keeps its g-value, and it
        is still exact (costs only rose). The others are forgotten, then linked again to their
        best surviving closed predecessor (found by the primitives run backwards), if any: the
        new rim. The surviving open states keep their links, which no lower cost can beat now.
        """
        g, parent, closed = self._g, tree.parent, tree.closed
        dropped = self._hanging_on_dearer_edges(parent, self.graph.near_change(since))
        for state in dropped:
            del parent[state]
            closed.discard(state)
            g[state] = math.inf
        for state in dropped:
            best, link = math.inf, None
            for angle, index, dx, dy in self.graph.predecessors[state[2]]:
                prev = (state[0] - dx, state[1] - dy, angle)
                if prev in closed and g[prev] < best:
                    cost = g[prev] + self.graph.edge_cost(prev, index)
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

    def _reused_tree(self, start: State, user_h: Heuristic) -> SearchTree | None:
        """The last search's tree to go on from, when the start is the same.

        Fringe retrieval (Sun, Yeoh and Koenig 2010): repaired if edges became dearer, its
        open states re-ranked by the new h-values.
        """
        if self._tree is None or self._tree[0] != start:
            return None
        _, version, tree = self._tree
        # The h-values first: eq. 1 needs each state's g-value from the search that learnt it,
        # which the repair may change.
        for state in tree.parent:
            self._refresh(state, user_h)
        if version != self.costmap.version:
            self._repair(tree, version)
        heap = []
        for state in tree.parent:
            g = self._g[state]
            if state not in tree.closed and g < math.inf:
                heap.append((g + self._h[state], -g, state))
        heapq.heapify(heap)
        tree.heap = heap
        return tree

    def plan(self, start_pose: np.ndarray, goal: Goal) -> PlanResult:
        """Plan from the state nearest ``start_pose``, reusing what earlier searches learnt."""
        planner = self.planner
        t0 = planner.clock()
        self.graph.reset_checks()
        if self.costmap.relaxations != self._relaxations:  # costs may have fallen
            if self.after_decrease == "consistency" and self._counter:
                self._restore_consistency(self._version)
            else:
                self._reset()
        start, goals, failure = self.graph.ends(start_pose, goal)
        if failure is not None:
            return planner.failed(failure, t0)
        user_h = self.heuristic.for_goals(goals, start)
        goal_set = frozenset(goals)
        correction = self._deltah[self._counter] + self._goal_moved_by(goal_set)
        self._counter += 1
        self._deltah.append(correction)
        self._pathcost.append(math.inf)
        self._goals = goal_set
        self._user_h = user_h
        search = astar(
            self.graph,
            start,
            goal_set,
            self._h.__getitem__,
            deadline=planner.deadline(t0),
            max_expansions=planner.params.max_expansions,
            g=self._g,
            touch=lambda state: self._initialize(state, user_h),
            tree=self._reused_tree(start, user_h),
        )
        result = planner.result(search, t0)
        self._version = self.costmap.version
        if result.ok:
            self._pathcost[self._counter] = result.path.cost
            self._tree = (start, self.costmap.version, search.tree)
        else:
            self._reset()  # nothing to learn from a failed search
        return result
