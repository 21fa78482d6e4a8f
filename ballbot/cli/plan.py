"""``ballbot plan``: the state-lattice planner on the court, from the command line."""

from __future__ import annotations

import argparse
import math
import sys
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from ballbot.cli.args import numbers
from ballbot.cli.compose import make_planner, table_store
from ballbot.cli.errors import EXIT_FAILED, EXIT_OK, CliError
from ballbot.cli.output import check_outputs, write_json, write_png
from ballbot.planning.costmap import Circle, CostMap
from ballbot.planning.draw import draw_plan
from ballbot.planning.goals import (
    POSE_TOLERANCE_M,
    POSE_TOLERANCE_RAD,
    Goal,
    approach_ball,
    pose_goal,
)
from ballbot.planning.planner import Planner
from ballbot.planning.results import PlanResult

# What a command line may ask for: beyond these it is a typo, not a tennis court (the fenced
# area is 36.6 x 18.3 m). Inside them but off the map, a pose is the planner's outside_map.
MAX_COORDINATE_M = 100.0
MAX_RADIUS_M = 100.0  # an obstacle is clipped to the map: this only catches typos
MAX_HEADING_DEG = 360.0
MAX_TOLERANCE_M = 5.0


def _check(flag: str, values: tuple[float, ...], names: str) -> None:
    """Refuse coordinates (and a heading, and a radius) beyond the bounds, naming them."""
    said = f"{flag} {','.join(f'{v:g}' for v in values)}"
    for name, value in zip(names.split(","), values, strict=True):
        if name in ("X", "Y") and abs(value) > MAX_COORDINATE_M:
            raise CliError(f"{said}: {name} must be within +-{MAX_COORDINATE_M:g} m")
        if name == "THETA_DEG" and abs(value) > MAX_HEADING_DEG:
            raise CliError(f"{said}: THETA_DEG must be within +-{MAX_HEADING_DEG:g}")
        if name == "R" and not 0.0 < value <= MAX_RADIUS_M:
            raise CliError(f"{said}: the radius must be positive and at most {MAX_RADIUS_M:g} m")


def _costmap(obstacles: list[tuple[float, float, float]]) -> CostMap:
    costmap = CostMap()
    for k, (x, y, r) in enumerate(obstacles):
        _check("--obstacle", (x, y, r), "X,Y,R")
        costmap.add(f"obstacle_{k}", Circle((x, y), r))
    return costmap


def _tolerances(args: argparse.Namespace) -> tuple[float, float]:
    """A --goal's (tolerance_m, tolerance_rad), checked before anything is set up."""
    given = (args.goal_tolerance_m, args.goal_tolerance_deg)
    if args.goal is None and given != (None, None):
        raise CliError("--goal-tolerance-m and --goal-tolerance-deg are for a --goal pose")
    tolerance_m = POSE_TOLERANCE_M if given[0] is None else given[0]
    tolerance_deg = math.degrees(POSE_TOLERANCE_RAD) if given[1] is None else given[1]
    if not 0.0 < tolerance_m <= MAX_TOLERANCE_M:
        raise CliError(f"--goal-tolerance-m must be in (0, {MAX_TOLERANCE_M:g}] m")
    if not 0.0 <= tolerance_deg <= 180.0:
        raise CliError("--goal-tolerance-deg must be in [0, 180]")
    return tolerance_m, math.radians(tolerance_deg)


def _goal(args: argparse.Namespace, planner: Planner, tolerances: tuple[float, float]) -> Goal:
    if args.goal is None:
        return approach_ball((args.ball[0], args.ball[1]), lattice=planner.lattice)
    x, y, theta_deg = args.goal
    return pose_goal(
        x, y, math.radians(theta_deg), tolerance_m=tolerances[0], tolerance_rad=tolerances[1]
    )


def _planner(args: argparse.Namespace, costmap: CostMap) -> Planner:
    """The planner; the tables' warnings (a kept file replaced, a folder not writable) said."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        planner = make_planner(
            costmap,
            mprim=args.mprim,
            headings=args.headings or 8,
            allow_tight_turns=args.allow_tight_turns,
            tables=table_store(args.tables),
        )
    for message in dict.fromkeys(str(warning.message) for warning in caught):  # each once
        print(f"ballbot: warning: {message}", file=sys.stderr)
    return planner


def _report(result: PlanResult, start: np.ndarray, goal: Goal) -> None:
    if result.ok:
        path = result.path
        print(
            f"path      {path.length_m:.2f} m, cost {path.cost:.2f}, "
            f"{int(path.reverse.sum())} of {len(path.reverse)} steps reversing"
        )
        errors = result.to_json(start, goal)
        begin, end = errors["start_error"], errors["end_error"]
        print(
            f"lattice   starts {begin['position_m']:.3f} m, {begin['heading_deg']:+.1f} deg from "
            f"the start; ends {end['position_m']:.3f} m, {end['heading_deg']:+.1f} deg from the "
            "goal"
        )
    else:
        print(f"no path   {result.failure.kind.value}: {result.failure.message}")
    stats = result.stats
    print(f"search    {stats.expansions} expansions, {1e3 * stats.time_s:.1f} ms")


def cmd_plan(args: argparse.Namespace) -> int:
    """Plan on the court; print the result; write JSON and a PNG."""
    if (args.goal is None) == (args.ball is None):
        raise CliError("give exactly one of --goal X,Y,THETA_DEG and --ball X,Y")
    _check("--start", args.start, "X,Y,THETA_DEG")
    if args.goal is not None:
        _check("--goal", args.goal, "X,Y,THETA_DEG")
    else:
        _check("--ball", args.ball, "X,Y")
    tolerances = _tolerances(args)
    check_outputs(
        [Path(args.mprim) if args.mprim else None],
        [Path(args.json) if args.json is not None else None],
        [Path(args.png) if args.png is not None else None],
    )
    costmap = _costmap(args.obstacle or [])
    if args.mprim and args.headings:
        raise CliError("--headings and --mprim: the primitive file sets the headings")
    planner = _planner(args, costmap)
    start = np.array([args.start[0], args.start[1], math.radians(args.start[2])])
    goal = _goal(args, planner, tolerances)
    result = planner.plan(start, goal)
    _report(result, start, goal)
    if args.json is not None:
        write_json(Path(args.json), result.to_json(start, goal))
        print(f"json      {args.json}")
    if args.png is not None:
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
        "--goal-tolerance-m",
        type=float,
        metavar="M",
        help="a --goal is reached this near its position (default 0.1)",
    )
    plan.add_argument(
        "--goal-tolerance-deg",
        type=float,
        metavar="DEG",
        help="... and this near its heading (default 10; the lattice's headings are 45 deg "
        "apart, some 22.5 with --headings 16)",
    )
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
