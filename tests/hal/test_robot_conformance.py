"""The HAL conformance suite: every Robot backend must pass it, unchanged.

Backends: the kinematic robot, SimRobot (MuJoCo), and SerialRobot talking over a pty to the
firmware on the MuJoCo car (firmware in the loop): the Python emulator ("serial") and the C
firmware's binary in simavr ("avr"), so that the two cannot drift.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ballbot.hal.kinematic_robot import KinematicRobot, KinematicRobotConfig
from ballbot.hal.messages import DriveCommand, MountCommand, Odometry, Pickup, StereoFrame
from tests.conftest import drive_for

START = (-8.0, -2.0, 0.0)
STOP = DriveCommand(speed_mps=0.0, steering_rad=0.0)


def _kinematic():
    return KinematicRobot(KinematicRobotConfig(start_pose=START))


def _sim(make_sim):
    _, robot = make_sim({"robot": {"start": [*START[:2], 0.0]}, "sim": {"cameras": True}})
    return robot


def _serial(make_loop, firmware="python"):
    scenario = {"robot": {"start": [*START[:2], 0.0]}, "sim": {"cameras": True}}
    _, loop = make_loop(scenario, firmware=firmware)
    return loop.robot


@pytest.fixture(params=["kinematic", "sim", "serial", "avr"])
def robot(request):
    if request.param == "sim":
        return _sim(request.getfixturevalue("make_sim"))
    if request.param == "serial":
        return _serial(request.getfixturevalue("make_loop"))
    if request.param == "avr":
        request.getfixturevalue("avr_binary")
        return _serial(request.getfixturevalue("make_loop"), firmware="avr")
    return _kinematic()


def collect(robot, duration_s, command=STOP):
    """Events for a while, sending ``command`` on each odometry."""
    events = []
    end = robot.now_s() + duration_s
    while robot.now_s() < end - 1e-9:
        event = robot.next_event(end - robot.now_s())
        if event is None:
            continue
        events.append(event)
        if isinstance(event, Odometry):
            robot.send_drive(command)
    return events


def test_events_arrive_in_time_order_and_never_ahead_of_the_clock(robot):
    events = collect(robot, 1.0)
    times = [e.t_s for e in events]
    assert times == sorted(times)
    assert times[-1] <= robot.now_s() + 1e-9


def test_odometry_comes_at_a_constant_50_hz(robot):
    odometry = [e for e in collect(robot, 1.0) if isinstance(e, Odometry)]
    spacing = np.diff([o.t_s for o in odometry])
    assert len(odometry) == pytest.approx(50, abs=1)
    assert spacing == pytest.approx(np.full(len(spacing), 0.02), abs=1e-9)


def test_stereo_frames_come_at_the_camera_rate_as_bgr_images(robot):
    frames = [e for e in collect(robot, 1.0) if isinstance(e, StereoFrame)]
    assert len(frames) == pytest.approx(15, abs=1)
    calibration = robot.calibration()
    shape = (calibration.left.height_px, calibration.left.width_px, 3)
    assert frames[0].left.shape == shape and frames[0].right.shape == shape
    assert frames[0].left.dtype == np.uint8
    assert not np.array_equal(frames[0].left, frames[0].right)  # 16.2 cm apart


def test_calibration_has_the_papers_stereo_baseline(robot):
    assert robot.calibration().baseline_m == pytest.approx(0.162, abs=1e-6)


def test_zero_command_leaves_the_robot_where_it_is(robot):
    odometry = [e for e in collect(robot, 1.0) if isinstance(e, Odometry)]
    assert {o.encoder_count for o in odometry} == {0}
    assert max(abs(o.speed_mps) for o in odometry) < 1e-3


def test_commands_come_back_as_applied_after_limits(robot):
    applied = robot.send_drive(
        DriveCommand(speed_mps=10.0, steering_rad=-2.0, pickup=Pickup.INTAKE)
    )
    assert applied.speed_mps == robot.limits.max_speed_mps
    assert applied.steering_rad == -robot.limits.max_steering_rad
    assert applied.pickup is Pickup.INTAKE
    mount = robot.send_mount(MountCommand(pan_rad=-4.0, tilt_rad=0.2))
    assert mount.pan_rad == pytest.approx(-math.pi / 2) and mount.tilt_rad == 0.2


def test_driving_forward_counts_encoder_distance_at_the_commanded_speed(robot):
    odometry = drive_for(robot, 3.0, DriveCommand(speed_mps=0.5, steering_rad=0.0))
    assert odometry[-1].speed_mps == pytest.approx(0.5, rel=0.1)
    assert odometry[-1].distance_m == pytest.approx(0.5 * 3.0, rel=0.15)
    assert odometry[-1].encoder_count == pytest.approx(204 * odometry[-1].distance_m, abs=1)


def test_steering_left_gives_a_positive_yaw_rate(robot):
    odometry = drive_for(robot, 2.0, DriveCommand(speed_mps=0.5, steering_rad=0.3))
    expected = 0.5 * math.tan(0.3) / 0.257
    assert odometry[-1].yaw_rate_radps == pytest.approx(expected, rel=0.15)


def test_watchdog_stops_the_robot_when_drive_commands_stop(robot):
    drive_for(robot, 2.0, DriveCommand(speed_mps=0.5, steering_rad=0.0))
    odometry = []
    while robot.now_s() < 4.0:  # no more drive commands
        event = robot.next_event(4.0 - robot.now_s())
        if isinstance(event, Odometry):
            odometry.append(event)
    assert abs(odometry[-1].speed_mps) < 0.05


def test_next_event_times_out_with_none_and_advances_the_clock(robot):
    collect(robot, 0.1)
    start = robot.now_s()
    seen = robot.next_event(0.0)
    assert seen is None or seen.t_s == pytest.approx(start)
    while (event := robot.next_event(0.001)) is not None:
        assert event.t_s <= robot.now_s() + 1e-9
    assert robot.now_s() >= start


def test_close_is_safe_twice(robot):
    robot.close()
    robot.close()
