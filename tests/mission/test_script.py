import math

import numpy as np
import pytest

from ballbot.hal.kinematic_robot import KinematicRobot
from ballbot.hal.messages import Odometry, Pickup, StereoFrame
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


def test_driver_refreshes_the_command_on_events_and_the_mount_until_a_frame_shows_it():
    robot = KinematicRobot()
    driver = ScriptedDriver([step(1.0, 0.5, mount=(0.3, 0.1)), step(1.0, 0.0)])
    sent = []
    original = robot.send_mount
    robot.send_mount = lambda cmd: sent.append(cmd) or original(cmd)
    odometry = frames = 0
    while robot.now_s() < 2.0:
        event = robot.next_event(1.0)
        odometry += isinstance(event, Odometry)
        frames += isinstance(event, StereoFrame)
        driver.on_event(event, robot)
    assert frames > 20
    assert 1 <= len(sent) <= 5 and all(c.pan_rad == pytest.approx(0.3) for c in sent)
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


def frame_at(t_s, pan_rad, tilt_rad):
    image = np.zeros((4, 4, 3), np.uint8)
    return StereoFrame(t_s=t_s, left=image, right=image, pan_rad=pan_rad, tilt_rad=tilt_rad)


def test_a_lost_mount_setpoint_is_sent_again_until_the_frames_show_the_mount_there():
    """A link that lost the setpoint: the frames show the mount where it was, so it goes again."""
    robot = Counting()
    driver = ScriptedDriver([step(2.0, 0.5, mount=(0.5, 0.2))], mount_refresh_s=0.1)
    for tick in range(100):  # 10 ms ticks, 1 s; a frame every 70 ms, the mount still at 0
        driver.on_tick(tick * 0.01, robot)
        if tick % 7 == 0:
            driver.on_event(frame_at(tick * 0.01, 0.0, 0.2), robot)
    assert len(robot.mounts) == pytest.approx(10, abs=1)
    assert all(m.pan_rad == 0.5 and m.tilt_rad == 0.2 for m in robot.mounts)
    driver.on_event(frame_at(1.0, 0.5 - 0.01, 0.2), robot)  # there, within the tolerance
    for tick in range(100, 200):
        driver.on_tick(tick * 0.01, robot)
    assert len(robot.mounts) == pytest.approx(10, abs=1)
    with pytest.raises(ValueError, match="mount_refresh_s"):
        ScriptedDriver([], mount_refresh_s=0.0)
