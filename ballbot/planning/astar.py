"""A* on the lattice graph (Hart, Nilsson and Raphael 1968), the search both planners run.

Pure: the graph, a start, a goal set and a heuristic in, the goal reached and the search tree
out. The only clock it knows is the ``deadline`` it is handed, asked every 256 expansions; its
budget (``max_expansions``) is counted, the same on every machine.
Ties on f go to the deeper state (larger g), which reaches the goal with fewer expansions on a
lattice's many equal-cost paths.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Callable
from dataclasses import dataclass, field

from ballbot.planning.heuristic import Heuristic
from ballbot.planning.lattice_graph import LatticeGraph
from ballbot.planning.results import State

DEADLINE_EVERY = 256  # expansions between two looks at the deadline


@dataclass(slots=True)
class SearchTree:
    """A search's state, kept to go on from later (fringe retrieval).

    Attributes:
        parent: state -> (parent state, primitive index), None at the root.
        closed: the expanded states (their g-values are exact).
        heap: the open list, (f, -g, state).
    """

    parent: dict[State, tuple[State, int] | None]
    closed: set[State] = field(default_factory=set)
    heap: list[tuple[float, float, State]] = field(default_factory=list)

    def edges_to(self, state: State) -> list[tuple[State, int]]:
        """The (state, primitive index) edges from the root to ``state``, in order."""
        edges = []
        link = self.parent[state]
        while link is not None:
            edges.append(link)
            link = self.parent[link[0]]
        edges.reverse()
        return edges


@dataclass(frozen=True, slots=True)
class Search:
    """How a search ended.

    Attributes:
        goal: the goal state reached (None: none).
        cost: its g-value (inf: none).
        expansions: states expanded.
        generated: successors whose g-value improved.
        timed_out: the budget was spent or the deadline passed first.
        tree: the search tree, to draw the path from or go on from.
    """

    goal: State | None
    cost: float
    expansions: int
    generated: int
    timed_out: bool
    tree: SearchTree


def _new_tree(start: State, g: dict[State, float], h: Heuristic, touch=None) -> SearchTree:
    """A fresh search's tree: the start alone, open, at g = 0."""
    if touch is not None:
        touch(start)
    g[start] = 0.0
    return SearchTree({start: None}, set(), [(h(start), -0.0, start)])


def astar(
    graph: LatticeGraph,
    start: State,
    goals: set[State] | frozenset[State],
    h: Heuristic,
    *,
    deadline: Callable[[], bool],
    max_expansions: int | None = None,
    g: dict[State, float] | None = None,
    touch: Callable[[State], None] | None = None,
    tree: SearchTree | None = None,
) -> Search:
    """A* from ``start`` to any of ``goals``.

    Args:
        graph: the lattice over the map.
        start: the start state.
        goals: the goal states.
        h: a consistent heuristic.
        deadline: True once the search should give up (asked every 256 expansions).
        max_expansions: give up after expanding this many states (None: no budget).
        g: g-values, read and written (missing ones are infinite); a fresh dict by default.
        touch: runs before a state's g- or h-value is first read in this search (the adaptive
            planner's lazy update).
        tree: an earlier search from the same start to go on from: its closed states keep
            their g-values, which are exact, and a goal state among them is a candidate from
            the outset.
    """
    g = {} if g is None else g
    if tree is None:
        tree = _new_tree(start, g, h, touch)
    closed, heap = tree.closed, tree.heap
    done = min(((g[s], s) for s in goals if s in closed), default=(math.inf, None))
    expansions = generated = 0
    while heap:
        if heap[0][0] >= done[0] - 1e-12:  # nothing left open can beat a closed goal
            break
        _, neg_g, state = heapq.heappop(heap)
        gs = -neg_g
        if state in closed or gs > g.get(state, math.inf):
            continue
        if state in goals:
            return Search(state, gs, expansions, generated, False, tree)
        closed.add(state)
        expansions += 1
        if expansions == max_expansions or (expansions % DEADLINE_EVERY == 0 and deadline()):
            return Search(None, math.inf, expansions, generated, True, tree)
        generated += _relax(graph, state, gs, g, h, touch, tree)
    return Search(done[1], done[0], expansions, generated, False, tree)


def _relax(graph: LatticeGraph, state: State, gs: float, g: dict, h, touch, tree) -> int:
    """Push every successor whose g-value ``state`` improves; how many were."""
    improved = 0
    for nxt, index, cost in graph.successors(state):
        if touch is not None:
            touch(nxt)
        ng = gs + cost
        if ng < g.get(nxt, math.inf) - 1e-12:
            g[nxt] = ng
            tree.parent[nxt] = (state, index)
            improved += 1
            heapq.heappush(tree.heap, (ng + h(nxt), -ng, nxt))
    return improved
