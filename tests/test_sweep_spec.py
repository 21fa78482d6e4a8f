"""Sweep specs: loaded strictly, each run a pure function of (spec, seed, index)."""

from __future__ import annotations

import dataclasses
import math
import tomllib
from pathlib import Path

import pytest

from ballbot.config import ConfigError
from ballbot.scenario import load_scenario, parse_scenario
from ballbot.scenario.placement import COURT
from ballbot.scenario.regions import court_regions
from ballbot.scenario.sweep import draw_run, load_sweep_spec, scenario_toml

SCENARIOS = Path(__file__).parent.parent / "scenarios"
BASE = SCENARIOS / "pickup_straight.toml"


def write_spec(
    tmp_path: Path, vary: str, head: str = "runs = 10\nseed = 3\n", base: Path = BASE
) -> Path:
    path = tmp_path / "spec.toml"
    path.write_text(f'base = "{base}"\n{head}\n{vary}', encoding="utf-8")
    return path


START_AND_BALL = """
[[vary]]
key = "robot.start"
kind = "pose"
region = "near_backcourt"
margin_m = 0.5

[[vary]]
key = "balls[0].position"
kind = "point"
x = [-11.0, -7.0]
y = [-4.0, 4.0]

[[vary]]
key = "court.lighting"
kind = "choice"
values = ["midday", "sunset", "overcast"]
"""


def test_a_run_is_a_pure_function_of_the_spec_the_seed_and_its_index(tmp_path):
    spec = load_sweep_spec(write_spec(tmp_path, START_AND_BALL))
    again = load_sweep_spec(write_spec(tmp_path, START_AND_BALL))
    runs = [draw_run(spec, i) for i in (0, 5, 7)]
    assert [draw_run(again, i).values for i in (0, 5, 7)] == [r.values for r in runs]
    assert [r.seed for r in runs] == [draw_run(spec.with_runs(1000), i).seed for i in (0, 5, 7)]
    assert len({r.seed for r in runs}) == 3
    assert len({tuple(r.values["robot.start"]) for r in runs}) == 3
    other = load_sweep_spec(write_spec(tmp_path, START_AND_BALL, "runs = 10\nseed = 4\n"))
    assert draw_run(other, 0).values != runs[0].values


def test_drawn_values_are_what_the_scenario_gets_and_lie_in_their_distributions(tmp_path):
    spec = load_sweep_spec(write_spec(tmp_path, START_AND_BALL))
    x0, x1, y0, y1 = court_regions(COURT)["near_backcourt"]
    for index in range(40):
        run = draw_run(spec, index)
        x, y, heading_deg = run.values["robot.start"]
        assert x0 + 0.5 <= x <= x1 - 0.5 and y0 + 0.5 <= y <= y1 - 0.5
        assert -180.0 <= heading_deg <= 180.0
        assert run.scenario.robot.pose == pytest.approx((x, y, math.radians(heading_deg)))
        assert run.scenario.balls[0].position_m == pytest.approx(run.values["balls[0].position"])
        assert run.scenario.court.lighting.value == run.values["court.lighting"]
        assert run.scenario.seed == run.seed and run.scenario.name == f"spec_{index:05d}"
    lightings = {draw_run(spec, i).values["court.lighting"] for i in range(40)}
    assert lightings == {"midday", "sunset", "overcast"}


def test_impossible_draws_are_drawn_again_and_counted_with_their_reason(tmp_path):
    # Balls drawn across the net's line: those in the net are refused by the loader.
    vary = '[[vary]]\nkey = "balls[0].position"\nkind = "point"\nx = [-0.1, 0.1]\ny = [-3, 3]\n'
    spec = load_sweep_spec(write_spec(tmp_path, vary))
    runs = [draw_run(spec, i) for i in range(30)]
    assert sum(r.redraws for r in runs) > 5
    for run in runs:
        assert len(run.problems) == run.redraws
        assert all("balls[0].position" in p and "net" in p for p in run.problems)
        assert abs(run.values["balls[0].position"][0]) > COURT.net_thickness_m / 2.0


