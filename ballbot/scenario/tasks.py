"""The ``[driver]`` table of a scenario: a tagged union, its ``kind`` picking the reader.

Each reader makes its task dataclass (``ballbot.mission.brief.Task``); degrees are converted
here, once. The keys are documented in docs/scenarios.md.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from ballbot.config import Table
from ballbot.hal.messages import Pickup
from ballbot.mission.ball_boy_task import BallBoyTask
from ballbot.mission.brief import Task
from ballbot.mission.goto_task import GotoTask, PoseSource
from ballbot.mission.script import ScriptStep, ScriptTask
from ballbot.mission.viewpoints import footprint_on_court
from ballbot.scenario import placement
from ballbot.scenario.schema import TRACKING_METRICS, Scenario

CONTROLLERS = ("stanley", "pure_pursuit")  # the steering laws a goto may name


def read_task(table: Table) -> Task:
    """The ``[driver]`` table: its ``kind`` picks the reader of the rest."""
    kind = table.string("kind", "script")
    if kind not in TASK_READERS:
        raise table.error(
            "kind", f"unknown driver {kind!r}; expected one of {', '.join(TASK_READERS)}"
        )
    task = TASK_READERS[kind](table)
    table.finish()
    return task


def _script(table: Table) -> ScriptTask:
    return ScriptTask(steps=table.tables("steps", _step, max_count=10_000))


def _step(table: Table) -> ScriptStep:
    pan = table.number("pan_deg", minimum=-90.0, maximum=90.0) if table.has("pan_deg") else None
    tilt = table.number("tilt_deg", minimum=-90.0, maximum=90.0) if table.has("tilt_deg") else None
    if (pan is None) != (tilt is None):
        raise table.error(
            "pan_deg" if pan is None else "tilt_deg", "set pan_deg and tilt_deg together"
        )
    return ScriptStep(
        duration_s=table.number("duration_s", minimum=0.0, exclusive_minimum=True),
        speed_mps=table.number("speed_mps", 0.0, minimum=-3.0, maximum=3.0),
        steering_rad=math.radians(table.number("steering_deg", 0.0, minimum=-45.0, maximum=45.0)),
        pickup=table.choice("pickup", Pickup, "off", what="pickup state"),
        mount_rad=None if pan is None else (math.radians(pan), math.radians(tilt)),
    )


def _goto(table: Table) -> GotoTask:
    """``goal = [x, y, heading_deg]`` or ``ball = [x, y]``, and how to get there."""
    if table.has("goal") and table.has("ball"):
        raise table.error("ball", "a goto has a goal or a ball, not both")
    if not (table.has("goal") or table.has("ball")):
        raise table.error("goal", "a goto needs a goal = [x, y, heading_deg] or a ball = [x, y]")
    goal = ball = None
    if table.has("goal"):
        x, y, heading = table.numbers("goal", 3)
        goal = (x, y, math.radians(heading))
        problem = placement.robot_pose_problem(placement.COURT, placement.ROBOT, goal)
    else:
        ball = table.numbers("ball", 2)
        problem = placement.ball_position_problem(placement.COURT, placement.BALL_RADIUS_M, ball)
    if problem is not None:
        raise table.error("goal" if goal else "ball", problem)
    controller = table.string("controller", "stanley")
    if controller not in CONTROLLERS:
        raise table.error(
            "controller",
            f"unknown controller {controller!r}; expected one of {', '.join(CONTROLLERS)}",
        )
    return GotoTask(
        goal=goal,
        ball=ball,
        controller=controller,
        pose=table.choice("pose", PoseSource, "mcl", what="pose source"),
        cruise_mps=table.number("cruise_mps", 1.0, minimum=0.05, maximum=2.0),
        tolerance_m=table.number("tolerance_m", 0.05, minimum=0.01, maximum=1.0),
        tolerance_rad=math.radians(table.number("tolerance_deg", 5.0, minimum=0.5, maximum=180.0)),
        max_replans=table.integer("max_replans", 5, minimum=0, maximum=100),
        obstacles=table.boolean("obstacles", True),
    )


def _pose(table: Table, key: str) -> tuple[float, float, float]:
    """A ``[x, y, heading_deg]`` pose where the car fits, off the court's lines.

    Inside the fence and off the net, and with the footprint off the court: the ball boy waits
    and hands balls over off the court, where it may stand while a point is played.
    """
    x, y, heading = table.numbers(key, 3)
    pose = (x, y, math.radians(heading))
    problem = placement.robot_pose_problem(placement.COURT, placement.ROBOT, pose)
    if problem is None and footprint_on_court(placement.COURT, placement.ROBOT, np.array(pose)):
        problem = (
            f"({x:g}, {y:g}): the robot's footprint there is on the court; the ball boy waits "
            "and delivers off it (outside the doubles sidelines or behind the baselines)"
        )
    if problem is not None:
        raise table.error(key, problem)
    return pose


def _ball_boy(table: Table) -> BallBoyTask:
    """``park`` and ``deliver`` poses, and the match rules' thresholds (docs/ball_boy.md)."""
    defaults = BallBoyTask(park=(0.0, 0.0, 0.0), deliver=(0.0, 0.0, 0.0))

    def number(key: str, low: float, high: float) -> float:
        return table.number(key, getattr(defaults, key), minimum=low, maximum=high)

    return BallBoyTask(
        park=_pose(table, "park"),
        deliver=_pose(table, "deliver"),
        tick_hz=number("tick_hz", 1.0, 50.0),
        dead_after_s=number("dead_after_s", 0.5, 10.0),
        live_ball_mps=number("live_ball_mps", 0.3, 20.0),
        live_player_mps=number("live_player_mps", 0.3, 8.0),
        quiet_s=number("quiet_s", 0.5, 30.0),
        player_clear_m=number("player_clear_m", 0.1, 5.0),
        max_balls=table.integer("max_balls", defaults.max_balls, minimum=1, maximum=3),
        retries=table.integer("retries", defaults.retries, minimum=0, maximum=5),
        cruise_mps=number("cruise_mps", 0.05, 2.0),
        deliver_wait_s=number("deliver_wait_s", 0.0, 60.0),
        tour_after_delivery=table.boolean("tour_after_delivery", defaults.tour_after_delivery),
    )


