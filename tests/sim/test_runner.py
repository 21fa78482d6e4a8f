"""Scenarios end to end, headless: the shipped ones pass; same seed, same report."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ballbot.hal.messages import Odometry
from ballbot.mission.script import ScriptedDriver
from ballbot.scenario import load_scenario
from sim.runner import run_scenario
from tests.conftest import scenario_from

pytestmark = pytest.mark.sim
SCENARIOS = Path(__file__).parent.parent.parent / "scenarios"


def script(brief, rng):
    return ScriptedDriver(brief.task.steps)


def stable(report: dict) -> dict:
    """The report without what depends on the machine (wall time)."""
    return {k: v for k, v in report.items() if k not in ("wall_time_s", "real_time_factor")}


@pytest.mark.parametrize(
    "name",
    [
        "drive_circle",
        "drive_square",
        "pickup_straight",
        "pickup_three",
        "link_loss",
        "pickup_return",
    ],
)
def test_shipped_scenario_passes(name):
    result = run_scenario(load_scenario(SCENARIOS / f"{name}.toml"), script)
    failed = [v.criterion.name for v in result.verdicts if not v.passed]
    assert result.success, f"{name}: failed {failed} with {result.metrics}"


def test_report_has_the_documented_keys():
    report = run_scenario(load_scenario(SCENARIOS / "pickup_straight.toml"), script).report()
    for key in (
        "scenario",
        "seed",
        "success",
        "sim_time_s",
        "wall_time_s",
        "real_time_factor",
        "metrics",
        "criteria",
        "truth",
    ):
        assert key in report
    assert len(report["truth"]["final_pose"]) == 3
    criterion = report["criteria"][0]
    assert set(criterion) >= {"name", "value", "threshold", "passed"}
    assert report["sim_time_s"] == pytest.approx(6.0)


def test_same_seed_gives_the_same_report():
    scenario = load_scenario(SCENARIOS / "pickup_three.toml")
    first = run_scenario(scenario, script, seed=5).report()
    second = run_scenario(scenario, script, seed=5).report()
    assert stable(first) == stable(second)


def test_different_seeds_give_different_sensor_noise_and_layouts():
    scenario = scenario_from({"court": {"distractors": ["stones"]}, "duration_s": 1.0})
    yaw = {}
    for seed in (1, 2):
        seen = []
        result = run_scenario(scenario, lambda brief, rng, seen=seen: Recorder(seen), seed=seed)
        yaw[seed] = [o.yaw_rate_radps for o in seen]
        assert result.seed == seed
    assert yaw[1] != yaw[2]


class Recorder:
    """A driver that keeps still and remembers the odometry."""

    def __init__(self, seen):
        self.seen = seen
        self.last_command = ScriptedDriver([]).last_command

    def on_event(self, event, robot):
        """Keep the odometry; hold still."""
        if isinstance(event, Odometry):
            self.seen.append(event)
            robot.send_drive(self.last_command)

    def on_tick(self, now_s, robot):
        """Nothing on the clock."""

    def estimates(self):
        """It does not localize."""
        return {}

    def tracking(self):
        """It follows no path."""
        return None


def test_a_failed_criterion_makes_the_run_fail():
    scenario = scenario_from(
        {
            "duration_s": 2.0,
            "metrics": [{"name": "d", "kind": "distance"}],
            "criteria": [{"metric": "d", "op": ">", "value": 1.0}],  # the script never moves
        }
    )
    result = run_scenario(scenario, script)
    assert not result.success
    assert result.report()["criteria"][0]["passed"] is False
    assert result.metrics["d"] == pytest.approx(0.0, abs=1e-3)
    assert np.isfinite(result.final_pose).all()


def test_the_hals_a_scenario_may_name_are_the_runners():
    """``[link] hal`` is checked at load time against the names the twin's runner holds."""
    from ballbot.scenario.loader import HAL_NAMES
    from sim.runner import HALS

    assert set(HAL_NAMES) == set(HALS)


def test_physics_that_diverges_fails_the_run_and_says_when():
    # The loader refuses such a ball (faster than any serve); one built past it blows up the
    # physics, which MuJoCo resets: the run must stop there and fail, not pass on a reset world.
    import dataclasses  # noqa: PLC0415

    scenario = scenario_from(
        {"balls": [{"position": [-4.0, -3.0]}], "duration_s": 2.0, "sim": {"cameras": False}}
    )
    (ball,) = scenario.balls
    blown = dataclasses.replace(
        scenario, balls=(dataclasses.replace(ball, velocity_mps=(1e12, 0.0)),)
    )
    result = run_scenario(blown, script)
    assert not result.success
    assert "physics diverged" in result.failure
    assert result.sim_time_s < 0.1  # stopped at once, not after the reset
    assert result.report()["failure"] == result.failure
    assert run_scenario(scenario, script).report()["failure"] is None


@pytest.mark.parametrize("rate_hz", [1.0, 2.0])
def test_a_slow_odometry_rate_does_not_starve_the_drive_commands(rate_hz):
    def drive(rate: float) -> float:
        scenario = scenario_from(
            {
                "duration_s": 2.0,
                "sim": {"cameras": False, "odometry_rate_hz": rate},
                "driver": {"steps": [{"duration_s": 2.0, "speed_mps": 1.0}]},
                "metrics": [{"name": "d", "kind": "distance"}],
            }
        )
        return run_scenario(scenario, script).metrics["d"]

    # The loop wakes every 20 ms whatever the rate: the watchdog (250 ms) never stops the car.
    assert drive(rate_hz) == pytest.approx(drive(50.0), rel=0.03)
