"""Path tracking end to end in the twin: the paper's Fig. 8 problems planned and driven.

With the full stack (renders, the line detector, the particle filter, the lattice planner,
Stanley), and with the twin's motion capture in place of the filter (the control alone).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from ballbot.cli.compose import make_driver
from ballbot.hal.messages import MocapPose, Odometry
from ballbot.mission.goto_task import PoseSource
from ballbot.scenario import load_scenario
from sim.mocap import MocapModel, MocapRobot
from sim.runner import run_scenario

pytestmark = [pytest.mark.sim]
SCENARIOS = Path(__file__).parent.parent.parent / "scenarios"


@pytest.mark.render
@pytest.mark.parametrize("case", ["a", "b", "c"])
def test_each_track_scenario_passes_with_the_filter_in_the_loop(case):
    result = run_scenario(load_scenario(SCENARIOS / f"track_fig8{case}.toml"), make_driver)
    failed = [v.criterion.name for v in result.verdicts if not v.passed]
    assert result.success, (failed, result.metrics)
    assert result.metrics["arrived"] == 1.0


def mocap_version(case: str):
    """The track scenario with the twin's motion capture as the pose, no cameras."""
    scenario = load_scenario(SCENARIOS / f"track_fig8{case}.toml")
    return dataclasses.replace(
        scenario,
        driver=dataclasses.replace(scenario.driver, pose=PoseSource.MOCAP),
        sim=dataclasses.replace(scenario.sim, mocap=True, cameras=False),
        localization=dataclasses.replace(scenario.localization, enabled=False),
    )


@pytest.mark.parametrize("case", ["a", "c"])
def test_on_motion_capture_the_controller_alone_keeps_within_3_cm(case):
    result = run_scenario(mocap_version(case), make_driver)
    m = result.metrics
    assert m["arrived"] == 1.0 and m["balls_collected"] == 1.0
    assert m["cross_track_mean_m"] < 0.03
    assert m["goal_position_error_m"] < 0.03
    assert m["goal_heading_error_rad"] < 0.02


def test_motion_capture_poses_come_at_their_rate_in_time_order_with_their_noise():
    from sim.runner import DirectBackend, seed_streams
    from sim.scene import compile_scene
    from sim.world import World

    scenario = mocap_version("a")
    rngs = seed_streams(0)
    world = World(compile_scene(scenario, rngs[0]), scenario)
    backend = DirectBackend(world, scenario, rngs)
    robot = MocapRobot(backend.robot, world, MocapModel(rate_hz=25.0, noise_m=0.01), rngs[1])
    try:
        events = []
        while robot.now_s() < 4.0:
            event = robot.next_event(0.02)
            if event is not None:
                events.append(event)
    finally:
        robot.close()
    poses = [e for e in events if isinstance(e, MocapPose)]
    times = np.array([e.t_s for e in events])
    assert np.all(np.diff(times) >= -1e-9)  # one stream, in time order
    assert len(poses) == pytest.approx(4.0 * 25.0, abs=2)
    assert sum(isinstance(e, Odometry) for e in events) == pytest.approx(200, abs=2)
    xy = np.array([p.pose[:2] for p in poses])
    truth = world.car_pose()[:2]  # the car stands still: the spread is the noise
    assert np.std(xy - truth, axis=0) == pytest.approx([0.01, 0.01], rel=0.3)
    assert math.isclose(np.mean(xy[:, 0]), truth[0], abs_tol=0.005)
