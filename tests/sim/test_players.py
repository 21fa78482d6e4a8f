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
