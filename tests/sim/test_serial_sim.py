"""Firmware in the loop: the same scenarios through the serial link as through SimRobot."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from ballbot.mission.script import ScriptedDriver
from ballbot.scenario import load_scenario
from sim.runner import run_scenario

pytestmark = pytest.mark.sim
SCENARIOS = Path(__file__).parent.parent.parent / "scenarios"


def script(brief, rng):
    return ScriptedDriver(brief.task.steps)


@pytest.fixture(scope="module")
def square():
    scenario = load_scenario(SCENARIOS / "drive_square.toml")
    return {hal: run_scenario(scenario, script, hal=hal) for hal in ("direct", "serial")}


def test_drive_square_through_the_serial_link_ends_where_the_direct_one_does(square):
    direct, serial = square["direct"].final_pose, square["serial"].final_pose
    assert math.hypot(*(serial[:2] - direct[:2])) < 0.05
    assert abs(math.degrees(math.remainder(serial[2] - direct[2], 2 * math.pi))) < 3.0
    assert square["serial"].success


def test_the_serial_report_has_the_link_counters(square):
    link = square["serial"].report()["link"]
    assert square["direct"].report()["link"] is None
    for key in ("frames_sent", "frames_received", "dropped_crc", "dropped_framing", "unknown"):
        assert key in link
    assert link["frames_received"] > 1000 and link["dropped_crc"] == 0
    # Every DRIVE got through (the last one may still be on the wire when the run ends).
    assert link["frames_sent"] - 1 <= link["firmware_rx"]["frames"] <= link["frames_sent"]


def test_with_one_percent_corruption_drive_square_completes_and_counts_drops():
    scenario = load_scenario(SCENARIOS / "drive_square.toml")
    result = run_scenario(scenario, script, hal="serial", link_corruption=0.01)
    link = result.report()["link"]
    assert result.sim_time_s == pytest.approx(scenario.duration_s, abs=0.02)
    assert link["dropped_crc"] + link["dropped_framing"] > 0
    assert link["firmware_rx"]["dropped_crc"] + link["firmware_rx"]["dropped_framing"] > 0
    assert link["bytes_corrupted"] > 0
    assert result.success


@pytest.mark.parametrize("hal", ["direct", "serial"])
def test_a_cut_link_trips_the_watchdog_at_250_ms_and_the_car_stops(hal):
    result = run_scenario(load_scenario(SCENARIOS / "link_loss.toml"), script, hal=hal)
    assert result.metrics["watchdog_trip_after_s"] == pytest.approx(0.25, abs=0.02)
    assert result.metrics["stopped_after_s"] < 2.5
    assert result.success
