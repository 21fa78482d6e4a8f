import math

import numpy as np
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


def walker(give_way_m: float) -> PlayerConfig:
    """Walking +x at 1 m/s along y = 0 from x = -4, through where the tests put the car."""
    return PlayerConfig(
        path_m=((-4.0, 0.0), (4.0, 0.0)),
        speed_mps=1.0,
        start_s=0.0,
        loop=False,
        give_way_m=give_way_m,
    )


def walk(clocks, car_pose, t0_s: float, t1_s: float, dt_s: float = 0.01) -> list:
    return [clocks.poses(t, np.asarray(car_pose))[0] for t in np.arange(t0_s, t1_s, dt_s)]


def test_a_player_who_gives_way_stops_short_of_the_car_and_goes_on_late_once_it_moves():
    from sim.obstacle_metrics import footprint_gap_m
    from sim.players import PlayerClocks

    radius_m = 0.3
    clocks = PlayerClocks((walker(0.4),), (radius_m,))
    car = (0.0, 0.0, math.pi / 2)  # across the player's way, at x = 0
    poses = np.array(walk(clocks, car, 0.0, 10.0))
    gaps = footprint_gap_m(np.array([car]), poses[None, :, :2], np.full(len(poses), radius_m))[0]
    assert gaps.min() == pytest.approx(0.4, abs=0.011)  # stopped within a step of 0.4 m
    assert poses[-1][0] == pytest.approx(poses[-300][0])  # and stands there
    assert clocks.late_s[0] > 6.0
    late_s = clocks.late_s[0]
    # The car drives off: the player walks on, their script that much late.
    walk(clocks, (0.0, 5.0, math.pi / 2), 10.0, 20.0)
    assert clocks.late_s[0] == pytest.approx(late_s)
    assert clocks.poses(20.0, np.array([0.0, 5.0, 0.0]))[0][:2] == pytest.approx(
        player_pose(walker(0.4), 20.0 - late_s)[:2]
    )


def test_a_player_who_does_not_give_way_walks_through_the_car():
    from sim.players import PlayerClocks

    clocks = PlayerClocks((walker(0.0),), (0.3,))
    poses = walk(clocks, (0.0, 0.0, math.pi / 2), 0.0, 8.0)
    assert poses[-1][:2] == pytest.approx(player_pose(walker(0.0), 7.99)[:2])
    assert clocks.late_s[0] == 0.0


def test_a_player_who_gives_way_still_walks_away_from_a_car_behind_them():
    from sim.players import PlayerClocks

    clocks = PlayerClocks((walker(0.5),), (0.3,))
    walk(clocks, (-4.6, 0.0, 0.0), 0.0, 0.1)  # the car's nose 0.1 m behind their start
    poses = walk(clocks, (-4.6, 0.0, 0.0), 0.1, 3.0)
    assert clocks.late_s[0] == 0.0
    assert poses[-1][0] == pytest.approx(-4.0 + 2.99, abs=0.011)


@pytest.mark.sim
@pytest.mark.parametrize("give_way_m", [0.0, 0.3])
def test_in_the_twin_a_player_walks_into_a_parked_car_unless_they_give_way(give_way_m):
    from ballbot.mission.script import ScriptedDriver
    from sim.runner import run_scenario
    from tests.conftest import scenario_from

    player_table = {"path": [[-9.0, -2.0], [-5.0, -2.0]], "speed_mps": 1.2}
    if give_way_m:
        player_table["give_way_m"] = give_way_m
    scenario = scenario_from(
        {
            "robot": {"start": [-7.0, -2.2, 90.0]},
            "players": [player_table],
            "duration_s": 6.0,
            "driver": {"kind": "script", "steps": [{"duration_s": 6.0, "speed_mps": 0.0}]},
            "metrics": [
                {"name": "player_contacts", "kind": "player_contacts"},
                {"name": "gap", "kind": "min_player_distance_m"},
            ],
        }
    )
    result = run_scenario(scenario, lambda brief, rng: ScriptedDriver(brief.task.steps))
    if give_way_m:
        assert result.metrics["player_contacts"] == 0
        assert result.metrics["gap"] == pytest.approx(give_way_m, abs=0.03)
    else:
        assert result.metrics["player_contacts"] >= 1
        assert result.metrics["gap"] == 0.0
