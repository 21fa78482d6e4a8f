"""A match in a scenario file: live windows, balls that appear later, players on a schedule."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from ballbot.config import ConfigError
from ballbot.mission.ball_boy_task import BallBoyTask
from ballbot.scenario import MatchConfig, MetricKind, PlayerConfig
from ballbot.scenario.players import player_pose
from tests.conftest import scenario_from

BALL_BOY = {"kind": "ball_boy", "park": [-0.5, -6.4, 90.0], "deliver": [-12.5, -1.0, 0.0]}
SCHEDULE = [[1.0, -4.0, 2.0], [2.0, -2.0, 2.0], [4.0, -2.0, 2.0], [5.0, -2.0, 4.0]]


def test_match_keys_load_into_si_and_stay_out_of_the_brief():
    scenario = scenario_from(
        {
            "match": {"live": [[1.0, 4.0], [6.0, 9.5]]},
            "balls": [{"position": [-3.0, 1.0], "velocity": [4.0, 0.0], "appear_s": 2.5}],
            "players": [{"schedule": SCHEDULE, "heading_deg": 90.0}],
            "driver": BALL_BOY,
            "localization": {"enabled": True},
            "sim": {"cameras": True},
            "metrics": [
                {"name": "dead", "kind": "dead_balls"},
                {"name": "retrieved", "kind": "balls_retrieved"},
                {"name": "repark_error_m", "kind": "repark_error", "last_s": 1.0},
            ],
        }
    )
    assert scenario.match == MatchConfig(live_s=((1.0, 4.0), (6.0, 9.5)))
    assert scenario.balls[0].appear_s == 2.5
    (player,) = scenario.players
    assert player.schedule_s == (1.0, 2.0, 4.0, 5.0)
    assert player.path_m[0] == (-4.0, 2.0) and player.heading_rad == pytest.approx(math.pi / 2)
    assert scenario.driver == BallBoyTask(
        park=(-0.5, -6.4, math.pi / 2), deliver=(-12.5, -1.0, 0.0)
    )
    assert [m.kind for m in scenario.metrics] == [
        MetricKind.DEAD_BALLS,
        MetricKind.BALLS_RETRIEVED,
        MetricKind.REPARK_ERROR,
    ]
    plain = replace(scenario, match=MatchConfig(), players=(), balls=())
    assert scenario.brief() == plain.brief()
    assert scenario_from({}).match == MatchConfig() and scenario_from({}).balls == ()


def scheduled(heading_rad: float = 0.0) -> PlayerConfig:
    return scenario_from(
        {"players": [{"schedule": SCHEDULE, "heading_deg": math.degrees(heading_rad)}]}
    ).players[0]


def test_a_scheduled_player_waits_moves_between_timed_points_and_stands_at_the_last():
    player = scheduled(heading_rad=1.0)
    assert player_pose(player, 0.0) == pytest.approx((-4.0, 2.0, 1.0))  # before any motion
    assert player_pose(player, 1.0) == pytest.approx((-4.0, 2.0, 0.0))  # setting off along +x
    assert player_pose(player, 1.5) == pytest.approx((-3.0, 2.0, 0.0))
    assert player_pose(player, 3.0) == pytest.approx((-2.0, 2.0, 0.0))  # waiting: as it came
    assert player_pose(player, 4.5) == pytest.approx((-2.0, 3.0, math.pi / 2))
    assert player_pose(player, 99.0) == pytest.approx((-2.0, 4.0, math.pi / 2))


def test_a_schedule_of_one_point_stands_there_facing_its_heading():
    stand = scenario_from({"players": [{"schedule": [[0.0, -3.0, 1.0]], "heading_deg": 45.0}]})
    for t_s in (0.0, 3.0):
        assert player_pose(stand.players[0], t_s) == pytest.approx((-3.0, 1.0, math.pi / 4))


@pytest.mark.parametrize(
    ("overrides", "expected"),
    [
        ({"match": {"live": [[2.0, 1.0]]}}, r"'match.live'.*window 0 \[2, 1\]: give 0 <= t0 < t1"),
        ({"match": {"live": [[1.0, 11.0]]}}, r"'match.live'.*duration \(10 s\)"),
        ({"match": {"live": [[1.0, 4.0], [3.0, 5.0]]}}, r"window 1 \[3, 5\] does not start after"),
        ({"match": {"live": [[1.0, 4.0], [4.0, 5.0]]}}, r"window 1 \[4, 5\] does not start after"),
        ({"match": {"live": [[1.0]]}}, r"'match.live'.*\[t0_s, t1_s\] rows"),
        ({"match": {"lve": []}}, r"'match.lve'.*unknown key.*did you mean 'live'"),
        ({"balls": [{"position": [1.0, 1.0], "appear_s": 10.0}]}, r"'balls\[0\].appear_s'.*end"),
        ({"balls": [{"position": [0.0, 1.0], "appear_s": 3.0}]}, r"inside the net"),
        (
            {
                "balls": [{"position": [-2.0, 2.0], "appear_s": 3.0}],
                "players": [{"schedule": SCHEDULE}],
            },
            r"'balls\[0\].appear_s'.*players\[0\] stands at \[-2.0, 2.0\] at 3 s",
        ),
        (
            {"players": [{"path": [[-3.0, 2.0]], "schedule": SCHEDULE}]},
            r"'players\[0\].schedule'.*a path or a schedule, not both",
        ),
        ({"players": [{"kit": "dark"}]}, r"'players\[0\].path'.*needs a path .* or a schedule"),
        (
            {"players": [{"schedule": [[1.0, -3.0, 2.0], [1.0, -2.0, 2.0]]}]},
            r"times must increase: 1 s \(point 1\) is not after 1 s",
        ),
        (
            {"players": [{"schedule": [[0.0, -9.0, 2.0], [1.0, -0.5, 2.0]]}]},
            r"\(leg 0\) is 8.5 m/s: faster than a sprinting player",
        ),
        (
            {"players": [{"schedule": [[0.0, -3.0, 2.0], [4.0, 3.0, 2.0]]}]},
            r"'players\[0\].schedule'.*walks through the net",
        ),
        (
            {"players": [{"schedule": [[0.0, -3.0, 2.0]], "speed_mps": 2.0}]},
            r"'players\[0\].speed_mps'.*only for a path",
        ),
        (
            {"players": [{"schedule": [[0.0, -8.0, -2.1]]}]},
            r"'players\[0\].schedule'.*stand on the robot at its start",
        ),
        (
            {"metrics": [{"name": "r", "kind": "repark_heading_error"}]},
            r"'metrics\[0\].kind'.*measures a ball boy.*kind = 'ball_boy'",
        ),
        ({"driver": {**BALL_BOY, "park": [0.0, 5.0, 0.0]}}, r"'driver.park'.*overlaps the net"),
    ],
)
def test_bad_match_keys_are_refused_by_name(overrides, expected):
    with pytest.raises(ConfigError, match=expected):
        scenario_from(overrides)


def test_balls_due_later_may_share_a_spot_with_the_robot_or_an_earlier_ball():
    """Where the car (or a ball) is then is not known at load: the twin waits for it to go."""
    scenario = scenario_from(
        {
            "balls": [
                {"position": [-7.8, -2.0], "appear_s": 2.0},  # the robot's start
                {"position": [-3.0, 0.0]},
                {"position": [-3.0, 0.0], "appear_s": 1.0},
            ]
        }
    )
    assert [b.appear_s for b in scenario.balls] == [2.0, 0.0, 1.0]
    with pytest.raises(ConfigError, match=r"balls\[1\].position.*overlaps balls\[0\]"):
        scenario_from({"balls": [{"position": [-3.0, 0.0], "appear_s": 1.0}] * 2})  # due together
