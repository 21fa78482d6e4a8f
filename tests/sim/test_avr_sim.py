"""The C firmware's binary in simavr drives the MuJoCo car as the Python emulator does."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from ballbot.mission.script import ScriptedDriver
from ballbot.scenario import load_scenario
from sim.runner import run_scenario

pytestmark = pytest.mark.sim
SCENARIOS = Path(__file__).parent.parent.parent / "scenarios"


@pytest.fixture(scope="module")
def square(avr_binary):
    scenario = load_scenario(SCENARIOS / "drive_square.toml")
    return {
        hal: run_scenario(scenario, lambda brief, rng: ScriptedDriver(brief.task.steps), hal=hal)
        for hal in ("direct", "avr")
    }


def test_drive_square_through_the_avr_binary_ends_within_2_cm_of_the_direct_one(square):
    direct, binary = square["direct"].final_pose, square["avr"].final_pose
    assert math.hypot(*(binary[:2] - direct[:2])) < 0.02
    assert abs(math.degrees(math.remainder(binary[2] - direct[2], 2 * math.pi))) < 3.0
    assert square["avr"].success


def test_the_avr_report_counts_every_drive_the_binary_took(square):
    link = square["avr"].report()["link"]
    assert link["dropped_crc"] == 0 and link["lost"] == 0 and link["firmware_boots"] == 1
    # The binary's counters come from its last STATUS (once a second): up to 50 DRIVEs old.
    assert link["frames_sent"] - 60 <= link["firmware_rx"]["frames"] <= link["frames_sent"]
    assert square["avr"].log.watchdog_trips == ()  # every DRIVE in time, as with the emulator