def check_goto(scenario: Scenario, top: Table) -> None:
    """A goto's pose source must exist; tracking metrics need a goto to measure."""
    task = scenario.driver
    if isinstance(task, BallBoyTask) and not scenario.localization.enabled:
        raise top.error(
            "driver.kind", "the ball boy drives on the particle filter: set [localization] "
            "enabled = true",
        )  # fmt: skip
    if isinstance(task, GotoTask):
        if task.pose is PoseSource.MOCAP and not scenario.sim.mocap:
            raise top.error(
                "driver.pose", "pose = 'mocap' needs the twin's: set [sim] mocap = true"
            )
        if task.pose is PoseSource.MCL and not scenario.localization.enabled:
            raise top.error(
                "driver.pose",
                "the goto follows the particle filter's pose: set [localization] enabled = true "
                "(or pose = 'mocap' with [sim] mocap = true)",
            )
        return
    for index, metric in enumerate(scenario.metrics):
        if metric.kind in TRACKING_METRICS:
            raise top.error(
                f"metrics[{index}].kind",
                f"{metric.kind.value!r} measures a path follower: set [driver] kind = 'goto'",
            )


# ``[driver] kind`` -> the reader of the rest of the table (``kind`` itself is read already).
TASK_READERS: dict[str, Callable[[Table], Task]] = {
    ScriptTask.kind: _script,
    GotoTask.kind: _goto,
    BallBoyTask.kind: _ball_boy,
}
