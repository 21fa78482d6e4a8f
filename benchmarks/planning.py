"""The state-lattice planner: the paper's Fig. 8 cases, random pairs, replanning, path length.

    python benchmarks/planning.py --json out/bench/planning.json [--quick]

One process, one core. The cost map is built and its distance transform computed before the
clock starts (a map change costs that again: reported as ``map_update_ms``), and the planner's
one-time tables (primitives, obstacle-free cost-to-go) likewise (``planner_init_s``). Then:

- Fig. 8 (a, b, c; ``ballbot/planning/problems.py``): median wall time of ``--repeats`` A*
  searches from a cold edge cache, and expansions;
- ``--pairs`` seeded random start/goal poses over the court and run-off, the net in place:
  median time and expansions of A* (Lazy MT-Adaptive A*'s first search is the same search);
- replanning from the same start, for each pair: the goal moves 0.3 m, and, separately, a
  player (0.35 m) steps onto the middle of the path; the adaptive planner (Lazy MT-Adaptive A*
  going on from its last search tree) against A* from scratch: expansion ratio and times
  ([adaptive, scratch] ms), medians, with the same path cost;
- length against the Reeds-Shepp shortest path (rsplan, length_tolerance=0: a lower bound
  without obstacles) on pairs on one side of the net, start and goal on lattice states;
- every path checked: curvature within the car's 0.7 m, footprint clear of the map (brute
  force, finer than the planner's swaths), ends in the goal region;
- the 16-heading option (not with ``--quick``): its one-time set-up, the Fig. 8 cases (time,
  expansions, path cost against the 8-heading path's) and the length against Reeds-Shepp on
  the same one-side pairs, under ``sixteen_headings``.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np
from report import print_table, write_json

from ballbot.geometry import ballbot_robot
from ballbot.planning.costmap import Circle, CostMap
from ballbot.planning.goals import Goal, pose_goal
from ballbot.planning.mt_adaptive_astar import AdaptivePlanner
from ballbot.planning.planner import Planner
from ballbot.planning.primitives import Lattice
from ballbot.planning.problems import FIG8, fig8_problems
from ballbot.planning.tables import MemoryTables

ROBOT = ballbot_robot()
TABLES = MemoryTables()  # the heuristic's tables, computed once, shared by every planner
TIMES: dict[str, list[tuple[float, float]]] = {"goal": [], "player": []}  # (adaptive, scratch)
COSTS: dict[str, float] = {}  # the 8-heading Fig. 8 paths' costs
PAPER = {"a": (104, 0.48), "b": (179, 0.99), "c": (608, 4.4)}
TARGETS = {
    "fig8a_ms": ("<=", 50.0),
    "fig8b_ms": ("<=", 50.0),
    "fig8c_ms": ("<=", 50.0),
    "fig8a_expansions": ("<=", 104),
    "fig8b_expansions": ("<=", 179),
    "fig8c_expansions": ("<=", 608),
    "replan_expansion_ratio": ("<=", 0.3),
    "length_ratio_vs_reeds_shepp": ("<=", 1.15),
    "all_paths_feasible": ("==", True),
}


def feasible(costmap: CostMap, path, goal: Goal) -> bool:
    """Curvature, collisions (footprint sampled every 6 mm) and the goal, checked afresh."""
    if np.abs(path.curvature).max(initial=0.0) > 1.0 / ROBOT.min_turning_radius_m + 1e-9:
        return False
    rear, front, half = ROBOT.footprint_m
    step = costmap.resolution_m / 4
    body = np.array(
        [
            (x, y)
            for x in np.arange(rear, front + 1e-9, step)
            for y in np.arange(-half, half + 1e-9, step)
        ]
    )
    for x, y, theta in path.poses[::2]:
        c, s = math.cos(theta), math.sin(theta)
        if costmap.occupied_at(body @ np.array([[c, s], [-s, c]]) + (x, y)).any():
            return False
    end = path.poses[-1]
    return min(float(np.hypot(*(end[:2] - g[:2]))) for g in goal.poses) <= goal.tolerance_m + 1e-9


def cold(planner: Planner) -> None:
    """Forget the cached edges (not the map): the next search checks every edge anew."""
    planner.graph.forget_edges()


def random_pairs(planner: Planner, count: int, rng: np.random.Generator):
    """Free lattice-state start/goal pairs at least 3 m apart, anywhere in the fenced area."""
    half_x, half_y = planner.costmap.court.area_half_extent_m
    pairs = []
    while len(pairs) < count:
        poses = rng.uniform(
            [-half_x + 1, -half_y + 1, -math.pi], [half_x - 1, half_y - 1, math.pi], (2, 3)
        )
        states = [planner.graph.state_of(p) for p in poses]
        if not all(planner.graph.state_free(s) for s in states):
            continue
        start, goal = (planner.graph.pose_of(s) for s in states)
        if np.hypot(*(start[:2] - goal[:2])) >= 3.0:
            pairs.append((start, goal))
    return pairs


def reeds_shepp_length(start: np.ndarray, goal: np.ndarray) -> float:
    import rsplan  # noqa: PLC0415 - the benchmark's reference only (dev extra)

    return float(
        rsplan.path(
            tuple(start), tuple(goal), ROBOT.min_turning_radius_m, 0.0, 0.05, 0.0
        ).total_length
    )


def timed_plan(planner: Planner, start: np.ndarray, goal: Goal, repeats: int):
    """(median ms of ``repeats`` cold searches, the last result); the search must succeed."""
    times, result = [], None
    for _ in range(repeats):
        cold(planner)
        result = planner.plan(start, goal)
        times.append(result.stats.time_s)
    assert result is not None and result.ok, result.failure
    return round(1e3 * statistics.median(times), 2), result


def fig8(planner: Planner, repeats: int, results: dict) -> bool:
    """The three Fig. 8 cases into ``results``; whether every path was feasible."""
    ok = True
    for name, (start, goal) in FIG8.items():
        ms, result = timed_plan(planner, start, goal, repeats)
        ok &= feasible(planner.costmap, result.path, goal)
        results[f"fig8{name}_ms"] = ms
        results[f"fig8{name}_expansions"] = result.stats.expansions
        results[f"fig8{name}_length_m"] = round(result.path.length_m, 3)
        COSTS[name] = result.path.cost
        print(f"fig8 {name}: {ms} ms", file=sys.stderr, flush=True)
    return ok


def sixteen_headings(costmap: CostMap, repeats: int, one_side: list, eight: dict) -> dict:
    """The 16-heading option on the Fig. 8 cases and the one-side pairs."""
    clock = time.perf_counter()
    planner = Planner(costmap, Lattice(num_angles=16), tables=TABLES)
    out: dict = {"planner_init_s": round(time.perf_counter() - clock, 3)}
    feasible_all = True
    for name, (start, goal) in fig8_problems(planner.lattice).items():
        ms, result = timed_plan(planner, start, goal, repeats)
        feasible_all &= feasible(costmap, result.path, goal)
        out[f"fig8{name}_ms"] = ms
        out[f"fig8{name}_expansions"] = result.stats.expansions
        out[f"fig8{name}_cost_over_8_headings"] = round(result.path.cost / eight[name], 3)
    lengths = []
    for start, goal_pose in one_side:
        goal = pose_goal(*goal_pose)
        result = planner.plan(start, goal)
        if result.ok:
            feasible_all &= feasible(costmap, result.path, goal)
            lengths.append(result.path.length_m / reeds_shepp_length(start, goal_pose))
    out["length_ratio_vs_reeds_shepp"] = round(statistics.median(lengths), 3) if lengths else None
    out["all_paths_feasible"] = bool(feasible_all)
    print("16 headings done", file=sys.stderr, flush=True)
    return out


def replan(start: np.ndarray, goal_pose: np.ndarray, kind: str, rng) -> tuple[float, bool, bool]:
    """(MT-Adaptive / scratch expansions, same cost, feasible) after the change ``kind``."""
    own = CostMap()
    adaptive, scratch = AdaptivePlanner(own, tables=TABLES), Planner(own, tables=TABLES)
    goal = pose_goal(*goal_pose)
    base = adaptive.plan(start, goal)
    if not base.ok:
        return math.nan, True, True
    if kind == "goal":  # the ball estimate moves 0.3 m
        angle = rng.uniform(-math.pi, math.pi)
        goal = pose_goal(*(goal_pose + (0.3 * math.cos(angle), 0.3 * math.sin(angle), 0.0)))
    else:  # a player steps onto the middle of the path
        x, y, _ = base.path.poses[len(base.path.poses) // 2]
        own.add("player", Circle((float(x), float(y)), 0.35))
        own.distance_m  # noqa: B018 - the map's update is measured apart (map_update_ms)
    mine, theirs = adaptive.plan(start, goal), scratch.plan(start, goal)
    if not (mine.ok and theirs.ok):
        return math.nan, True, True
    same = abs(mine.path.cost - theirs.path.cost) < 1e-6
    ratio = mine.stats.expansions / max(theirs.stats.expansions, 1)
    TIMES[kind].append((mine.stats.time_s, theirs.stats.time_s))
    return ratio, same, feasible(own, mine.path, goal)


def main(argv: list[str] | None = None) -> int:
    """Run, print the table, write JSON."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", type=Path, required=True, help="write results here")
    parser.add_argument("--quick", action="store_true", help="12 pairs, 3 repeats")
    parser.add_argument("--pairs", type=int, default=None, help="random pairs (60)")
    parser.add_argument("--repeats", type=int, default=None, help="timed runs per Fig. 8 case (7)")
    parser.add_argument("--seed", type=int, default=2026)
    parser.add_argument("--png", type=Path, help="draw the three Fig. 8 plans here")
    args = parser.parse_args(argv)
    n_pairs = args.pairs or (12 if args.quick else 60)
    repeats = args.repeats or (3 if args.quick else 7)
    rng = np.random.default_rng(args.seed)

    costmap = CostMap()
    clock = time.perf_counter()
    costmap.distance_m  # noqa: B018 - build the map's grids before the clock
    map_ms = 1e3 * (time.perf_counter() - clock)
    clock = time.perf_counter()
    planner = Planner(costmap, tables=TABLES)
    results: dict = {
        "planner_init_s": round(time.perf_counter() - clock, 3),
        "map_update_ms": round(map_ms, 1),
    }
    feasible_all = fig8(planner, repeats, results)
    if args.png:
        import cv2  # noqa: PLC0415

        from ballbot.planning.draw import draw_plan  # noqa: PLC0415

        plans = [(planner.plan(start, goal).path, start, goal) for start, goal in FIG8.values()]
        image = draw_plan(
            costmap, *(list(column) for column in zip(*plans, strict=True)), labels=list(FIG8)
        )
        args.png.parent.mkdir(parents=True, exist_ok=True)
        cv2.imwrite(str(args.png), image)

    pairs = random_pairs(planner, n_pairs, rng)
    times, expansions, lengths, failures, same_all = [], [], [], 0, True
    one_side_pairs = []
    ratios: dict[str, list[float]] = {"goal": [], "player": []}
    for k, (start, goal_pose) in enumerate(pairs):
        goal = pose_goal(*goal_pose)
        cold(planner)
        first = planner.plan(start, goal)
        if not first.ok:
            failures += 1
            continue
        times.append(first.stats.time_s)
        expansions.append(first.stats.expansions)
        feasible_all &= feasible(costmap, first.path, goal)
        one_side = min(abs(start[0]), abs(goal_pose[0])) > 0.5 and start[0] * goal_pose[0] > 0
        if one_side:
            lengths.append(first.path.length_m / reeds_shepp_length(start, goal_pose))
            one_side_pairs.append((start, goal_pose))
        for kind, found in ratios.items():
            ratio, same, ok = replan(start, goal_pose, kind, rng)
            if math.isfinite(ratio):
                found.append(ratio)
            same_all &= same
            feasible_all &= ok
        print(f"pair {k + 1}/{len(pairs)}", file=sys.stderr, flush=True)

    everything = ratios["goal"] + ratios["player"]
    results.update(
        {
            "random_astar_ms_median": round(1e3 * statistics.median(times), 2),
            "random_astar_expansions_median": int(statistics.median(expansions)),
            "random_pairs": len(pairs),
            "random_failures": failures,
            "replan_expansion_ratio": round(statistics.median(everything), 3),
            "replan_goal_moved_ratio": round(statistics.median(ratios["goal"]), 3),
            "replan_player_ratio": round(statistics.median(ratios["player"]), 3),
            "replan_same_cost_as_scratch": bool(same_all),
            **{
                f"replan_{kind}_ms_median": [
                    round(1e3 * statistics.median(t[i] for t in TIMES[kind]), 2) for i in (0, 1)
                ]
                for kind in ("goal", "player")
            },
            "length_ratio_vs_reeds_shepp": round(statistics.median(lengths), 3)
            if lengths
            else None,  # no pair on one side of the net (a small --pairs)
            "length_pairs": len(lengths),
            "all_paths_feasible": bool(feasible_all),
            "paper": {f"fig8{k}": {"expansions": e, "seconds": s} for k, (e, s) in PAPER.items()},
            "cpus": os.cpu_count(),
        }
    )
    if not args.quick:
        results["sixteen_headings"] = sixteen_headings(costmap, repeats, one_side_pairs, COSTS)
    print_table(results, TARGETS)
    write_json(args.json, results)
    return 0


if __name__ == "__main__":
    sys.exit(main())
