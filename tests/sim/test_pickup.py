"""The roller pickup, physically: balls driven into go up into the tube; three fill it.

The paper's pickup (§II-A2) is two horizontal rollers with a 24 cm opening: a ball anywhere
across it is drawn in, two touching balls side by side too (a funnel to a 9 cm throat jammed
such a pair and pushed it 4 m).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ballbot.hal.messages import DriveCommand, Pickup
from tests.conftest import drive_for

pytestmark = pytest.mark.sim
INTAKE = DriveCommand(speed_mps=0.5, steering_rad=0.0, pickup=Pickup.INTAKE)
STOP = DriveCommand(speed_mps=0.0, steering_rad=0.0)


def row_of_balls(count, offset_y_m=0.0):
    """Robot at x = -10 facing +x, balls 0.6 m apart from x = -9 on its line."""
    return {
        "robot": {"start": [-10.0, -3.0, 0.0]},
        "balls": [{"position": [-9.0 + 0.6 * i, -3.0 + offset_y_m]} for i in range(count)],
    }


@pytest.mark.parametrize("speed_mps", [0.3, 0.5, 1.0])
def test_a_ball_driven_into_with_rollers_on_ends_in_the_tube(make_sim, speed_mps):
    world, robot = make_sim(row_of_balls(1))
    drive_for(
        robot,
        1.3 / speed_mps + 1.0,
        DriveCommand(speed_mps=speed_mps, steering_rad=0.0, pickup=Pickup.INTAKE),
    )
    drive_for(robot, 1.0, STOP)
    assert world.balls_held().tolist() == [True]
    assert world.balls_in_robot_frame_m()[0, 2] > 0.05  # lifted off the court


@pytest.mark.parametrize("offset_y_m", [0.06, 0.08, 0.115, -0.115])
def test_a_ball_off_the_centre_line_within_the_opening_is_taken(make_sim, offset_y_m):
    """Measured at 0.5 m/s: taken up to 12.0 cm off the centre line (docs/models.md)."""
    world, robot = make_sim(row_of_balls(1, offset_y_m=offset_y_m))
    drive_for(robot, 3.6, INTAKE)
    drive_for(robot, 1.0, STOP)
    assert world.balls_held().tolist() == [True]


@pytest.mark.parametrize("offset_y_m", [0.125, -0.125])
def test_a_ball_beyond_the_24_cm_opening_is_pushed_aside_not_taken(make_sim, offset_y_m):
    world, robot = make_sim(row_of_balls(1, offset_y_m=offset_y_m))
    drive_for(robot, 3.6, INTAKE)
    drive_for(robot, 1.0, STOP)
    assert world.balls_held().tolist() == [False]
    ball = world.balls_in_robot_frame_m()[0]
    assert abs(ball[1]) > 0.12 + world.ball_radius_m  # beside the side plate, on the court
    assert ball[2] == pytest.approx(world.ball_radius_m, abs=0.003)


def side_by_side_pair(centre_y_m):
    """Two touching balls across the robot's path, their midpoint ``centre_y_m`` off its line."""
    radius = 0.0335
    return {
        "robot": {"start": [-10.0, -3.0, 0.0]},
        "balls": [{"position": [-9.0, -3.0 + centre_y_m + side * radius]} for side in (-1, 1)],
    }


@pytest.mark.parametrize("speed_mps", [0.3, 0.5, 1.0])
@pytest.mark.parametrize("centre_y_m", [0.0, 0.0335], ids=["centred", "one_on_the_line"])
def test_two_touching_balls_side_by_side_are_both_taken(make_sim, speed_mps, centre_y_m):
    world, robot = make_sim(side_by_side_pair(centre_y_m))
    command = DriveCommand(speed_mps=speed_mps, steering_rad=0.0, pickup=Pickup.INTAKE)
    drive_for(robot, 1.3 / speed_mps + 1.0, command)
    drive_for(robot, 1.0, STOP)
    assert world.balls_held().tolist() == [True, True]
    assert world.car_pose()[0] > -9.0  # driven on past where the pair lay, not pushing it


