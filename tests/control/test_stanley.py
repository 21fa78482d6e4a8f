"""Stanley steering on the kinematic car: the paper's Fig. 7b, reverse segments, pure pursuit."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ballbot.control.follower import FollowStatus, PathFollower
from ballbot.control.pure_pursuit import PurePursuit
from ballbot.control.reference import reference_path
from ballbot.control.stanley import Stanley, StanleyParams
from ballbot.geometry import ballbot_robot
from ballbot.hal.messages import DriveCommand, Odometry
from ballbot.planning.costmap import CostMap
from ballbot.planning.goals import pose_goal
from ballbot.planning.planner import Planner
from ballbot.planning.tables import MemoryTables
from tests.control.kinematic import PARAMS, joined, kinematic_robot, run_follower, straight_path

WHEELBASE_M = ballbot_robot().wheelbase_m


def at_speed(start, speed_mps: float = 1.0, seconds: float = 1.0):
    """The kinematic car driven straight at ``speed_mps`` for a while, open loop."""
    robot = kinematic_robot(start)
    while robot.now_s() < seconds:
        robot.send_drive(DriveCommand(speed_mps=speed_mps, steering_rad=0.0))
        robot.next_event(0.02)
    return robot


def test_a_0_4_m_cross_track_error_decays_exponentially_with_k_2():
    """Fig. 7b: from 0.4 m off at 1 m/s, k = 2, the error decays exponentially.

    The error (at the front axle, as the paper defines it) falls as exp(-s k / (u + u_soft))
    per metre s at u = 1 m/s, and is under 2 cm after 2 m of travel.
    """
    robot = at_speed((-8.0, -2.4, 0.0))
    x0 = robot.pose()[0]
    path = straight_path((x0, -2.0), 0.0, 8.0)
    ref = reference_path(path, WHEELBASE_M)
    follower = PathFollower(ref, Stanley(), PARAMS, start_speed_mps=1.0)
    trace = run_follower(robot, follower, until_s=robot.now_s() + 4.0)
    pose = trace.array("pose")
    travelled = pose[:, 0] - x0
    error = np.abs(pose[:, 1] + WHEELBASE_M * np.sin(pose[:, 2]) - -2.0)  # the front axle's
    assert error[0] == pytest.approx(0.4, abs=0.02)
    assert np.all(np.diff(error[travelled < 3.0]) <= 1e-4)  # no overshoot, no wobble
    assert error[np.searchsorted(travelled, 2.0)] < 0.02
    # exponential: a straight line in log(error) over travel, at the predicted rate
    params = StanleyParams()
    band = (error < 0.15) & (error > 0.01)
    slope = np.polyfit(travelled[band], np.log(error[band]), 1)[0]
    predicted = params.gain / (1.0 + params.softening_mps)  # per metre at 1 m/s
    assert -slope == pytest.approx(predicted, rel=0.25)


def test_a_reverse_segment_is_tracked_about_the_rear_axle():
    start = np.array([-4.0, 1.15, 0.0])
    robot = kinematic_robot(start)
    path = straight_path((-4.0, 1.0), 0.0, 4.0, reverse=True)  # backwards along x, 15 cm off
    follower = PathFollower(reference_path(path, WHEELBASE_M), Stanley(), PARAMS)
    trace = run_follower(robot, follower)
    pose = trace.array("pose")
    assert trace.status[-1] is FollowStatus.ARRIVED
    assert np.all(trace.array("speed_mps") <= 0.01)  # backwards all the way
    assert abs(pose[-1, 1] - 1.0) < 0.02 and abs(pose[-1, 2]) < math.radians(3)
    assert pose[-1, 0] == pytest.approx(-8.0, abs=0.05)


def test_a_cusp_is_taken_with_a_full_stop():
    """Forward 2 m, then back 1.5 m: the speed passes through standstill, never jumps sign."""
    forward = straight_path((0.0, 3.0), math.pi / 2, 2.0)
    back = straight_path((0.0, 5.0), math.pi / 2, 1.5, reverse=True)
    path = joined(forward, back)
    robot = kinematic_robot((0.0, 3.0, math.pi / 2))
    follower = PathFollower(reference_path(path, WHEELBASE_M), Stanley(), PARAMS)
    trace = run_follower(robot, follower)
    speed = trace.array("speed_mps")
    commanded = trace.array("command")[:, 0]
    assert trace.status[-1] is FollowStatus.ARRIVED
    first_back = int(np.argmax(commanded < 0.0))
    assert first_back > 0 and np.all(commanded[:first_back] >= 0.0)
    assert abs(speed[first_back - 1]) < PARAMS.stopped_mps  # stopped before reversing
    assert np.all(commanded[first_back:] <= 0.0)
    assert trace.array("pose")[-1, 1] == pytest.approx(3.5, abs=0.03)


def test_stanley_tracks_tighter_than_pure_pursuit_through_the_same_turns():
    """A plan with turns both ways: Stanley hugs it, pure pursuit cuts the corners."""
    start = np.array([-9.0, -3.0, 0.0])
    planner = Planner(CostMap(), tables=MemoryTables())
    path = planner.plan(start, pose_goal(-4.45, 0.5, math.pi / 2)).path
    errors = {}
    for law in (Stanley(), PurePursuit()):
        robot = kinematic_robot(start)
        follower = PathFollower(reference_path(path, WHEELBASE_M), law, PARAMS)
        trace = run_follower(robot, follower)
        assert trace.status[-1] in (FollowStatus.ARRIVED, FollowStatus.OFF_PATH), law.name
        if law.name == "stanley":  # pure pursuit may end off heading: its lookahead cuts in
            assert trace.status[-1] is FollowStatus.ARRIVED
        errors[law.name] = float(np.mean(np.abs(trace.array("cross_track_m"))))
    assert errors["stanley"] < 0.7 * errors["pure_pursuit"]


def test_the_steering_never_passes_full_lock_nor_the_servo_slew():
    robot = at_speed((-8.0, -1.0, 0.0), seconds=0.5)
    path = straight_path((robot.pose()[0], -0.65), 0.0, 6.0)  # 35 cm to the left: full lock
    follower = PathFollower(reference_path(path, WHEELBASE_M), Stanley(), PARAMS)
    trace = run_follower(robot, follower, until_s=6.0)
    steering = trace.array("command")[:, 1]
    assert np.max(np.abs(steering)) <= PARAMS.max_steering_rad + 1e-12
    assert np.max(np.abs(steering)) == pytest.approx(PARAMS.max_steering_rad)
    step = np.abs(np.diff(steering)) / np.diff(trace.array("t_s"))
    assert np.max(step) <= PARAMS.steering_rate_radps * (1 + 1e-9)


def test_odometry_only_is_what_the_helper_steps_on():
    """The helper steps at odometry events (50 Hz): the control period the driver uses."""
    robot = kinematic_robot((0.0, 0.0, 0.0))
    events = [robot.next_event(0.02) for _ in range(10)]
    assert sum(isinstance(e, Odometry) for e in events) >= 9
