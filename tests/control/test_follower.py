"""The follower: arrives within tolerance and stays, stops for what blocks the path.

And asks for a replan when off it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ballbot.control.follower import FollowStatus, PathFollower
from ballbot.control.reference import reference_path
from ballbot.control.stanley import Stanley
from ballbot.geometry import ballbot_robot
from ballbot.planning.costmap import CostMap
from ballbot.planning.planner import Planner
from ballbot.planning.problems import FIG8
from ballbot.planning.tables import MemoryTables
from tests.control.kinematic import PARAMS, kinematic_robot, run_follower, straight_path

WHEELBASE_M = ballbot_robot().wheelbase_m
TABLES = MemoryTables()


def fig8_reference(case: str):
    start, goal = FIG8[case]
    path = Planner(CostMap(), tables=TABLES).plan(start, goal).path
    headings = np.abs((goal.poses[:, 2] - path.poses[-1, 2] + math.pi) % (2 * math.pi) - math.pi)
    chosen = goal.poses[int(np.argmin(headings))]
    return start, reference_path(path, WHEELBASE_M, goal_pose=chosen, start_pose=start)


@pytest.mark.parametrize("case", ["a", "b", "c"])
def test_each_fig8_plan_is_driven_to_its_goal_and_the_car_stays_there(case):
    start, ref = fig8_reference(case)
    trace = run_follower(kinematic_robot(start), PathFollower(ref, Stanley(), PARAMS), hold_s=3.0)
    status = trace.status
    arrived = status.index(FollowStatus.ARRIVED)
    assert all(s is FollowStatus.ARRIVED for s in status[arrived:])
    after = trace.array("pose")[arrived:]
    goal = ref.goal_pose
    assert np.hypot(*(after[:, :2] - goal[:2]).T).max() <= PARAMS.goal_tolerance_m
    heading = np.abs((after[:, 2] - goal[2] + math.pi) % (2 * math.pi) - math.pi)
    assert heading.max() <= PARAMS.goal_tolerance_rad
    assert np.all(trace.array("command")[arrived:, 0] == 0.0)  # no hunting about the goal
    assert np.ptp(after[:, :2], axis=0).max() < 0.005
    assert np.mean(np.abs(trace.array("cross_track_m")[:arrived])) < 0.02


def test_a_blocked_path_stops_the_car_before_the_obstacle_and_it_goes_on_once_clear():
    start = np.array([-8.0, 2.0, 0.0])
    ref = reference_path(straight_path((-8.0, 2.0), 0.0, 6.0), WHEELBASE_M)
    blocked = {"on": True}

    def clear(poses):  # a player standing at x = -5 until told to go
        front = poses[:, 0] + ballbot_robot().footprint_m[1]
        return ~(blocked["on"] & (front > -5.0) & (poses[:, 0] < -4.6))

    def release(robot, follower):
        if robot.now_s() > 8.0:
            blocked["on"] = False

    follower = PathFollower(ref, Stanley(), PARAMS, clear=clear)
    trace = run_follower(kinematic_robot(start), follower, before_step=release)
    pose, t = trace.array("pose"), trace.array("t_s")
    waiting = (t > 5.0) & (t < 8.0)
    assert all(s is FollowStatus.BLOCKED for s, w in zip(trace.status, waiting, strict=True) if w)
    front = pose[:, 0] + ballbot_robot().footprint_m[1]
    assert front[t < 8.0].max() < -5.0  # stopped short of it
    assert np.abs(trace.array("speed_mps")[waiting]).max() < 0.02
    assert trace.status[-1] is FollowStatus.ARRIVED  # and on to the goal once it went


def test_off_the_path_asks_for_a_replan_and_commands_a_stop():
    start = np.array([-8.0, 2.5, 0.0])  # half a metre beside the path
    ref = reference_path(straight_path((-8.0, 2.0), 0.0, 4.0), WHEELBASE_M)
    trace = run_follower(kinematic_robot(start), PathFollower(ref, Stanley(), PARAMS))
    assert trace.status[-1] is FollowStatus.OFF_PATH
    assert trace.command[-1][0] == 0.0


def test_a_speed_reading_that_flickers_at_standstill_does_not_keep_it_from_arriving():
    """Stopped on an encoder count's edge, the reading shows 0.07 m/s now and then."""
    start = np.array([-8.0, 2.0, 0.0])
    ref = reference_path(straight_path((-8.0, 2.0), 0.0, 2.0), WHEELBASE_M)
    follower = PathFollower(ref, Stanley(), PARAMS)
    robot = kinematic_robot(start)
    from ballbot.hal.messages import DriveCommand, Odometry

    statuses = []
    while robot.now_s() < 12.0 and FollowStatus.ARRIVED not in statuses:
        event = robot.next_event(0.02)
        if not isinstance(event, Odometry):
            continue
        flicker = 0.07 if round(event.t_s * 50) % 4 == 0 else 0.0
        speed = event.speed_mps if abs(event.speed_mps) > 0.01 else flicker
        command = follower.step(event.t_s, robot.pose(), speed)
        robot.send_drive(
            DriveCommand(speed_mps=command.speed_mps, steering_rad=command.steering_rad)
        )
        statuses.append(command.status)
    assert FollowStatus.ARRIVED in statuses


def test_an_obstacle_that_appears_ahead_slows_the_car_smoothly_to_a_stop_short_of_it():
    """A player steps in 1.5 m ahead at cruise speed: a smooth stop short of it.

    The car brakes within its deceleration limit and stands at least the stop gap short of the
    first pose that is not clear, then goes on once clear.
    """
    start = np.array([-8.0, 2.0, 0.0])
    ref = reference_path(straight_path((-8.0, 2.0), 0.0, 8.0), WHEELBASE_M)
    front_m = ballbot_robot().footprint_m[1]
    state = {"wall": None, "gone": False}

    def clear(poses):
        if state["wall"] is None or state["gone"]:
            return np.ones(len(poses), bool)
        return poses[:, 0] + front_m < state["wall"]

    def appear(robot, follower):
        x = robot.pose()[0]
        if state["wall"] is None and x > -5.0:
            state["wall"] = x + front_m + 1.5  # a player steps in 1.5 m ahead of the bumper
        if robot.now_s() > 12.0:
            state["gone"] = True

    follower = PathFollower(ref, Stanley(), PARAMS, clear=clear)
    trace = run_follower(kinematic_robot(start), follower, before_step=appear)
    t, pose = trace.array("t_s"), trace.array("pose")
    speed = trace.array("command")[:, 0]
    before = t < 12.0
    wall = state["wall"]
    assert wall is not None
    gap = wall - (pose[before, 0].max() + front_m)
    assert PARAMS.stop_gap_m - 0.03 <= gap <= PARAMS.stop_gap_m + 0.3
    # the car's own deceleration, over 0.1 s (the encoder's coarse reading makes the command
    # flicker by a few cm/s from step to step)
    x = pose[before, 0]
    true_speed = np.diff(x[::5]) / np.diff(t[before][::5])
    assert (np.diff(true_speed) / 0.1).min() >= -1.5 * PARAMS.limits.decel_mps2  # no slam
    assert speed.max() > 0.9  # it was at cruise speed when the player stepped in
    assert FollowStatus.BLOCKED in trace.status
    assert trace.status[-1] is FollowStatus.ARRIVED
