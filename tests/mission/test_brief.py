"""The Brief: what the stack is told, the same whatever the truth it is not told."""

from __future__ import annotations

import math
import pickle

import pytest

from ballbot.localization.priors import StartPrior
from ballbot.mission.brief import Brief
from ballbot.mission.script import ScriptTask
from tests.conftest import scenario_from

TOLD = {
    "robot": {"start": [-13.0, -6.1, 0.0], "prior": "corner", "pan_deg": 30, "tilt_deg": 12},
    "court": {"surface": "blue", "lighting": "sunset"},
    "driver": {"steps": [{"duration_s": 2.0, "speed_mps": 0.5}]},
    "localization": {"enabled": True, "particles": 400},
    "sim": {"cameras": True},  # the filter needs them (no run here: nothing is rendered)
}


def with_truth(start, balls, players, lighting="sunset") -> dict:
    data = {key: dict(value) for key, value in TOLD.items()}
    data["robot"]["start"] = start
    data["court"]["lighting"] = lighting
    data["balls"] = [{"position": p} for p in balls]
    data["players"] = [{"path": path, "speed_mps": 2.0} for path in players]
    return data


def test_scenarios_that_differ_only_in_truth_give_byte_identical_briefs():
    """Start within the prior, balls, players and light are the twin's: the brief never says."""
    first = scenario_from(with_truth([-13.0, -6.1, 0.0], [[2.0, 1.0]], []))
    second = scenario_from(
        with_truth(
            [-12.8, -5.9, 5.0],
            [[-4.0, 3.0], [6.0, -2.0], [1.0, 1.0]],
            [[[-5.0, 0.0], [-5.0, 7.5], [5.0, 7.5], [5.0, 0.0]]],  # round the post
            lighting="overcast",
        )
    )
    assert first.robot.pose != second.robot.pose and first.balls != second.balls
    assert pickle.dumps(first.brief()) == pickle.dumps(second.brief())


def test_a_brief_says_what_the_robot_is_told():
    brief = scenario_from(with_truth([-13.0, -6.1, 0.0], [], [])).brief()
    assert brief.prior is StartPrior.CORNER and brief.parked_at is None
    assert brief.mount_rad == pytest.approx((math.radians(30), math.radians(12)))
    assert brief.surface.court_rgb == (0.16, 0.30, 0.52)  # blue
    assert isinstance(brief.task, ScriptTask) and brief.task.steps[0].speed_mps == 0.5
    assert brief.localization.enabled and brief.localization.particles == 400
    assert not {"pose", "balls", "players", "lighting", "kidnaps"} & set(Brief.__slots__)


def test_what_the_stack_is_told_changes_the_brief():
    base = with_truth([-13.0, -6.1, 0.0], [], [])
    told = scenario_from(base).brief()
    parked = dict(base, robot=dict(base["robot"], prior="parked", parked_at=[-13.0, -6.1, 0.0]))
    assert scenario_from(parked).brief().parked_at == (-13.0, -6.1, 0.0)
    assert scenario_from(parked).brief() != told
    other_court = dict(base, court={"surface": "red"})
    assert scenario_from(other_court).brief().surface != told.surface


def test_a_parking_spot_goes_with_the_parked_prior_only():
    brief = scenario_from(with_truth([-13.0, -6.1, 0.0], [], [])).brief()
    fields = {name: getattr(brief, name) for name in Brief.__slots__}
    with pytest.raises(ValueError, match="parked prior"):
        Brief(**{**fields, "parked_at": (0.0, 0.0, 0.0)})
    with pytest.raises(ValueError, match="parked prior"):
        Brief(**{**fields, "prior": StartPrior.PARKED})