def test_keep_drops_the_key_with_its_probability(tmp_path):
    base = tomllib.loads((SCENARIOS / "avoid_player_standing.toml").read_text())
    assert base["players"]
    path = tmp_path / "spec.toml"
    path.write_text(
        f'base = "{SCENARIOS / "avoid_player_standing.toml"}"\nruns = 50\n'
        '[[vary]]\nkey = "players"\nkind = "keep"\np = 0.3\n'
        '[[vary]]\nkey = "players[0].heading_deg"\nkind = "heading"\n',  # in what is dropped
        encoding="utf-8",
    )
    spec = load_sweep_spec(path)
    kept = [draw_run(spec, i) for i in range(60)]
    assert all(bool(r.scenario.players) == r.values["players"] for r in kept)
    for run in (r for r in kept if r.values["players"]):
        drawn = math.radians(run.values["players[0].heading_deg"])
        assert run.scenario.players[0].heading_rad == pytest.approx(drawn)
    assert 8 <= sum(r.values["players"] for r in kept) <= 30


def test_one_value_for_several_keys(tmp_path):
    vary = (
        '[[vary]]\nkey = ["robot.start", "robot.parked_at"]\nkind = "pose"\n'
        'region = "near_backcourt"\nmargin_m = 0.5\n'
    )
    base = SCENARIOS / "track_fig8a.toml"  # told its start: prior = "parked"
    run = draw_run(load_sweep_spec(write_spec(tmp_path, vary, base=base)), 3)
    assert run.data["robot"]["start"] == run.data["robot"]["parked_at"] == run.values["robot.start"]


def test_a_materialized_run_loads_as_the_same_scenario(tmp_path):
    spec = load_sweep_spec(write_spec(tmp_path, START_AND_BALL))
    run = draw_run(spec, 4)
    path = tmp_path / "run.toml"
    path.write_text(scenario_toml(spec, run), encoding="utf-8")
    loaded = load_scenario(path)
    assert dataclasses.replace(loaded, source=run.scenario.source) == run.scenario
    assert "Run 4 of the sweep" in path.read_text()


@pytest.mark.parametrize(
    ("vary", "named"),
    [
        ('[[vary]]\nkey = "robot.strat"\nkind = "pose"\nregion = "court"\n', "robot.strat"),
        ('[[vary]]\nkey = "court.lightning"\nkind = "choice"\nvalues = ["x"]\n', "lightning"),
        ('[[vary]]\nkey = "balls[3].position"\nkind = "point"\nregion = "court"\n', "balls[3]"),
        ('[[vary]]\nkey = "players"\nkind = "keep"\n', "players"),
        ('[[vary]]\nkey = "duration_s"\nkind = "uniform"\nrange = [5.0, 5.0]\n', "empty range"),
        ('[[vary]]\nkey = "duration_s"\nkind = "uniform"\nrange = [9.0, 5.0]\n', "empty range"),
        ('[[vary]]\nkey = "duration_s"\nkind = "gaussian"\n', "unknown kind 'gaussian'"),
        ('[[vary]]\nkey = "robot.start"\nkind = "pose"\nregion = "mars"\n', "unknown region"),
        ('[[vary]]\nkey = "robot..start"\nkind = "pose"\nregion = "court"\n', "robot..start"),
        ('[[vary]]\nkey = "duration_s"\nkind = "choice"\nvalues = []\n', "non-empty"),
        ('[[vary]]\nkey = "duration_s"\nkind = "uniform"\nrange = [1, 2]\nspread = 1\n', "spread"),
        (
            '[[vary]]\nkey = "robot.start"\nkind = "pose"\nregion = "court"\nmargin_m = 7\n',
            "margin",
        ),
        # Every draw impossible: a ball always inside the net.
        (
            '[[vary]]\nkey = "balls[0].position"\nkind = "point"\nx = [-0.005, 0.005]\n'
            "y = [-1, 1]\n",
            "no valid scenario",
        ),  # fmt: skip
        ("", "at least one [[vary]]"),
        # An array the base lacks altogether (pickup_straight has no players, no start x).
        ('[[vary]]\nkey = "players[0].path"\nkind = "point"\nregion = "court"\n', "players[0]"),
        (
            '[[vary]]\nkey = "kidnap[0].to"\nkind = "pose"\nregion = "court"\n',
            "no kidnap[0]: the base has 0 of them",
        ),
        # Two entries for one key: the first's draw would be recorded but never used.
        (
            '[[vary]]\nkey = ["robot.start", "robot.parked_at"]\nkind = "pose"\nregion = "court"\n'
            '[[vary]]\nkey = "robot.parked_at"\nkind = "pose"\nregion = "near_half"\n',
            "'robot.parked_at' is varied twice",
        ),
        ('[[vary]]\nkey = "seed"\nkind = "integer"\nrange = [0, 1e30]\n', "2^53"),
        # Misspelt keys are named, not taken for missing ones.
        ('[[vary]]\nkey = "court.lighting"\nkind = "choice"\nvaleus = ["x"]\n', "'vary[0].valeus'"),
        ('[[vary]]\nkey = "balls[0].position"\nkind = "point"\nregoin = "court"\n', "regoin"),
        ('[[vary]]\nkeys = "duration_s"\nkind = "uniform"\nrange = [1, 2]\n', "'vary[0].keys'"),
    ],
)
def test_bad_specs_are_refused_naming_what_is_wrong(tmp_path, vary, named):
    with pytest.raises(ConfigError, match="spec.toml") as caught:
        load_sweep_spec(write_spec(tmp_path, vary))
    assert named in str(caught.value)


