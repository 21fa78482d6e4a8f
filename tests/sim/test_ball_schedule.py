"""Balls that appear later: out of the scene until their time, then on the court, moving."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ballbot.hal.messages import DriveCommand, Odometry
from ballbot.mission.driver import MissionStatus
from ballbot.mission.script import ScriptedDriver
from ballbot.scenario import placement
from sim.runner import run_scenario
from tests.conftest import scenario_from

pytestmark = pytest.mark.sim

SERVE = {"position": [-3.0, 2.0], "velocity": [1.5, 0.0], "appear_s": 1.0}


def outside_the_fence(xy: np.ndarray) -> bool:
    half_x, half_y = placement.COURT.area_half_extent_m
    return abs(xy[0]) > half_x or abs(xy[1]) > half_y


def test_a_ball_appears_at_its_time_with_its_velocity_and_rolls(make_sim):
    world, _ = make_sim({"balls": [SERVE, {"position": [-5.0, -4.0]}]})
    step_s = world.timestep_s
    world.step(round(1.0 / step_s) - 1)  # just before 1 s
    assert outside_the_fence(world.ball_positions_m()[0])
    assert world.ball_positions_m()[1] == pytest.approx((-5.0, -4.0, world.ball_radius_m), abs=1e-3)
    world.step(2)  # put down at 1 s, then stepped (positions are read as a step began)
    assert world.ball_positions_m()[0][:2] == pytest.approx((-3.0, 2.0), abs=1e-9)
    world.step(1)
    assert world.ball_positions_m()[0][:2] == pytest.approx((-3.0 + 1.5 * step_s, 2.0), abs=1e-4)
    world.step(round(1.0 / step_s))
    later = world.ball_positions_m()[0]
    assert -3.0 + 0.8 < later[0] < -3.0 + 1.5  # slower than it was sent: sliding, then rolling
    assert later[1] == pytest.approx(2.0, abs=1e-3)
    assert later[2] == pytest.approx(world.ball_radius_m, abs=2e-3)  # on the court


def test_a_ball_due_under_the_car_waits_until_the_car_has_left(make_sim):
    world, robot = make_sim({"balls": [{"position": [-7.8, -2.0], "appear_s": 0.5}]})
    world.step(round(1.0 / world.timestep_s))
    assert outside_the_fence(world.ball_positions_m()[0])  # the robot sits on its spot
    world.place_car((-6.0, 2.0, 0.0))
    world.step(1)
    assert world.ball_positions_m()[0][:2] == pytest.approx((-7.8, -2.0), abs=1e-4)


class GivingUp:
    """A driver that keeps still and says it gave up on a ball after 1 s (as a mission would)."""

    def __init__(self):
        self.last_command = ScriptedDriver([]).last_command
        self.now_s = 0.0

    def on_event(self, event, robot):
        if isinstance(event, Odometry):
            robot.send_drive(DriveCommand(speed_mps=0.0, steering_rad=0.0))
            self.now_s = event.t_s

    def on_tick(self, now_s, robot):
        """Nothing on the clock."""

    def estimates(self):
        return {}

    def tracking(self):
        return None

    def mission(self):
        return MissionStatus(phase="dead", branch="wait", gave_up=int(self.now_s >= 1.0))


def test_a_run_judges_the_match_a_served_ball_dies_after_the_point():
    scenario = scenario_from(
        {
            "duration_s": 7.0,
            "balls": [{**SERVE, "velocity": [0.6, 0.0]}],
            "match": {"live": [[0.5, 5.0]]},
            "players": [{"schedule": [[0.0, -4.0, 4.0], [2.0, -2.0, 4.0]]}],
            "metrics": [
                {"name": "dead_in_play", "kind": "dead_balls", "to_s": 4.9},
                {"name": "dead", "kind": "dead_balls"},
                {"name": "incursions", "kind": "incursions_during_play"},
                {"name": "gave_up", "kind": "gave_up"},
                {"name": "near", "kind": "min_player_distance_m"},
            ],
        }
    )
    result = run_scenario(scenario, lambda brief, rng: GivingUp())
    assert result.metrics["dead_in_play"] == 0.0  # at rest by 5 s, but the point was on
    assert result.metrics["dead"] == 1.0
    assert result.metrics["incursions"] == 1.0  # parked on the court when the point began
    assert result.metrics["gave_up"] == 1.0
    # The player kept its schedule: at (-2, 4) from 2 s, the car at (-8, -2).
    gap = math.hypot(-2.0 + 8.0 - 0.475, 4.0 + 2.0 - 0.14)
    assert result.log.obstacles.player_xy_m[-1, 0] == pytest.approx((-2.0, 4.0))
    assert result.metrics["near"] < gap
    scripted = run_scenario(scenario, lambda brief, rng: ScriptedDriver(brief.task.steps))
    assert math.isnan(scripted.metrics["gave_up"])


def test_a_ball_waiting_to_appear_is_not_in_the_cameras_view(make_sim):
    from sim.rendering import StereoRenderer

    ahead = {"position": [-6.6, -2.0], "appear_s": 0.5}  # 1.4 m ahead of the rear axle
    waiting, _ = make_sim({"balls": [ahead]})
    empty, _ = make_sim({})
    images = []
    for world in (waiting, empty):
        renderer = StereoRenderer(world.model)
        images.append(renderer.render_left(world.data))
        if world is waiting:
            world.step(round(0.6 / world.timestep_s))
            images.append(renderer.render_left(world.data))
        renderer.close()
    before, there, without = images
    assert np.array_equal(before, without)  # as if it were not in the scene at all
    assert np.count_nonzero(np.any(there != without, axis=2)) > 20  # and then it is seen
