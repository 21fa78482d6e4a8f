"""The car's physics against the paper and the geometry: steering, tyres, speed, encoder, gyro."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ballbot.geometry import ballbot_robot
from ballbot.hal.messages import DriveCommand
from sim.referee import circle_fit_radius_m
from sim.world import TyreParams
from tests.conftest import drive_for

pytestmark = pytest.mark.sim
ROBOT = ballbot_robot()
OPEN_FLOOR = {"robot": {"start": [-9.0, 0.0, 0.0]}}
G_MPS2 = 9.81


def full_lock_circle(make_sim, speed_mps, side=1.0):
    """(radius_m, mean lateral acceleration m/s^2) of the settled full-lock circle."""
    world, robot = make_sim(OPEN_FLOOR)
    command = DriveCommand(speed_mps=speed_mps, steering_rad=side * ROBOT.max_steering_rad)
    drive_for(robot, 3.0, command)  # speed up and settle on the circle
    points, lateral = [], []

    def record(_):
        points.append(world.car_pose()[:2])
        lateral.append(world.car_speed_mps() * world.car_yaw_rate_radps())

    drive_for(robot, max(4.0, 3.5 / speed_mps), command, record)
    assert np.sign(world.car_yaw_rate_radps()) == side
    return circle_fit_radius_m(np.array(points)), abs(float(np.mean(lateral)))


@pytest.mark.parametrize("side", [1.0, -1.0], ids=["left", "right"])
def test_full_lock_circle_has_the_papers_0_70_m_radius(make_sim, side):
    """Full-lock circle at 0.25 m/s has radius 0.70 m +/- 5% (paper §V-A), both ways.

    At a walking pace (0.009 g) the tyres barely slip: this is the kinematic radius.
    """
    radius_m, _ = full_lock_circle(make_sim, 0.25, side)
    assert radius_m == pytest.approx(0.70, rel=0.05)


def test_the_full_lock_circle_widens_with_speed_as_the_tyres_take_slip_angles(make_sim):
    """Understeer: measured 0.702 m at 0.25 m/s, 0.719 m at 1 m/s, 0.790 m at 2 m/s (+12.5%)."""
    radii = [full_lock_circle(make_sim, v)[0] for v in (0.25, 1.0, 2.0)]
    assert radii[0] < radii[1] < radii[2]
    assert 1.08 < radii[2] / radii[0] < 1.18


def test_the_rear_slip_angle_is_the_lateral_acceleration_over_the_cornering_stiffness(make_sim):
    """Rear tyres, unsteered: alpha_r = a_y / (mu C_Sr g) (single-track tyre), within 20%.

    Measured at 2 m/s: 0.119 rad against 0.105 predicted (the four-wheel geometry at full lock
    loads the rear axle a little more than a bicycle would).
    """
    world, robot = make_sim(OPEN_FLOOR)
    command = DriveCommand(speed_mps=2.0, steering_rad=ROBOT.max_steering_rad)
    drive_for(robot, 3.0, command)
    samples = []
    drive_for(
        robot,
        2.0,
        command,
        lambda _: samples.append((*world.rear_axle_velocity_mps(), world.car_yaw_rate_radps())),
    )
    vx, vy, yaw = np.mean(samples, axis=0)
    slip_rad = math.atan2(-vy, vx)
    mu = float(world.tyres.mu[2])
    predicted = vx * yaw / (mu * TyreParams().rear_cornering_stiffness_per_rad * G_MPS2)
    assert 0.05 < predicted < 0.15  # well inside the linear range, far from zero
    assert slip_rad == pytest.approx(predicted, rel=0.2)


def test_past_the_friction_limit_the_car_slides_wide(make_sim):
    """Full lock at ~4 m/s asks 2.4 g of a 0.9 friction: the car ploughs on a wide arc.

    Driven on the motor directly (past the stack's 2 m/s limit). Measured: yaw rate 1.4 rad/s
    against v / R_kin = 5.8 rad/s, the rear axle sliding outwards at ~0.5 m/s.
    """
    world, _ = make_sim(OPEN_FLOOR)
    world.set_steering(ROBOT.max_steering_rad)
    world.set_drive_duty(0.8)
    world.step(2500)
    samples = []
    for _ in range(500):
        world.step(2)
        samples.append((*world.rear_axle_velocity_mps(), world.car_yaw_rate_radps()))
    vx, vy, yaw = np.mean(samples, axis=0)
    assert vx > 3.0
    assert yaw < 0.35 * vx / ROBOT.min_turning_radius_m
    assert abs(vy) > 0.2
    assert vx * yaw < float(world.tyres.mu[0]) * G_MPS2  # the friction limit holds


def test_tyre_params_refuse_a_non_positive_value():
    with pytest.raises(ValueError, match="positive"):
        TyreParams(rear_cornering_stiffness_per_rad=0.0)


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
