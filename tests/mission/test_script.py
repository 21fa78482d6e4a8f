import math

import pytest

from ballbot.hal.kinematic_robot import KinematicRobot, KinematicRobotConfig
from ballbot.hal.messages import Odometry, Pickup
from ballbot.mission.script import ScriptedDriver, ScriptStep


def step(duration_s, speed_mps=0.0, steering_rad=0.0, pickup=Pickup.OFF, mount=None):
    return ScriptStep(
        duration_s=duration_s,
        speed_mps=speed_mps,
        steering_rad=steering_rad,
        pickup=pickup,
        mount_rad=mount,
    )


def test_steps_hold_for_their_durations_then_the_script_stops():
    driver = ScriptedDriver([step(1.0, 0.5), step(2.0, -0.3, pickup=Pickup.INTAKE)])
    assert driver.duration_s == 3.0
    assert driver.command_at(0.5).speed_mps == 0.5
    assert driver.command_at(1.0).speed_mps == -0.3
    assert driver.command_at(2.9).pickup is Pickup.INTAKE
    assert driver.command_at(3.0).speed_mps == 0.0
    assert driver.step_index(-0.1) is None


def test_driver_refreshes_the_command_on_events_and_moves_the_mount_once():
    robot = KinematicRobot(KinematicRobotConfig(cameras=False))
    driver = ScriptedDriver([step(1.0, 0.5, mount=(0.3, 0.1)), step(1.0, 0.0)])
    sent = []
    original = robot.send_mount
    robot.send_mount = lambda cmd: sent.append(cmd) or original(cmd)
    odometry = 0
    while robot.now_s() < 2.0:
        event = robot.next_event(1.0)
        odometry += isinstance(event, Odometry)
        driver.on_event(event, robot)
    assert len(sent) == 1 and sent[0].pan_rad == pytest.approx(0.3)
    assert odometry == pytest.approx(100, abs=1)
    assert robot.pose()[0] == pytest.approx(0.5 * 1.0, abs=0.15)  # lag of the speed response
    assert math.isclose(driver.last_command.speed_mps, 0.0)


class Counting:
    """Commands as a robot sees them, with no events at all (a link that lost every frame)."""

    def __init__(self):
        self.drives = []
        self.mounts = []
        self.limits = KinematicRobot().limits

    def send_drive(self, cmd):
        self.drives.append(cmd)
        return cmd

    def send_mount(self, cmd):
        self.mounts.append(cmd)
        return cmd


def test_commands_go_out_on_the_loops_clock_when_no_odometry_arrives():
    """Refreshed every 50 ms from ticks alone: the watchdog (250 ms) never starves."""
    robot = Counting()
    driver = ScriptedDriver([step(1.0, 0.5), step(1.0, 0.2)], refresh_s=0.05)
    for tick in range(200):  # 10 ms ticks, 2 s
        driver.on_tick(tick * 0.01, robot)
    assert len(robot.drives) == pytest.approx(40, abs=2)
    assert [d.speed_mps for d in robot.drives].index(0.2) == pytest.approx(20, abs=1)
    # ... and a new step goes out at once, not at the next refresh.
    driver = ScriptedDriver([step(0.013, 0.5), step(1.0, 0.2)], refresh_s=0.05)
    driver.on_tick(0.0, robot)
    driver.on_tick(0.014, robot)
    assert robot.drives[-1].speed_mps == 0.2
    with pytest.raises(ValueError, match="refresh_s"):
        ScriptedDriver([], refresh_s=0.5)
