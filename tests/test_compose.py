"""The composition root: a brief's task picks its driver; the localizer listens when asked."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import pytest

from ballbot.cli.compose import DRIVERS, make_driver
from ballbot.config import SettingError
from ballbot.hal.kinematic_robot import KinematicRobot, KinematicRobotConfig
from ballbot.hal.messages import Estimator
from ballbot.mission.driver import run_driver
from ballbot.mission.localizing import LocalizingDriver
from ballbot.mission.script import ScriptedDriver
from tests.conftest import scenario_from

DRIVE = {"driver": {"steps": [{"duration_s": 1.0, "speed_mps": 0.5}]}}


def test_a_script_brief_gets_the_scripted_driver_and_no_localizer():
    driver = make_driver(scenario_from(DRIVE).brief(), np.random.default_rng(0))
    assert isinstance(driver, ScriptedDriver) and driver.estimates() == {}


def test_a_brief_that_localizes_gets_the_localizer_listening_in():
    localizing = {"localization": {"enabled": True, "particles": 50}, "sim": {"cameras": True}}
    brief = scenario_from({**DRIVE, **localizing}).brief()
    driver = make_driver(brief, np.random.default_rng(0))
    assert isinstance(driver, LocalizingDriver)
    assert len(driver.localizer.filter.particles) == 50
    assert set(driver.estimates()) == {Estimator.MCL, Estimator.ODOMETRY}


def test_a_script_starts_when_the_robot_is_told_to_start():
    """On the robot the HAL clock is monotonic: the task is timed from the start it is given."""
    brief = scenario_from(DRIVE).brief()
    robot = KinematicRobot(KinematicRobotConfig(cameras=False))
    run_driver(robot, ScriptedDriver([]), poll_s=0.02, until_s=5.0)  # the robot has been up 5 s
    run_driver(
        robot,
        make_driver(brief, np.random.default_rng(0), start_s=robot.now_s()),
        poll_s=0.02,
        until_s=6.0,
    )
    late = robot.pose()[0]
    assert late == pytest.approx(0.5 * 0.75, abs=0.05)  # it drove the 1 s step (0.25 s lag)


def test_a_task_kind_without_a_driver_is_a_setting_error():
    @dataclass(frozen=True)
    class Sweeper:
        kind: ClassVar[str] = "sweeper"

    brief = scenario_from(DRIVE).brief()
    fields = {name: getattr(brief, name) for name in type(brief).__slots__}
    unknown = type(brief)(**{**fields, "task": Sweeper()})
    assert "sweeper" not in DRIVERS
    with pytest.raises(SettingError, match="no driver for task kind 'sweeper'") as raised:
        make_driver(unknown, np.random.default_rng(0))
    assert raised.value.key == "driver.kind" and "script" in str(raised.value)