def test_a_pair_held_side_by_side_leaves_with_one_eject(make_sim):
    """Both sit in the pinch; the reversed top roller launches them together."""
    world, robot = make_sim(side_by_side_pair(0.0))
    drive_for(robot, 4.0, INTAKE)
    drive_for(robot, 1.0, STOP)
    assert world.balls_held().sum() == 2
    drive_for(robot, 3.0, DriveCommand(speed_mps=0.0, steering_rad=0.0, pickup=Pickup.EJECT))
    assert world.balls_held().sum() == 0
    assert (world.balls_in_robot_frame_m()[:, 0] > 0.4 + 0.2).all()


def test_a_ball_against_the_net_is_taken_driving_along_the_net(make_sim):
    """The side plate runs 1 cm from the net; the ball lies at the net's foot, 10 cm off centre."""
    net_half_thickness_m, radius = 0.01, 0.0335
    ball_x_m = -(net_half_thickness_m + radius + 0.0001)
    world, robot = make_sim(
        {"robot": {"start": [-0.5, 1.0, 90.0]}, "balls": [{"position": [ball_x_m, 2.0]}]}
    )
    clearance_m = 0.01
    world.place_car((-(0.125 + net_half_thickness_m + clearance_m), 1.0, math.pi / 2))
    assert abs(world.balls_in_robot_frame_m()[0, 1]) > 0.09
    drive_for(robot, 4.0, INTAKE)
    drive_for(robot, 1.0, STOP)
    assert world.balls_held().tolist() == [True]


def test_without_rollers_the_ball_is_pushed_not_taken(make_sim):
    world, robot = make_sim(row_of_balls(1))
    drive_for(robot, 4.0, DriveCommand(speed_mps=0.5, steering_rad=0.0))
    assert world.balls_held().tolist() == [False]


def test_three_balls_fill_the_pickup_and_a_fourth_is_not_taken(make_sim):
    world, robot = make_sim(row_of_balls(4))
    drive_for(robot, 8.0, INTAKE)
    drive_for(robot, 2.0, DriveCommand(speed_mps=-0.4, steering_rad=0.0))
    drive_for(robot, 1.0, STOP)
    held = world.balls_held()
    assert held.sum() == 3
    assert not held[3]  # the last one in the row
    assert world.ball_positions_m()[3, 2] == pytest.approx(world.ball_radius_m, abs=0.003)


@pytest.mark.parametrize("count", [1, 3])
def test_eject_launches_one_ball_forward(make_sim, count):
    world, robot = make_sim(row_of_balls(count))
    drive_for(robot, 3.0 + 1.2 * count, INTAKE)
    drive_for(robot, 1.0, STOP)
    assert world.balls_held().sum() == count
    drive_for(robot, 3.0, DriveCommand(speed_mps=0.0, steering_rad=0.0, pickup=Pickup.EJECT))
    held = world.balls_held()
    assert held.sum() == count - 1
    ejected = world.balls_in_robot_frame_m()[~held]
    assert ejected[0, 0] > 0.4 + 0.3  # rolled at least 30 cm beyond the pickup's mouth
    assert abs(ejected[0, 1]) < 0.15 and ejected[0, 2] == pytest.approx(0.0335, abs=0.003)


def test_ball_rebounds_within_the_itf_range_from_254_cm(make_sim):
    world, robot = make_sim({"balls": [{"position": [5.0, 3.0]}]})
    radius = world.ball_radius_m
    world.place_ball(0, (5.0, 3.0, 2.54 + radius))
    heights, falling_seen = [], False
    while world.time_s < 3.0:
        world.step(1)
        z = world.ball_positions_m()[0, 2] - radius
        vz = world.data.qvel[
            world.model.jnt_dofadr[world.model.body_jntadr[world.model.body("ball_0/ball").id]] + 2
        ]
        falling_seen |= z < 0.01
        if falling_seen:
            heights.append(z)
            if vz < 0 and max(heights) > 0.5:
                break
    assert 1.35 <= max(heights) <= 1.47
    assert np.isfinite(heights).all()
