"""``ballbot plan``: the state-lattice planner on the court, from the command line."""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

import numpy as np

from ballbot.cli.args import numbers
from ballbot.cli.compose import make_planner, table_store
from ballbot.cli.errors import EXIT_FAILED, EXIT_OK, CliError
from ballbot.cli.output import write_json, write_png
from ballbot.planning.costmap import Circle, CostMap
from ballbot.planning.draw import draw_plan
from ballbot.planning.goals import approach_ball, pose_goal


def _costmap(obstacles: list[tuple[float, float, float]]) -> CostMap:
    costmap = CostMap()
    for k, (x, y, r) in enumerate(obstacles):
        if r <= 0:
            raise CliError(f"--obstacle {x:g},{y:g},{r:g}: the radius must be positive")
        costmap.add(f"obstacle_{k}", Circle((x, y), r))
    return costmap


def cmd_plan(args: argparse.Namespace) -> int:
    """Plan on the court; print the result; write JSON and a PNG."""
    if (args.goal is None) == (args.ball is None):
        raise CliError("give exactly one of --goal X,Y,THETA_DEG and --ball X,Y")
    costmap = _costmap(args.obstacle or [])
    if args.mprim and args.headings:
        raise CliError("--headings and --mprim: the primitive file sets the headings")
    planner = make_planner(
        costmap,
        mprim=args.mprim,
        headings=args.headings or 8,
        allow_tight_turns=args.allow_tight_turns,
        tables=table_store(args.tables),
    )
    start = np.array([args.start[0], args.start[1], math.radians(args.start[2])])
    if args.goal is not None:
        goal = pose_goal(args.goal[0], args.goal[1], math.radians(args.goal[2]))
    else:
        goal = approach_ball((args.ball[0], args.ball[1]), lattice=planner.lattice)
    result = planner.plan(start, goal)
    if result.ok:
        print(
            f"path      {result.path.length_m:.2f} m, cost {result.path.cost:.2f}, "
            f"{int(result.path.reverse.sum())} of {len(result.path.reverse)} steps reversing"
        )
    else:
        print(f"no path   {result.failure.kind.value}: {result.failure.message}")
    stats = result.stats
    print(f"search    {stats.expansions} expansions, {1e3 * stats.time_s:.1f} ms")
    if args.json:
        write_json(Path(args.json), result.to_json(start, goal))
        print(f"json      {args.json}")
    if args.png:
        write_png(Path(args.png), draw_plan(costmap, [result.path], [start], [goal]))
        print(f"png       {args.png}")
    return EXIT_OK if result.ok else EXIT_FAILED


def add_commands(commands: Any) -> None:
    """``ballbot plan`` on the command's subparsers."""
    plan = commands.add_parser("plan", help="plan a path on the court (state lattice, A*)")
    pose = numbers(3, "X,Y,THETA_DEG")
    plan.add_argument("--start", required=True, type=pose, help="X,Y,THETA_DEG")
    plan.add_argument("--goal", type=pose, help="a pose: X,Y,THETA_DEG")
    plan.add_argument("--ball", type=numbers(2, "X,Y"), help="or a ball to pick up: X,Y")
    plan.add_argument(
        "--obstacle",
        action="append",
        type=numbers(3, "X,Y,R"),
        metavar="X,Y,R",
        help="a round obstacle (player, bag), metres; repeat for more",
    )
    plan.add_argument(
        "--headings",
        type=int,
        choices=(8, 16),
        default=None,
        help="lattice headings (default 8; 16 takes ~20 s and ~200 MB to set up)",
    )
    plan.add_argument("--mprim", help="motion primitives from an SBPL .mprim file")
    plan.add_argument(
        "--tables",
        metavar="DIR",
        help="keep the planner's one-time tables here, to read them back next time (default: "
        "$BALLBOT_TABLES, else ~/.cache/ballbot/planner; 'none': do not keep them)",
    )
    plan.add_argument(
        "--allow-tight-turns",
        action="store_true",
        help="plan with primitives tighter than the car's 0.7 m turning radius (to compare)",
    )
    plan.add_argument("--json", help="write the path and the search statistics here")
    plan.add_argument("--png", help="draw the court, the obstacles and the path here")
    plan.set_defaults(func=cmd_plan)
