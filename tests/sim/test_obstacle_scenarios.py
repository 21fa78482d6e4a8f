"""Players seen in stereo and driven round, end to end in the twin.

The whole stack runs: the renders at 15 Hz, the particle filter, the obstacle detector, tracker
and live layer, the lattice planner and Stanley. The referee measures from truth: the least
distance from the car's footprint to any player's body, the contacts, the path driven.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from ballbot.cli.compose import make_driver
from ballbot.scenario import load_scenario
from sim.runner import RunResult, run_scenario

pytestmark = [pytest.mark.sim, pytest.mark.render]
SCENARIOS = Path(__file__).parent.parent.parent / "scenarios"


def run(name: str, seed: int | None = None):
    result = run_scenario(load_scenario(SCENARIOS / f"{name}.toml"), make_driver, seed=seed)
    failed = [v.criterion.name for v in result.verdicts if not v.passed]
    assert result.success, (failed, result.metrics)
    assert result.metrics["min_player_distance_m"] >= 0.5
    assert result.metrics["player_contacts"] == 0 and result.metrics["collisions"] == 0
    return result


@pytest.mark.parametrize("seed", [None, 11])
def test_a_player_standing_on_the_way_is_driven_round_and_the_ball_taken(seed):
    log = run("avoid_player_standing", seed).log
    assert np.abs(log.pose[:, 1] + 3.0).max() > 0.6  # round, not through


def test_a_player_walking_across_is_waited_for_or_driven_round():
    result = run("avoid_player_crossing")
    log = result.log
    crossing = (log.t_s > 2.5) & (log.t_s < 5.0)  # while the player crosses the way
    assert np.abs(log.speed_mps[crossing]).min() < 0.5  # it gave way


def test_a_player_who_walks_off_frees_the_direct_way():
    result = run("player_leaves")
    assert result.metrics["distance_m"] <= 5.6  # the detour round the player is 6.2 m


def standing_variant(tmp_path: Path, seed: int, start, player: str, goal) -> RunResult:
    """``avoid_player_standing`` run on ``seed`` with another start, player and goal pose.

    The car is put down 3 cm and 1 deg off the mark it is told; the ball is out of the way.
    """
    x, y, deg = start
    text = (SCENARIOS / "avoid_player_standing.toml").read_text()
    for old, new in (
        ("start = [-9.03, -2.97, 1.0]", f"start = [{x}, {y}, {deg + 1.0}]"),
        (
            "parked_at = [-9.0, -3.0, 0.0]",
            f"parked_at = [{round(x - 0.03, 4)}, {round(y + 0.03, 4)}, {deg}]",
        ),
        ("path = [[-6.3, -3.0]]", player),
        ("position = [-3.5, -3.0]", "position = [-3.5, -6.0]"),
        ("ball = [-3.5, -3.0]", f"goal = {list(goal)}"),
    ):
        text = text.replace(old, new)
    path = tmp_path / "variant.toml"
    path.write_text(text)
    return run_scenario(load_scenario(path), make_driver, seed=seed)


@pytest.mark.parametrize("seed", [12, 101])
def test_a_goal_beyond_a_player_is_reached_round_the_player(tmp_path, seed):
    """A new user's case: a goal pose 3 m past a player standing in the way, facing across.

    Close by and turning away, the car sees the player run off the image and out of view; it
    keeps the player and goes round, never inside its half metre.
    """
    result = standing_variant(
        tmp_path, seed, (-8.0, -4.5, 90.0), "path = [[-8.0, -1.5]]", (-8.0, 1.5, 90.0)
    )
    assert result.metrics["arrived"] == 1.0
    assert result.metrics["min_player_distance_m"] >= 0.5
    assert result.metrics["player_contacts"] == 0


def test_a_player_walking_head_on_down_the_way_does_not_walk_into_the_car(tmp_path):
    """A new user's case: a player walks down the car's way at 1 m/s, straight at it.

    Drawn along its way and planned round as soon as seen, the walker never touches the car
    (before, it walked into it on every seed). It still passes nearer than half a metre:
    docs/obstacles.md, Left out.
    """
    walking = "path = [[-1.0, -3.0], [-8.0, -3.0]]\nspeed_mps = 1.0"
    result = standing_variant(tmp_path, 18, (-11.03, -2.97, 0.0), walking, (-3.0, -3.0, 0.0))
    assert result.metrics["player_contacts"] == 0 and result.metrics["collisions"] == 0
    assert result.metrics["min_player_distance_m"] > 0.2
    assert result.metrics["arrived"] == 1.0


def test_without_the_watch_the_robot_drives_into_the_player():
    """The check that the scenario needs the obstacles: blind to them, the car hits."""
    scenario = load_scenario(SCENARIOS / "avoid_player_standing.toml")
    blind = dataclasses.replace(
        scenario, driver=dataclasses.replace(scenario.driver, obstacles=False)
    )
    result = run_scenario(blind, make_driver)
    assert result.metrics["player_contacts"] >= 1
    assert result.metrics["min_player_distance_m"] == 0.0
