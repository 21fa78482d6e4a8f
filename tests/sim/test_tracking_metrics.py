"""The referee's path-tracking metrics, from a truth log and the paths the stack followed."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ballbot.geometry import ballbot_robot
from ballbot.mission.driver import Tracking
from ballbot.scenario import MetricConfig, MetricKind
from sim.referee import TruthLog, compute_metrics

WHEELBASE_M = ballbot_robot().wheelbase_m
KINDS = (
    MetricKind.CROSS_TRACK_MEAN,
    MetricKind.CROSS_TRACK_MAX,
    MetricKind.GOAL_POSITION_ERROR,
    MetricKind.GOAL_HEADING_ERROR,
    MetricKind.ARRIVED,
)


def straight_tracking(path_id: int = 0, *, arrived: bool = False) -> Tracking:
    """A 10 m path along y = 0, heading +x, its goal at x = 10."""
    x = np.linspace(0.0, 10.0, 501)
    poses = np.column_stack([x, np.zeros_like(x), np.zeros_like(x)])
    return Tracking(
        path_id=path_id,
        poses=poses,
        reverse=np.zeros(len(x), bool),
        front=poses[:, :2] + [WHEELBASE_M, 0.0],
        goal_pose=poses[-1],
        status="arrived" if arrived else "following",
        arrived=arrived,
    )


def log_of(pose, speed, path_id, arrived, paths) -> TruthLog:
    n = len(pose)
    return TruthLog(
        t_s=np.arange(n) / 50.0,
        pose=np.asarray(pose, float),
        speed_mps=np.asarray(speed, float),
        commanded_speed_mps=np.asarray(speed, float),
        encoder_distance_m=np.zeros(n),
        balls_m=np.zeros((n, 0, 3)),
        balls_held=np.zeros((n, 0), bool),
        ball_in_front=np.zeros((n, 0), bool),
        tracking_id=np.asarray(path_id, int),
        tracking_arrived=np.asarray(arrived, bool),
        paths=paths,
    )


def metrics(log: TruthLog) -> dict[str, float]:
    configs = tuple(MetricConfig(name=k.value, kind=k, from_s=0.0, to_s=1e3) for k in KINDS)
    return compute_metrics(configs, log)


def test_a_car_driving_5_cm_beside_the_path_is_5_cm_off_and_its_goal_error_is_measured():
    n = 400
    x = np.linspace(0.0, 9.9, n)
    pose = np.column_stack([x, np.full(n, 0.05), np.zeros(n)])
    speed = np.r_[np.ones(n - 50), np.zeros(50)]  # stopped for the last second, arrived
    arrived = np.r_[np.zeros(n - 40, bool), np.ones(40, bool)]
    values = metrics(log_of(pose, speed, np.zeros(n), arrived, {0: straight_tracking()}))
    assert values["cross_track_mean"] == pytest.approx(0.05, abs=1e-9)
    assert values["cross_track_max"] == pytest.approx(0.05, abs=1e-9)
    assert values["goal_position_error"] == pytest.approx(math.hypot(0.1, 0.05))
    assert values["goal_heading_error"] == pytest.approx(0.0)
    assert values["arrived"] == 1.0


def test_the_front_axle_is_measured_going_forwards_and_a_heading_error_shows():
    # On the path's line with the rear axle but turned 10 degrees: the front axle is off.
    n = 100
    pose = np.column_stack([np.linspace(1, 3, n), np.zeros(n), np.full(n, math.radians(10))])
    values = metrics(log_of(pose, np.ones(n), np.zeros(n), np.zeros(n), {0: straight_tracking()}))
    assert values["cross_track_mean"] == pytest.approx(WHEELBASE_M * math.sin(math.radians(10)))
    assert values["arrived"] == 0.0


def test_standing_still_and_no_path_are_left_out_and_no_path_at_all_is_null():
    n = 100
    pose = np.column_stack([np.linspace(0, 2, n), np.full(n, 0.3), np.zeros(n)])
    ids = np.r_[np.full(50, -1), np.zeros(50)]  # no plan yet for the first half
    speed = np.r_[np.ones(50), np.zeros(50)]  # and standing still once it has one
    values = metrics(log_of(pose, speed, ids, np.zeros(n), {0: straight_tracking()}))
    assert math.isnan(values["cross_track_mean"])
    nothing = metrics(log_of(pose, np.ones(n), np.full(n, -1), np.zeros(n), {}))
    assert math.isnan(nothing["cross_track_mean"]) and math.isnan(nothing["goal_position_error"])
