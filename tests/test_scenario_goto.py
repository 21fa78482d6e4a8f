"""The ``goto`` driver's table, motion capture and the known start's spread, loaded strictly."""

from __future__ import annotations

import math

import pytest

from ballbot.config import ConfigError
from ballbot.mission.goto_task import GotoTask, PoseSource
from tests.conftest import scenario_from

MOCAP = {"sim": {"cameras": False, "mocap": True}}


def goto(driver: dict, **tables) -> object:
    return scenario_from({"driver": {"kind": "goto", **driver}, **MOCAP, **tables})


def test_a_goto_loads_into_si_units():
    scenario = goto({"goal": [-10.0, 2.0, 90.0], "pose": "mocap", "tolerance_deg": 3.0})
    task = scenario.driver
    assert isinstance(task, GotoTask)
    assert task.goal == pytest.approx((-10.0, 2.0, math.pi / 2))
    assert task.pose is PoseSource.MOCAP and task.controller == "stanley"
    assert task.tolerance_rad == pytest.approx(math.radians(3.0))
    assert scenario.sim.mocap and scenario.sim.mocap_rate_hz == 50.0
    ball = goto({"ball": [-6.0, -2.5], "pose": "mocap", "controller": "pure_pursuit"}).driver
    assert ball.ball == (-6.0, -2.5) and ball.goal is None and ball.controller == "pure_pursuit"


@pytest.mark.parametrize(
    ("driver", "tables", "fragment"),
    [
        ({}, {}, "a goto needs a goal = [x, y, heading_deg] or a ball = [x, y]"),
        ({"goal": [0, 0, 0], "ball": [1, 1]}, {}, "a goto has a goal or a ball, not both"),
        ({"goal": [0.0, 1.0, 90.0]}, {}, "overlaps the net"),
        ({"goal": [25.0, 0.0, 0.0]}, {}, "outside the fenced area"),
        ({"goal": [-6.0, 1.0, 1e308]}, {}, "give one in [-360, 360]"),
        ({"ball": [0.0, 2.0]}, {}, "the ball would be inside the net"),
        ({"ball": [-20.0, 0.0]}, {}, "outside the fenced area"),
        ({"goal": [0, 0]}, {}, "expected an array of 3 numbers"),
        ({"ball": [1, 1], "controller": "pid"}, {}, "unknown controller 'pid'"),
        ({"ball": [1, 1], "pose": "gps"}, {}, "unknown pose source 'gps'"),
        ({"ball": [1, 1], "cruise_mps": 5.0}, {}, "cruise_mps"),
        ({"ball": [1, 1], "pose": "mocap"}, {"sim": {"cameras": False}}, "set [sim] mocap"),
        ({"ball": [-5, 1]}, {}, "set [localization] enabled = true"),
        ({"ball": [1, 1], "pose": "mocap", "tolernce_m": 0.1}, {}, "did you mean 'tolerance_m'"),
    ],
    ids=[
        "nothing",
        "both",
        "goal-in-net",
        "goal-past-fence",
        "goal-heading",
        "ball-in-net",
        "ball-past-fence",
        "short-goal",
        "controller",
        "pose",
        "cruise",
        "no-mocap",
        "no-filter",
        "typo",
    ],
)
def test_a_bad_goto_is_refused_with_the_key_named(driver, tables, fragment):
    with pytest.raises(ConfigError) as raised:
        goto(driver, **tables)
    message = str(raised.value)
    assert fragment in message and "driver" in message and "\n" not in message


def test_tracking_metrics_need_a_goto():
    with pytest.raises(ConfigError, match="measures a path follower: set \\[driver\\] kind"):
        scenario_from({"metrics": [{"name": "x", "kind": "cross_track_mean"}]})


def test_a_known_start_may_say_how_well_it_is_known():
    robot = {"start": [-8.0, -2.0, 0.0], "prior": "parked", "parked_at": [-8.0, -2.0, 0.0]}
    spread = {**robot, "prior_std_m": 0.05, "prior_std_deg": 2.0}
    scenario = scenario_from({"robot": spread})
    assert scenario.robot.prior_spread == pytest.approx((0.05, math.radians(2.0)))
    assert scenario.brief().prior_spread == scenario.robot.prior_spread
    assert scenario_from({"robot": robot}).brief().prior_spread is None
    with pytest.raises(ConfigError, match="set prior_std_m and prior_std_deg together"):
        scenario_from({"robot": {**robot, "prior_std_m": 0.05}})
    unknown = {"start": [-8.0, -2.0, 0.0], "prior": "unknown", "prior_std_m": 0.05}
    with pytest.raises(ConfigError, match="only for a known start"):
        scenario_from({"robot": {**unknown, "prior_std_deg": 2.0}})
