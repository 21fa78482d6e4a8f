"""Replanning when an obstacle goes: A*, Lazy MT-Adaptive A* (restarting or GAA*), a fresh A*.

Part of ``benchmarks/obstacles.py`` (its docstring has the protocol). On the court's cost map
(the robot's, ``CostMap(court)``), a player-sized disc (0.85 m: the layer's narrowest player,
0.3 m, halved, and its 0.7 m safety) stands on the straight way between a start and a goal;
each planner plans round it, the disc is removed (a decrease of edge costs), and it plans again:
the lattice A* the goto uses (its edge cache kept where the change does not reach), Lazy
MT-Adaptive A* forgetting what it learnt (``restart``) and keeping it, made consistent by
Generalized Adaptive A*'s procedure (``gaa``), and A* on a fresh map. Each time is the wall time
of ``plan``, the map's grid rebuild included (the first ``plan`` after a change rebuilds it, on
the robot as here).
"""

from __future__ import annotations

import math
import statistics
import time

import numpy as np

from ballbot.cli.compose import make_planner, shared_tables
from ballbot.planning.costmap import Circle, CostMap
from ballbot.planning.goals import pose_goal
from ballbot.planning.mt_adaptive_astar import AdaptivePlanner

PLAYER_RADIUS_M = 0.85


def timed(f, *args, **kwargs):
    """(f's result, wall ms)."""
    t0 = time.perf_counter()
    out = f(*args, **kwargs)
    return out, 1e3 * (time.perf_counter() - t0)


def replan_pairs(count: int, rng: np.random.Generator, planner) -> list[tuple]:
    """Lattice start/goal pairs 5 to 8 m apart on one half, the goal straight ahead."""
    pairs = []
    while len(pairs) < count:
        half, heading = rng.choice([-1.0, 1.0]), int(rng.integers(8)) * math.pi / 4
        length = rng.uniform(5.0, 8.0)
        start = np.array([half * rng.uniform(2.0, 16.0), rng.uniform(-7.5, 7.5), heading])
        goal = start + [length * math.cos(heading), length * math.sin(heading), 0.0]
        states = [planner.graph.state_of(p) for p in (start, goal)]
        ends = [planner.graph.pose_of(s) for s in states]
        on_half = all(half * p[0] >= 1.5 and abs(p[0]) <= 16.5 and abs(p[1]) <= 7.8 for p in ends)
        if on_half and all(planner.graph.state_free(s) for s in states):
            pairs.append(tuple(ends))
    return pairs


def replan_one(start: np.ndarray, goal_pose: np.ndarray, tables) -> dict:
    """Plan round a player on the way, remove it, replan three ways (ms), and the costs."""
    goal = pose_goal(*goal_pose)
    player = Circle(tuple(float(v) for v in (start[:2] + goal_pose[:2]) / 2), PLAYER_RADIUS_M)
    planners = (
        make_planner(CostMap(), tables=tables),
        AdaptivePlanner(CostMap(), tables=tables, after_decrease="restart"),
        AdaptivePlanner(CostMap(), tables=tables, after_decrease="consistency"),
    )
    around = []
    for planner in planners:
        planner.costmap.add("player", player)
        around.append(planner.plan(start, goal))
        planner.costmap.remove("player")
    again = [timed(planner.plan, start, goal) for planner in planners]
    fresh_planner, init_ms = timed(make_planner, CostMap(), tables=tables)
    fresh, fresh_ms = timed(fresh_planner.plan, start, goal)
    costs = [r.path.cost if r.ok else math.nan for r in (*(a for a, _ in again), fresh)]
    return {
        "start": [round(float(v), 3) for v in start],
        "goal": [round(float(v), 3) for v in goal_pose],
        "planned_round": all(r.ok for r in around),
        "detour_cost_ratio": round(around[0].path.cost / costs[2], 3) if around[0].ok else None,
        "planner_ms": round(again[0][1], 2),
        "adaptive_ms": round(again[1][1], 2),
        "gaa_ms": round(again[2][1], 2),
        "fresh_ms": round(fresh_ms, 2),
        "planner_expansions": again[0][0].stats.expansions,
        "adaptive_expansions": again[1][0].stats.expansions,
        "gaa_expansions": again[2][0].stats.expansions,
        "fresh_planner_init_ms": round(init_ms, 2),
        "same_cost": bool(all(abs(c - costs[-1]) < 1e-6 for c in costs[:-1])),
    }


def costmap_update_ms(rng: np.random.Generator, repeats: int) -> dict[str, float]:
    """Median ms of the map's grids rebuilt (``occupied``) after one add, and after one move."""
    costmap, added, moved = CostMap(), [], []
    costmap.occupied  # noqa: B018 - the static map's grids, before the clock
    for _ in range(repeats):
        xy = rng.uniform((-15.0, -7.0), (15.0, 7.0))
        costmap.add("player", Circle(tuple(xy), PLAYER_RADIUS_M))
        added.append(timed(lambda: costmap.occupied)[1])
        costmap.move("player", Circle(tuple(xy + 0.3), PLAYER_RADIUS_M))
        moved.append(timed(lambda: costmap.occupied)[1])
        costmap.remove("player")
    return {"add": round(statistics.median(added), 2), "move": round(statistics.median(moved), 2)}


def replanning(pairs: int, seed: int) -> dict:
    """The replanning section of the results."""
    rng, tables = np.random.default_rng([seed, 30]), shared_tables()
    runs = [
        replan_one(s, g, tables)
        for s, g in replan_pairs(pairs, rng, make_planner(CostMap(), tables=tables))
    ]
    update = costmap_update_ms(rng, 20)
    return {
        "replan_after_decrease_ms": {
            k: round(statistics.median(r[f"{k}_ms"] for r in runs), 2)
            for k in ("planner", "adaptive", "gaa", "fresh")
        },
        "replan_after_decrease_expansions": {
            k: statistics.median(r[f"{k}_expansions"] for r in runs)
            for k in ("planner", "adaptive", "gaa")
        },
        "fresh_planner_init_ms": round(
            statistics.median(r["fresh_planner_init_ms"] for r in runs), 2
        ),
        "same_cost": all(r["same_cost"] for r in runs),
        "planned_round_every_pair": all(r["planned_round"] for r in runs),
        "costmap_update_ms": update["add"],
        "costmap_move_ms": update["move"],
        "replan_pairs": runs,
    }
