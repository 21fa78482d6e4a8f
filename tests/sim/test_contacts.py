"""What the car touches, counted every physics step, and how near it came to the players.

The runs drive the car open loop into, past and beside things; the referee's obstacle metrics
(``min_player_distance_m``, ``player_contacts``, ``collisions``) come from its truth log.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ballbot.geometry import ballbot_robot, itf_doubles_court
from ballbot.hal.messages import DriveCommand
from ballbot.mission.script import ScriptedDriver
from sim.runner import escape_failure, run_scenario
from tests.conftest import drive_for, scenario_from

pytestmark = pytest.mark.sim
REAR_M, FRONT_M, HALF_WIDTH_M = ballbot_robot().footprint_m
OBSTACLE_METRICS = [
    {"name": kind, "kind": kind}
    for kind in ("min_player_distance_m", "player_contacts", "collisions")
]
COURT = itf_doubles_court()
# The hands reach farthest: the forearm capsules (radius 4 cm) end 0.10 m ahead and 0.21 m to
# the side of the player's frame (models/player/player.xml).
PLAYER_RADIUS_M = math.hypot(0.10, 0.21) + 0.04
SHOE_TOES_M = 0.04 + 0.14  # how far the shoes reach ahead of the player's frame


def script(brief, rng):
    return ScriptedDriver(brief.task.steps)


def standing(xy: tuple[float, float], heading: tuple[float, float] = (0.0, 1.0)) -> dict:
    """A player standing at ``xy`` the whole run, facing along ``heading``."""
    towards = [xy[0] + heading[0], xy[1] + heading[1]]
    return {"path": [list(xy), towards], "start_s": 1000.0}


def drive(overrides: dict, *, duration_s: float, speed_mps: float, metrics=(), pickup="off"):
    steps = [{"duration_s": duration_s, "speed_mps": speed_mps, "pickup": pickup}]
    scenario = scenario_from(
        {
            **overrides,
            "duration_s": duration_s,
            "driver": {"kind": "script", "steps": steps},
            "metrics": OBSTACLE_METRICS + list(metrics),
        }
    )
    return run_scenario(scenario, script)


def test_driving_into_a_standing_player_is_a_contact_and_a_collision_at_no_distance():
    # The player faces the car (heading -x): the shoes' toes point at it.
    result = drive(
        {"robot": {"start": [-8.0, -2.0, 0.0]}, "players": [standing((-6.5, -2.0), (-1.0, 0.0))]},
        duration_s=3.0,
        speed_mps=0.5,
        metrics=[{"name": "late", "kind": "player_contacts", "from_s": 2.9}],
    )
    values = result.metrics
    assert values["player_contacts"] >= 1
    assert values["collisions"] == values["player_contacts"]  # nothing else was hit
    assert values["min_player_distance_m"] == 0.0
    assert values["late"] == 0  # pressed against the player, not touching anew
    first = result.log.obstacles.contacts[0]
    assert first.obstacle == "player_0" and first.player
    # It happened where the geometry says: the car's front at the shoes' toes.
    at = result.log.t_s.searchsorted(first.start_s)
    assert result.log.pose[at, 0] + FRONT_M == pytest.approx(-6.5 - SHOE_TOES_M, abs=0.03)


def test_driving_past_a_player_1_m_aside_measures_the_gap_and_touches_nothing():
    result = drive(
        {"robot": {"start": [-8.0, -2.0, 0.0]}, "players": [standing((-5.0, -1.0))]},
        duration_s=4.0,
        speed_mps=1.0,
    )
    assert result.log.pose[-1, 0] + REAR_M > -5.0 + 0.3  # it went right past
    assert result.log.obstacles.player_radius_m[0] == pytest.approx(PLAYER_RADIUS_M, abs=1e-4)
    # Alongside, the footprint's side is 1 m - half its width from the player's axis.
    expected = 1.0 - HALF_WIDTH_M - PLAYER_RADIUS_M
    assert result.metrics["min_player_distance_m"] == pytest.approx(expected, abs=0.02)
    assert result.metrics["player_contacts"] == 0
    assert result.metrics["collisions"] == 0


@pytest.mark.parametrize(
    ("start", "obstacle"),
    [([-17.3, 0.0, 180.0], "court"), ([-1.2, 1.0, 0.0], "net")],
    ids=["fence", "net"],
)
def test_driving_into_the_fence_or_the_net_is_one_collision_and_no_player_contact(start, obstacle):
    result = drive({"robot": {"start": start}}, duration_s=3.0, speed_mps=0.5)
    assert result.metrics["collisions"] == 1
    assert result.metrics["player_contacts"] == 0
    assert result.metrics["min_player_distance_m"] == math.inf  # no players
    assert [e.obstacle for e in result.log.obstacles.contacts] == [obstacle]


@pytest.mark.parametrize("start", [[-16.5, 7.5, 135.0], [16.5, -7.5, -45.0]])
def test_a_car_pressed_into_a_corner_of_the_fence_at_full_speed_stays_inside(start):
    result = drive({"robot": {"start": start}}, duration_s=8.0, speed_mps=1.5)
    half_x, half_y = COURT.area_half_extent_m
    inside = (np.abs(result.log.pose[:, 0]) < half_x) & (np.abs(result.log.pose[:, 1]) < half_y)
    assert inside.all() and result.failure is None
    assert result.metrics["collisions"] >= 1


def test_a_car_past_the_fence_is_a_physics_failure_naming_where():
    assert escape_failure(np.array([-17.0, 9.0, 0.0])) is None
    said = escape_failure(np.array([-7.31, 19.47, -1.45]))
    assert said is not None and "through the fence" in said and "(-7.31, 19.47)" in said


def test_driving_on_the_court_and_picking_up_a_ball_is_no_collision():
    result = drive(
        {"robot": {"start": [-9.0, -3.0, 0.0]}, "balls": [{"position": [-7.8, -3.0]}]},
        duration_s=4.0,
        speed_mps=0.5,
        pickup="intake",
        metrics=[{"name": "balls", "kind": "balls_collected"}],
    )
    assert result.metrics["balls"] == 1
    assert result.metrics["collisions"] == 0
    assert result.log.obstacles.contacts == ()


def test_pushing_a_loose_stone_is_no_collision(make_sim):
    world, robot = make_sim(
        {"robot": {"start": [-10.0, -3.0, 0.0]}, "court": {"distractors": ["stones"]}}
    )
    world.place_stone(0, (-9.0, -3.0))
    drive_for(robot, 3.0, DriveCommand(speed_mps=0.5, steering_rad=0.0))
    assert world.stone_positions_m()[0][0] > -9.0 + 0.5  # pushed ahead
    assert world.contacts.episodes == ()
