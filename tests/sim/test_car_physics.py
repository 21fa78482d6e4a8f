"""The car's physics against the paper and the geometry: steering, speed, encoder, gyro."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ballbot.geometry import ballbot_robot
from ballbot.hal.messages import DriveCommand
from sim.referee import circle_fit_radius_m
from tests.conftest import drive_for

pytestmark = pytest.mark.sim
ROBOT = ballbot_robot()
OPEN_FLOOR = {"robot": {"start": [-9.0, 0.0, 0.0]}}


@pytest.mark.parametrize("side", [1.0, -1.0], ids=["left", "right"])
def test_full_lock_circle_has_the_papers_0_70_m_radius(make_sim, side):
    """Full-lock circle at 0.5 m/s has radius 0.70 m +/- 5% (paper §V-A), both ways."""
    world, robot = make_sim(OPEN_FLOOR)
    command = DriveCommand(speed_mps=0.5, steering_rad=side * ROBOT.max_steering_rad)
    drive_for(robot, 2.0, command)  # speed up and settle on the circle
    points = []
    drive_for(robot, 9.0, command, lambda _: points.append(world.car_pose()[:2]))
    assert circle_fit_radius_m(np.array(points)) == pytest.approx(0.70, rel=0.05)
    assert np.sign(world.car_yaw_rate_radps()) == side


def test_one_metre_per_second_is_reached_and_held_within_5_percent(make_sim):
    world, robot = make_sim(OPEN_FLOOR)
    command = DriveCommand(speed_mps=1.0, steering_rad=0.0)
    drive_for(robot, 1.5, command)
    speeds = []
    drive_for(robot, 3.0, command, lambda _: speeds.append(world.car_speed_mps()))
    assert min(speeds) >= 0.95 and max(speeds) <= 1.05
    assert np.mean(speeds) == pytest.approx(1.0, abs=0.01)


@pytest.mark.parametrize("steering_deg", [-20.0, -8.0, 5.0, 15.0, 20.16])
def test_front_wheels_follow_ackermann_geometry(make_sim, steering_deg):
    world, robot = make_sim(OPEN_FLOOR)
    drive_for(robot, 1.5, DriveCommand(speed_mps=0.2, steering_rad=math.radians(steering_deg)))
    left, right = world.front_wheel_angles_rad()
    ideal_left, ideal_right = ROBOT.ackermann_wheel_angles_rad(world.steering_angle_rad())
    assert math.degrees(left) == pytest.approx(math.degrees(ideal_left), abs=0.5)
    assert math.degrees(right) == pytest.approx(math.degrees(ideal_right), abs=0.5)
    inner, outer = (left, right) if steering_deg > 0 else (right, left)
    assert abs(inner) > abs(outer)


def test_encoder_distance_matches_the_true_distance_within_quantization(make_sim):
    world, robot = make_sim(OPEN_FLOOR)
    start = world.car_pose()[:2]
    drive_for(robot, 4.0, DriveCommand(speed_mps=0.6, steering_rad=0.0))
    odometry = drive_for(robot, 2.0, DriveCommand(speed_mps=0.0, steering_rad=0.0))
    true_m = float(np.hypot(*(world.car_pose()[:2] - start)))
    assert true_m > 2.0
    quantum_m = 1.0 / ROBOT.encoder_counts_per_m
    assert abs(odometry[-1].distance_m - true_m) <= quantum_m + 0.002
    assert odometry[-1].encoder_count == math.floor(odometry[-1].distance_m * 204 + 1e-9)


def test_gyro_reads_the_true_yaw_rate_plus_noise_and_bias(make_sim):
    world, robot = make_sim(OPEN_FLOOR)
    command = DriveCommand(speed_mps=0.5, steering_rad=0.3)
    drive_for(robot, 2.0, command)
    errors = []
    drive_for(
        robot, 4.0, command, lambda o: errors.append(o.yaw_rate_radps - world.car_yaw_rate_radps())
    )
    gyro = robot.config.gyro
    assert abs(np.mean(errors)) < 4 * gyro.initial_bias_std_radps + 0.01
    assert np.std(errors) == pytest.approx(gyro.noise_std_radps, rel=0.3)


def test_car_rests_on_its_wheels_at_rear_axle_height_zero(make_sim):
    world, robot = make_sim(OPEN_FLOOR)
    drive_for(robot, 1.0, DriveCommand(speed_mps=0.0, steering_rad=0.0))
    z_m = world.data.xpos[world.model.body("car/chassis").id][2]
    assert abs(z_m) < 0.002
    assert world.car_pose() == pytest.approx(np.array([-9.0, 0.0, 0.0]), abs=1e-3)
