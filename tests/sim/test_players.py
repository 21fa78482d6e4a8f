import math

import pytest

from ballbot.scenario import PlayerConfig
from sim.players import player_pose


def player(loop=False, start_s=0.0):
    return PlayerConfig(
        path_m=((0.0, 0.0), (3.0, 0.0), (3.0, 4.0)), speed_mps=1.0, start_s=start_s, loop=loop
    )


def test_player_walks_the_path_at_its_speed_then_stands():
    assert player_pose(player(), 1.5)[:2] == pytest.approx((1.5, 0.0))
    x, y, heading = player_pose(player(), 5.0)
    assert (x, y) == pytest.approx((3.0, 2.0))
    assert heading == pytest.approx(math.pi / 2)
    assert player_pose(player(), 100.0)[:2] == pytest.approx((3.0, 4.0))


def test_player_waits_for_its_start_and_loops_back():
    assert player_pose(player(start_s=2.0), 1.0)[:2] == pytest.approx((0.0, 0.0))
    # Loop: 3 + 4 + 5 (back to the start) = 12 m round.
    assert player_pose(player(loop=True), 12.0 + 1.0)[:2] == pytest.approx((1.0, 0.0))


@pytest.mark.parametrize("loop", [False, True])
def test_a_player_of_one_point_stands_there_facing_its_heading(loop):
    standing = PlayerConfig(
        path_m=((-3.0, 1.0),), speed_mps=1.0, start_s=0.0, loop=loop, heading_rad=1.2
    )
    for t_s in (0.0, 5.0, 500.0):
        assert player_pose(standing, t_s) == pytest.approx((-3.0, 1.0, 1.2))


@pytest.mark.sim
def test_a_players_body_radius_is_the_farthest_any_part_reaches_sideways():
    """Against rays cast at the player's axis from all round, at every height, 1 m out."""
    import mujoco
    import numpy as np

    from sim.players import body_radius_m
    from sim.scene import model_path

    model = mujoco.MjModel.from_xml_path(str(model_path("player")))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    radius = body_radius_m(model, data, model.body("player").id)
    reach = 0.0
    hit = np.zeros(1, dtype=np.int32)
    for z in np.arange(0.0, 1.9, 0.01):
        for angle in np.radians(np.arange(0.0, 360.0, 1.0)):
            out = np.array([math.cos(angle), math.sin(angle), 0.0])
            travelled = mujoco.mj_ray(model, data, out + [0, 0, z], -out, None, 1, -1, hit)
            if travelled >= 0.0:
                reach = max(reach, 1.0 - travelled)
    assert radius == pytest.approx(reach, abs=0.002)
    assert radius > 0.26  # the hands, beyond the shoes' 0.25 m
