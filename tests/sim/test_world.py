"""The World's named accessors, scripted players and setup errors."""

from __future__ import annotations

import pytest

from ballbot.hal.messages import DriveCommand
from tests.conftest import drive_for

pytestmark = pytest.mark.sim


def test_a_scripted_player_walks_its_path(make_sim):
    # The path stops short of the net (the scenario loader refuses a walk through it).
    world, robot = make_sim({"players": [{"path": [[-3.0, 2.0], [-0.5, 2.0]], "speed_mps": 1.0}]})
    drive_for(robot, 2.0, DriveCommand(speed_mps=0.0, steering_rad=0.0))
    body = world.model.body("player_0/").id
    assert world.data.xpos[body][:2] == pytest.approx((-1.0, 2.0), abs=0.02)


def test_a_player_standing_in_the_way_stops_the_car(make_sim):
    world, robot = make_sim(
        {
            "robot": {"start": [-8.0, -2.0, 0.0]},
            "players": [{"path": [[-6.5, -2.0], [-6.5, -1.9]], "speed_mps": 0.01}],
        }
    )
    drive_for(robot, 6.0, DriveCommand(speed_mps=0.5, steering_rad=0.0))
    # The pickup's mouth is 0.475 m ahead of the rear axle; the shoes reach 0.18 m behind x=-6.5.
    assert world.car_pose()[0] < -6.5 - 0.18 - 0.45


def test_a_ball_can_be_placed_and_given_a_velocity(make_sim):
    world, _ = make_sim({"balls": [{"position": [3.0, 3.0]}]})
    world.place_ball(0, (4.0, -1.0, 0.5), (1.0, 0.0, 0.0))
    assert world.ball_positions_m()[0] == pytest.approx((4.0, -1.0, 0.5))
    world.step(50)
    assert world.ball_positions_m()[0, 0] == pytest.approx(4.1, abs=0.01)


def test_missing_models_name_the_directory(monkeypatch, tmp_path):
    from sim import scene

    monkeypatch.setattr(scene, "MODELS_DIR", tmp_path)
    with pytest.raises(scene.ModelsNotFound, match=str(tmp_path)):
        scene.model_path("car")


def test_the_net_stops_a_fast_ball_and_the_car(make_sim):
    world, robot = make_sim(
        {"robot": {"start": [-1.2, 1.0, 0.0]}, "balls": [{"position": [-2.0, -2.0]}]}
    )
    world.place_ball(0, (-2.0, -2.0, 0.5), (15.0, 0.0, 0.0))  # a hard shot into the net
    drive_for(robot, 4.0, DriveCommand(speed_mps=0.5, steering_rad=0.0))
    assert world.ball_positions_m()[0, 0] < 0.0
    assert world.car_pose()[0] < -0.4  # the pickup's mouth is 0.475 m ahead of the rear axle


STONE_ON_THE_PATH = {
    "robot": {"start": [-10.0, -3.0, 0.0]},
    "court": {"distractors": ["stones"]},
}


@pytest.mark.parametrize("offset_y_m", [0.0, 0.12], ids=["centre", "at_the_guide"])
def test_a_stone_in_the_cars_way_is_pushed_not_a_wall(make_sim, offset_y_m):
    """Stones are loose (0.22 kg): the car pushes one on at its commanded speed."""
    world, robot = make_sim(STONE_ON_THE_PATH)
    world.place_stone(0, (-9.0, -3.0 + offset_y_m))
    start = world.stone_positions_m()[0].copy()
    drive_for(robot, 6.0, DriveCommand(speed_mps=0.5, steering_rad=0.0))
    assert world.car_pose()[0] > -10.0 + 2.5  # 2.5 m in 6 s: never stalled on the stone
    assert world.stone_positions_m()[0][0] - start[0] > 1.5  # pushed ahead, not driven through


def test_loose_stones_stay_where_they_were_placed(make_sim):
    world, robot = make_sim(STONE_ON_THE_PATH)
    start = world.stone_positions_m()
    assert len(start) == 8
    drive_for(robot, 2.0, DriveCommand(speed_mps=0.0, steering_rad=0.0))
    assert world.stone_positions_m() == pytest.approx(start, abs=1e-3)


def test_the_physics_does_not_depend_on_how_it_is_stepped(make_sim):
    """The tyres' slip law is refreshed on a fixed schedule, not once per caller's step."""
    states = []
    for chunks in ([40], [1] * 40, [3, 7, 13, 17]):
        world, _ = make_sim({"robot": {"start": [-9.0, 0.0, 0.0]}})
        world.set_drive_duty(0.3)
        world.set_steering(0.3)
        for n in chunks:
            world.step(n)
        states.append(world.data.qpos.copy())
    assert states[1] == pytest.approx(states[0], abs=1e-12)
    assert states[2] == pytest.approx(states[0], abs=1e-12)