def test_a_bad_head_or_base_is_refused(tmp_path):
    with pytest.raises(ConfigError, match="runs"):
        load_sweep_spec(write_spec(tmp_path, START_AND_BALL, head="runs = 0\n"))
    with pytest.raises(ConfigError, match="unknown key"):
        load_sweep_spec(write_spec(tmp_path, START_AND_BALL, head="runs = 2\nrun = 3\n"))
    path = tmp_path / "nobase.toml"
    path.write_text('base = "missing.toml"\nruns = 2\n' + START_AND_BALL, encoding="utf-8")
    with pytest.raises(ConfigError, match="missing.toml: no such base scenario"):
        load_sweep_spec(path)
    bad_base = tmp_path / "bad_base.toml"
    bad_base.write_text('name = "x"\nduration_s = -1\n[robot]\nstart = [0, 0, 0]\n')
    path.write_text('base = "bad_base.toml"\nruns = 2\n' + START_AND_BALL, encoding="utf-8")
    with pytest.raises(ConfigError, match="bad_base.toml: key 'duration_s'"):
        load_sweep_spec(path)


@pytest.mark.parametrize("spec", sorted((SCENARIOS / "sweeps").glob("*.toml")), ids=str)
def test_the_shipped_specs_load_and_draw(spec):
    loaded = load_sweep_spec(spec)
    assert loaded.runs >= 100
    for index in range(20):
        run = draw_run(loaded, index)
        assert parse_scenario(run.data, source="<again>").robot == run.scenario.robot


def test_a_dropped_table_may_have_its_keys_drawn_and_array_items_drop_in_any_order(tmp_path):
    path = tmp_path / "spec.toml"
    path.write_text(
        f'base = "{SCENARIOS / "avoid_player_standing.toml"}"\nruns = 20\n'
        '[[vary]]\nkey = "players"\nkind = "keep"\n'
        '[[vary]]\nkey = "players[0].path[0]"\nkind = "point"\nx = [-7, -6]\ny = [-3.5, -2.5]\n',
        encoding="utf-8",
    )
    spec = load_sweep_spec(path)
    for run in (draw_run(spec, i) for i in range(20)):  # the players dropped after the draw
        players = run.scenario.players
        assert bool(players) == run.values["players"]
    three = SCENARIOS / "pickup_three.toml"
    vary = '[[vary]]\nkey = "balls[0]"\nkind = "keep"\n[[vary]]\nkey = "balls[1]"\nkind = "keep"\n'
    spec = load_sweep_spec(write_spec(tmp_path, vary, base=three))
    for run in (draw_run(spec, i) for i in range(20)):
        kept = [x for x, k in ((-9.0, "balls[0]"), (-8.4, "balls[1]")) if run.values[k]] + [-7.8]
        assert [b.position_m[0] for b in run.scenario.balls] == kept


def test_a_sweep_spec_as_the_base_is_refused_as_such(tmp_path):
    spec = write_spec(tmp_path, START_AND_BALL, base=SCENARIOS / "sweeps" / "pickups.toml")
    with pytest.raises(ConfigError, match="pickups.toml: a sweep spec; a sweep's base is a scen"):
        load_sweep_spec(spec)


def test_a_varied_seed_is_the_seed_the_run_records(tmp_path):
    vary = '[[vary]]\nkey = "seed"\nkind = "integer"\nrange = [1, 5]\n'
    spec = load_sweep_spec(write_spec(tmp_path, vary))
    for run in (draw_run(spec, i) for i in range(5)):
        assert run.seed == run.scenario.seed == run.values["seed"]  # what --seed reproduces
