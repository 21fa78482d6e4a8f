"""Scenario files: every shipped one loads; every kind of bad file gets a one-line error."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from ballbot.config import ConfigError
from ballbot.hal.messages import Pickup
from ballbot.scenario import Kit, Lighting, MetricKind, Op, load_scenario
from tests.conftest import scenario_from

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
    assert {
        "default",
        "pickup_return",
        "drive_circle",
        "drive_square",
        "pickup_straight",
        "pickup_three",
    } <= names
    assert {"localize_players", "kidnap_turn", "localize_global_net", "localize_lap_link"} <= names
    assert {"track_fig8a", "track_fig8b", "track_fig8c"} <= names
    assert {"avoid_player_standing", "avoid_player_crossing", "player_leaves"} <= names


def test_a_good_file_loads_into_si_units(tmp_path):
    scenario = load_scenario(write(tmp_path, GOOD))
    assert scenario.robot.pose[2] == pytest.approx(math.pi / 2)
    step = scenario.driver.steps[0]
    assert step.steering_rad == pytest.approx(math.radians(10.0))
    assert step.pickup is Pickup.INTAKE
    assert scenario.court.lighting is Lighting.MIDDAY
    assert scenario.metrics[0].kind is MetricKind.TURNING_RADIUS
    assert scenario.metrics[0].to_s == 5.0
    assert scenario.criteria[0].op is Op.LE


def test_a_player_wears_white_unless_the_file_says_dark():
    walk = {"path": [[-3.0, 1.0], [-3.0, 3.0]]}
    scenario = scenario_from({"players": [walk, {**walk, "kit": "dark"}]})
    assert [p.kit for p in scenario.players] == [Kit.WHITE, Kit.DARK]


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
        "unknown kit",
        "[[driver.steps]]",
        '[[players]]\npath = [[-3.0, 1.0], [-3.0, 3.0]]\nkit = "red"\n[[driver.steps]]',
        ["'players[0].kit'", "unknown kit 'red'", "expected one of white, dark"],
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


def test_missing_file_and_broken_toml_are_config_errors(tmp_path):
    with pytest.raises(ConfigError, match="no such scenario file"):
        load_scenario(tmp_path / "nope.toml")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_scenario(write(tmp_path, "name = [unclosed"))


LOCALIZING = """
name = "ok"
duration_s = 20.0
[robot]
start = [-12.9, -6.0, 2.0]
prior = "corner"
[localization]
enabled = true
particles = 400
[[kidnap]]
at_s = 8.0
to = [-5.5, -3.7, 91.0]
[[driver.steps]]
duration_s = 1.0
speed_mps = 0.5
[[metrics]]
name = "t"
kind = "time_to_localize"
from_s = 8.0
tolerance_m = 0.3
tolerance_deg = 8.0
hold_s = 1.5
up_to_symmetry = true
[[metrics]]
name = "odo"
kind = "position_rms"
estimator = "odometry"
[[criteria]]
metric = "t"
op = "<="
value = 15.0
"""


def test_localization_keys_load_into_si_units(tmp_path):
    scenario = load_scenario(write(tmp_path, LOCALIZING))
    assert scenario.localization.enabled and scenario.localization.particles == 400
    (kidnap,) = scenario.kidnaps
    assert kidnap.at_s == 8.0 and kidnap.pose[2] == pytest.approx(math.radians(91.0))
    metric = scenario.metrics[0]
    assert metric.kind is MetricKind.TIME_TO_LOCALIZE and metric.up_to_symmetry
    assert metric.tolerance_rad == pytest.approx(math.radians(8.0)) and metric.hold_s == 1.5
    assert scenario.metrics[1].estimator == "odometry"


BAD_LOCALIZING = [
    (
        "localization off",
        "enabled = true",
        "enabled = false",
        ["'metrics[0].kind'", "set [localization] enabled"],
    ),
    ("too few particles", "particles = 400", "particles = 3", ["'localization.particles'"]),
    ("kidnap after the end", "at_s = 8.0", "at_s = 30.0", ["'kidnap[0].at_s'"]),
    ("kidnap off the court", "to = [-5.5,", "to = [-55.0,", ["'kidnap[0].to'", "outside"]),
    ("kidnap pose short", "to = [-5.5, -3.7, 91.0]", "to = [-5.5, -3.7]", ["'kidnap[0].to'"]),
    (
        "unknown estimator",
        'estimator = "odometry"',
        'estimator = "gps"',
        ["'metrics[1].estimator'", "unknown estimator 'gps'", "mcl"],
    ),
    ("zero tolerance", "tolerance_m = 0.3", "tolerance_m = 0.0", ["'metrics[0].tolerance_m'"]),
    ("unknown prior", 'prior = "corner"', 'prior = "gps"', ["'robot.prior'", "unknown"]),
    (
        "parked without its spot",
        'prior = "corner"',
        'prior = "parked"',
        ["'robot.parked_at'", "needs the parking spot"],
    ),
    (
        "a spot without the parked prior",
        'prior = "corner"',
        'prior = "corner"\nparked_at = [-6.0, -6.4, 90.0]',
        ["'robot.parked_at'", "only for prior"],
    ),
]


def test_parked_prior_takes_the_spot_the_stack_is_told(tmp_path):
    text = LOCALIZING.replace('prior = "corner"', 'prior = "parked"\nparked_at = [-6, -6.4, 90]')
    scenario = load_scenario(write(tmp_path, text))
    assert scenario.robot.parked_at == pytest.approx((-6.0, -6.4, math.pi / 2))
    assert scenario.robot.pose[0] == pytest.approx(-12.9)  # the truth is another matter


CASES = [(GOOD, *b) for b in BAD] + [(LOCALIZING, *b) for b in BAD_LOCALIZING]


@pytest.mark.parametrize(
    ("base", "old", "new", "expected"), [c[:1] + c[2:] for c in CASES], ids=[c[1] for c in CASES]
)
def test_bad_file_error_names_the_file_and_the_key(tmp_path, base, old, new, expected):
    assert old in base
    path = write(tmp_path, base.replace(old, new, 1))
    with pytest.raises(ConfigError) as caught:
        load_scenario(path)
    message = str(caught.value)
    assert str(path) in message
    assert "\n" not in message
    for fragment in expected:
        assert fragment in message


@pytest.mark.parametrize(
    ("overrides", "key", "allowed"),
    [
        ({"localization": {"particle": 300}}, "localization.particle", "particles"),
        (
            {"driver": {"steps": [{"duration_s": 1.0, "pann_deg": 3.0}]}},
            "driver.steps[0].pann_deg",
            "pan_deg",
        ),
        ({"link": {"cut_at": 3.0}}, "link.cut_at", "cut_at_s"),
        ({"driver": {"kind": "script", "step": []}}, "driver.step", "steps"),
    ],
    ids=["particles", "pan_deg", "cut_at_s", "steps"],
)
def test_a_misspelt_optional_key_is_named_with_the_key_it_meant(overrides, key, allowed):
    with pytest.raises(ConfigError) as raised:
        scenario_from(overrides)
    message = str(raised.value)
    assert f"'{key}'" in message and f"did you mean '{allowed}'" in message


def test_an_unknown_driver_kind_is_refused_by_name():
    with pytest.raises(
        ConfigError, match="unknown driver 'fetch'; expected one of script, goto, ball_boy"
    ):
        scenario_from({"driver": {"kind": "fetch"}})


JUDGED = """
name = "judged"
duration_s = 20.0
[robot]
start = [-12.9, -6.0, 2.0]
prior = "corner"
[link]
hal = "serial"
corruption = 0.02
[localization]
enabled = true
[[driver.steps]]
duration_s = 1.0
speed_mps = 0.5
[[metrics]]
name = "last"
kind = "position_rms"
last_s = 5.0
[[metrics]]
name = "odo"
kind = "position_rms"
estimator = "odometry"
[[metrics]]
name = "lie"
kind = "false_confidence"
tolerance_m = 0.5
[[metrics]]
name = "lost_frames"
kind = "link_counter"
counter = "lost"
[[criteria]]
metric = "last"
op = "<"
than = "odo"
factor = 0.5
[[criteria]]
metric = "lie"
op = "<="
value = 2.0
"""


def test_last_s_windows_links_and_criteria_between_metrics_load(tmp_path):
    scenario = load_scenario(write(tmp_path, JUDGED))
    assert scenario.link.hal == "serial" and scenario.link.corruption == 0.02
    last, _, lie, lost = scenario.metrics
    assert (last.from_s, last.to_s) == (15.0, 20.0)
    assert lie.kind is MetricKind.FALSE_CONFIDENCE and lost.counter == "lost"
    beats = scenario.criteria[0]
    assert beats.other == "odo" and beats.factor == 0.5 and beats.name == "last < 0.5 x odo"


@pytest.mark.parametrize(
    ("old", "new", "expected"),
    [
        ('hal = "serial"', 'hal = "usb"', ["'link.hal'", "unknown HAL 'usb'"]),
        ("last_s = 5.0", "last_s = 5.0\nfrom_s = 1.0", ["'metrics[0].last_s'", "not both"]),
        ('counter = "lost"', 'counter = "lots"', ["'metrics[3].counter'", "unknown link counter"]),
        ('than = "odo"', 'than = "odd"', ["'criteria[0].than'", "no metric named 'odd'"]),
        ('than = "odo"', 'than = "odo"\nvalue = 1.0', ["'criteria[0].than'", "not both"]),
        ("factor = 0.5", "factor = -1.0", ["'criteria[0].factor'"]),
    ],
)
def test_bad_judging_keys_are_named(tmp_path, old, new, expected):
    with pytest.raises(ConfigError) as error:
        load_scenario(write(tmp_path, JUDGED.replace(old, new, 1)))
    for part in expected:
        assert part in str(error.value)


def test_a_player_of_one_point_loads_standing_and_one_on_a_ball_is_refused():
    stand = {"path": [[-3.0, 1.0]], "heading_deg": 90.0}
    (player,) = scenario_from({"players": [stand]}).players
    assert player.path_m == ((-3.0, 1.0),) and player.heading_rad == pytest.approx(math.pi / 2)
    with pytest.raises(ConfigError, match=r"players\[0\].path.*would stand on the ball"):
        scenario_from({"players": [stand], "balls": [{"position": [-3.1, 1.1]}]})
