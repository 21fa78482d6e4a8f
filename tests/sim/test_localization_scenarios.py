"""Localization end to end in the twin: renders, the line detector, the filter, the referee."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from ballbot.cli.compose import make_driver
from ballbot.geometry import ballbot_robot
from ballbot.hal.calibration import ideal_rig_calibration
from ballbot.hal.rig_frames import Side, T_robot_from_camera
from ballbot.localization.court_model import court_model
from ballbot.localization.observation import expected_lines
from ballbot.localization.priors import StartPrior, start_zones
from ballbot.mission.script import ScriptTask
from ballbot.scenario import load_scenario
from sim.runner import run_scenario

pytestmark = [pytest.mark.sim, pytest.mark.render]
SCENARIOS = Path(__file__).parent.parent.parent / "scenarios"


def errors(log, estimator: str = "mcl") -> tuple[np.ndarray, np.ndarray]:
    """Position (m) and heading (rad) error at every sample."""
    guess = log.estimates[estimator]
    position = np.hypot(*(guess[:, :2] - log.pose[:, :2]).T)
    heading = np.abs((guess[:, 2] - log.pose[:, 2] + math.pi) % (2 * math.pi) - math.pi)
    return position, heading


def lines_in_view(log, pan_deg: float, tilt_deg: float) -> np.ndarray:
    """(N,) how many court lines the left camera sees from the true pose (the filter's view)."""
    rig = ideal_rig_calibration(ballbot_robot())
    t_rc = T_robot_from_camera(rig, math.radians(pan_deg), math.radians(tilt_deg), Side.LEFT)
    seen = expected_lines(log.pose, court_model(), t_rc, rig.left)
    return np.bincount(seen.particle, minlength=len(log.pose))


@pytest.fixture(scope="module")
def lap():
    return run_scenario(load_scenario(SCENARIOS / "localize_lap.toml"), make_driver)


def test_lap_stays_within_15_cm_and_5_degrees_while_lines_are_in_view(lap):
    log = lap.log
    position, heading = errors(log)
    # The corner is in view from the start; the first second is the filter's to settle.
    judged = (log.t_s >= 2.0) & (lines_in_view(log, 30.0, 12.0) >= 1)
    assert judged.mean() > 0.6, "the lap should keep lines in view most of the time"
    assert np.all(np.isfinite(position[judged]))
    assert position[judged].max() < 0.15, f"worst {position[judged].max():.3f} m"
    assert np.degrees(heading[judged].max()) < 5.0
    assert lap.success, lap.metrics


def test_odometry_alone_drifts_further_than_the_filter(lap):
    log = lap.log
    mcl, _ = errors(log, "mcl")
    odometry, _ = errors(log, "odometry")
    late = log.t_s >= 20.0
    assert np.sqrt(np.mean(odometry[late] ** 2)) > 3 * np.sqrt(np.mean(mcl[late] ** 2))
    assert lap.metrics["odometry_rms_position_error_m"] > 2 * lap.metrics["rms_position_error_m"]


@pytest.mark.parametrize("zone", [0, 1], ids=["near_corner", "far_corner"])
def test_two_zone_prior_converges_to_the_right_zone(zone):
    """Started in either zone with particles in both, the filter picks the one it is in."""
    scenario = load_scenario(SCENARIOS / "localize_lap.toml")
    centre = start_zones()[zone].centre
    # The far zone faces back along the same sideline: the court is on its right.
    pan = 30.0 if zone == 0 else -30.0
    steps = list(scenario.driver.steps[:2])
    steps[0] = dataclasses.replace(steps[0], mount_rad=(math.radians(pan), math.radians(12.0)))
    steps[1] = dataclasses.replace(steps[1], duration_s=3.0)
    robot = dataclasses.replace(
        scenario.robot,
        pose=(centre[0] + 0.2, centre[1] + 0.1, centre[2] + math.radians(3.0)),
        prior=StartPrior.ZONE,
    )
    scenario = dataclasses.replace(
        scenario,
        robot=robot,
        driver=ScriptTask(steps=tuple(steps)),
        duration_s=4.5,
        metrics=(),
        criteria=(),
    )
    log = run_scenario(scenario, make_driver).log
    position, heading = errors(log)
    # The right zone (the other is 24 m away). How near after 4.5 s depends on the draw: along
    # the sideline only the baseline behind fixes the distance, and over seeds 1-6 the near
    # zone ended 0.03-0.41 m off (0.04-0.51 m since the gyro's bias is learnt at standstill and
    # lines too thin to see are not missed; the old 0.3 m bound held on this seed by chance).
    assert position[-1] < 0.75 and np.degrees(heading[-1]) < 5.0
    assert log.localized["mcl"][-1]


def test_global_localization_converges_on_a_fixed_seed():
    result = run_scenario(load_scenario(SCENARIOS / "localize_global.toml"), make_driver)
    assert result.success, result.metrics
    assert result.metrics["time_to_localize_s"] <= 20.0
    assert result.metrics["rms_position_error_last_5s_m"] < 0.1


def test_kidnapped_robot_recovers():
    result = run_scenario(load_scenario(SCENARIOS / "kidnap.toml"), make_driver)
    assert result.success, result.metrics
    assert result.metrics["rms_position_error_before_m"] < 0.1
    log = result.log
    position, _ = errors(log)
    just_after = (log.t_s > 12.05) & (log.t_s < 12.3)
    assert np.median(position[just_after]) > 2.0  # carried 3 m: the estimate is left behind
    assert np.median(position[log.t_s > 30.0]) < 0.15


def test_players_in_view_do_not_move_the_estimate():
    """Two players on the far half: the lap stays as accurate as on an empty court."""
    result = run_scenario(load_scenario(SCENARIOS / "localize_players.toml"), make_driver)
    assert result.success, result.metrics
    position, _ = errors(result.log)
    judged = result.log.t_s >= 3.0
    assert np.percentile(position[judged], 99) < 0.25, "no jump by metres"
    assert result.metrics["false_confidence_s"] == 0.0


def test_a_kidnap_with_a_turn_is_said_at_once_and_recovered():
    result = run_scenario(load_scenario(SCENARIOS / "kidnap_turn.toml"), make_driver)
    assert result.success, result.metrics
    log = result.log
    after = (log.t_s > 12.0) & (log.t_s < 14.0)
    said = log.localized["mcl"]
    lost_at = log.t_s[after][~said[after]][0]
    assert lost_at - 12.0 <= 1.5, "the filter must say it is lost within a second or so"
    # Found again; the last leg runs behind the baseline with one line in view, along which
    # the filter drifts like odometry (docs/localization.md, Limits).
    position, _ = errors(log)
    assert np.median(position[log.t_s > 30.0]) < 0.5


def test_global_localization_beside_the_net_keeps_its_fix():
    result = run_scenario(load_scenario(SCENARIOS / "localize_global_net.toml"), make_driver)
    assert result.success, result.metrics
    log = result.log
    guess, truth = log.estimates["mcl"], log.pose
    twin = np.column_stack([-truth[:, 0], -truth[:, 1]])
    error = np.minimum(
        np.hypot(*(guess[:, :2] - truth[:, :2]).T), np.hypot(*(guess[:, :2] - twin).T)
    )
    localized_at = result.metrics["time_to_localize_s"]
    held = log.t_s >= localized_at + 2.0
    assert np.all(error[held] < 0.5), "once found, the fix is not lost to another mode"


def test_a_lossy_serial_link_degrades_gracefully():
    """2% of the bytes corrupted: frames are lost, the commands keep flowing, the lap holds."""
    result = run_scenario(load_scenario(SCENARIOS / "localize_lap_link.toml"), make_driver)
    assert result.success, result.metrics
    assert result.hal == "serial" and result.link["lost"] > 100
    # The car was never starved of commands: the firmware's watchdog never tripped.
    assert result.log.watchdog_trips == ()
