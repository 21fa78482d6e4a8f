"""Scenario files: every shipped one loads; every kind of bad file gets a one-line error."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from ballbot.config import ConfigError
from ballbot.hal.messages import Pickup
from ballbot.scenario import Lighting, MetricKind, Op, load_scenario

SCENARIOS = sorted((Path(__file__).parent.parent / "scenarios").glob("*.toml"))

GOOD = """
name = "ok"
duration_s = 5.0
[robot]
start = [-8.0, -2.0, 90.0]
[[driver.steps]]
duration_s = 1.0
speed_mps = 0.5
steering_deg = 10.0
pickup = "intake"
[[metrics]]
name = "r"
kind = "turning_radius"
[[criteria]]
metric = "r"
op = "<="
value = 1.0
"""


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "scenario.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("path", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_every_shipped_scenario_loads(path):
    scenario = load_scenario(path)
    assert scenario.name == path.stem


def test_required_scenarios_are_shipped():
    names = {p.stem for p in SCENARIOS}
    assert {"default", "drive_circle", "drive_square", "pickup_straight", "pickup_three"} <= names


def test_a_good_file_loads_into_si_units(tmp_path):
    scenario = load_scenario(write(tmp_path, GOOD))
    assert scenario.robot.pose[2] == pytest.approx(math.pi / 2)
    step = scenario.script[0]
    assert step.steering_rad == pytest.approx(math.radians(10.0))
    assert step.pickup is Pickup.INTAKE
    assert scenario.court.lighting is Lighting.MIDDAY
    assert scenario.metrics[0].kind is MetricKind.TURNING_RADIUS
    assert scenario.metrics[0].to_s == 5.0
    assert scenario.criteria[0].op is Op.LE


BAD = [
    # (what is wrong, replace this, with this, the message must contain)
    ("unknown top key", 'name = "ok"', 'name = "ok"\ncolour = 1', ["'colour'", "unknown key"]),
    ("misspelt nested key", "start = ", "strat = ", ["'robot.strat'", "did you mean 'start'"]),
    (
        "wrong type",
        "duration_s = 5.0",
        'duration_s = "five"',
        ["'duration_s'", "expected a number"],
    ),
    ("out of range", "duration_s = 5.0", "duration_s = -1.0", ["'duration_s'", "must be in"]),
    (
        "bad array",
        "start = [-8.0, -2.0, 90.0]",
        "start = [-8.0, -2.0]",
        ["'robot.start'", "array of 3 numbers"],
    ),
    (
        "outside the fence",
        "start = [-8.0, -2.0, 90.0]",
        "start = [-30.0, -2.0, 90.0]",
        ["'robot.start'", "outside the fenced area"],
    ),
    (
        "unknown lighting",
        "[robot]",
        '[court]\nlighting = "dusk"\n[robot]',
        ["'court.lighting'", "unknown lighting preset 'dusk'", "midday"],
    ),
    (
        "unknown pickup",
        'pickup = "intake"',
        'pickup = "suck"',
        ["'driver.steps[0].pickup'", "intake"],
    ),
    (
        "unknown metric kind",
        'kind = "turning_radius"',
        'kind = "radius"',
        ["'metrics[0].kind'", "turning_radius"],
    ),
    ("criterion without metric", 'metric = "r"', 'metric = "q"', ["no metric named 'q'"]),
    ("missing required key", 'name = "ok"\n', "", ["missing required key 'name'"]),
    (
        "unknown step key",
        "speed_mps = 0.5",
        "sped_mps = 0.5",
        ["'driver.steps[0].sped_mps'", "did you mean 'speed_mps'"],
    ),
    ("boolean for a number", "value = 1.0", "value = true", ["'criteria[0].value'"]),
]


@pytest.mark.parametrize(("old", "new", "expected"), [b[1:] for b in BAD], ids=[b[0] for b in BAD])
def test_bad_file_error_names_the_file_and_the_key(tmp_path, old, new, expected):
    assert old in GOOD
    path = write(tmp_path, GOOD.replace(old, new, 1))
    with pytest.raises(ConfigError) as caught:
        load_scenario(path)
    message = str(caught.value)
    assert str(path) in message
    assert "\n" not in message
    for fragment in expected:
        assert fragment in message


def test_missing_file_and_broken_toml_are_config_errors(tmp_path):
    with pytest.raises(ConfigError, match="no such scenario file"):
        load_scenario(tmp_path / "nope.toml")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_scenario(write(tmp_path, "name = [unclosed"))
