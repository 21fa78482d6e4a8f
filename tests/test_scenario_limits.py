"""Scenario files the loader must refuse, and what a criterion says of a missing metric.

Refused: what would crash later, what no court could hold, what no file should be (a FIFO, a
device, a megabyte, a nesting bomb).
"""

from __future__ import annotations

import math
import os

import pytest

from ballbot.config import ConfigError
from ballbot.geometry import ballbot_robot, itf_doubles_court
from ballbot.scenario import load_scenario
from ballbot.scenario.loader import MAX_SCENARIO_BYTES
from ballbot.scenario.placement import (
    ball_on_robot,
    ball_placement_problem,
    path_crosses_net,
    robot_placement_problem,
)
from tests.conftest import scenario_from
from tests.test_scenario import GOOD, write

COURT, ROBOT = itf_doubles_court(), ballbot_robot()

IMPOSSIBLE = [
    # (what, replace this, with this, the message must contain)
    (
        "odometry rate not dividing 100 Hz",
        "[[driver.steps]]",
        "[sim]\nodometry_rate_hz = 30.0\n[[driver.steps]]",
        ["'sim.odometry_rate_hz'", "does not divide the firmware's 100 Hz", "25"],
    ),
    (
        "odometry faster than the control tick",
        "[[driver.steps]]",
        "[sim]\nodometry_rate_hz = 200.0\n[[driver.steps]]",
        ["'sim.odometry_rate_hz'", "must be in [1, 100]"],
    ),
    (
        "physics step not dividing 10 ms",
        "[[driver.steps]]",
        "[sim]\nphysics_dt_s = 0.003\n[[driver.steps]]",
        ["'sim.physics_dt_s'", "does not divide the firmware's 10 ms", "0.0025"],
    ),
    (
        "start in the net",
        "start = [-8.0, -2.0, 90.0]",
        "start = [0.1, 1.0, 90.0]",
        ["'robot.start'", "overlaps the net"],
    ),
    (
        "start on a post",
        "start = [-8.0, -2.0, 90.0]",
        "start = [-0.2, 6.4, 0.0]",
        ["'robot.start'", "net post at y = +6.40"],
    ),
    (
        "parked in the net",
        "start = [-8.0, -2.0, 90.0]",
        'start = [-8.0, -2.0, 90.0]\nprior = "parked"\nparked_at = [0.0, -3.0, 0.0]',
        ["'robot.parked_at'", "overlaps the net"],
    ),
    (
        "ball in the net",
        "[[driver.steps]]",
        "[[balls]]\nposition = [0.02, 2.0]\n[[driver.steps]]",
        ["'balls[0].position'", "inside the net"],
    ),
    (
        "ball in a post",
        "[[driver.steps]]",
        "[[balls]]\nposition = [0.0, -6.43]\n[[driver.steps]]",
        ["'balls[0].position'", "inside a net post"],
    ),
    (
        "ball faster than any serve",
        "[[driver.steps]]",
        "[[balls]]\nposition = [3.0, 2.0]\nvelocity = [1e12, 0.0]\n[[driver.steps]]",
        ["'balls[0].velocity'", "at most 75 m/s"],
    ),
    (
        "ball under the robot",
        "[[driver.steps]]",
        "[[balls]]\nposition = [-8.0, -1.8]\n[[driver.steps]]",
        ["'balls[0].position'", "under the robot"],
    ),
    (
        "two balls in one place",
        "[[driver.steps]]",
        "[[balls]]\nposition = [3.0, 2.0]\n[[balls]]\nposition = [3.03, 2.0]\n[[driver.steps]]",
        ["'balls[1].position'", "overlaps balls[0]"],
    ),
    (
        "kidnap into a post",
        "[[driver.steps]]",
        "[[kidnap]]\nat_s = 1.0\nto = [0.0, -6.5, 90.0]\n[[driver.steps]]",
        ["'kidnap[0].to'", "net post"],
    ),
    (
        "player through the net",
        "[[driver.steps]]",
        "[[players]]\npath = [[-3.0, 1.0], [3.0, 2.0]]\n[[driver.steps]]",
        ["'players[0].path'", "walks through the net"],
    ),
    (
        "player looping back through the net",
        "[[driver.steps]]",
        "[[players]]\npath = [[-3.0, 1.0], [-3.0, 8.0], [3.0, 8.0], [3.0, 1.0]]\nloop = true\n"
        "[[driver.steps]]",
        ["'players[0].path'", "(leg 3)"],
    ),
    (
        "a link too corrupted to handshake",
        "[[driver.steps]]",
        '[link]\nhal = "serial"\ncorruption = 0.3\n[[driver.steps]]',
        ["'link.corruption'", "must be in [0, 0.05]"],
    ),
    (
        "a kidnap at the run's end (it would never happen)",
        "[[driver.steps]]",
        "[[kidnap]]\nat_s = 5.0\nto = [-5.0, -2.0, 0.0]\n[[driver.steps]]",
        ["'kidnap[0].at_s'", "before the run's end (5 s)"],
    ),
    (
        "a heading of 1e308 degrees",
        "start = [-8.0, -2.0, 90.0]",
        "start = [-8.0, -2.0, 1e308]",
        ["'robot.start'", "give one in [-360, 360]"],
    ),
    (
        "the robot's body past the fence",
        "start = [-8.0, -2.0, 90.0]",
        "start = [18.28, 9.14, 0.0]",
        ["'robot.start'", "reaches past the fence"],
    ),
    (
        "a comparison factor that overflows",
        'value = 1.0\n"""',
        'value = 1.0\n[[metrics]]\nname = "s"\nkind = "mean_speed"\n[[criteria]]\nmetric = "r"\n'
        'op = "<="\nthan = "s"\nfactor = 1e308\n"""',
        ["'criteria[1].factor'", "must be in (0, 1000000]"],
    ),
    (
        "a seed past 2^32 - 1, said in full",
        'name = "ok"',
        'name = "ok"\nseed = 4294967296',
        ["'seed'", "must be in [0, 4294967295], got 4294967296"],
    ),
    (
        "a criterion's missing policy",
        'value = 1.0\n"""',
        'value = 1.0\nmissing = "maybe"\n"""',
        ["'criteria[0].missing'", "'fail' or 'pass'"],
    ),
    (
        "a filter with no images to read",
        'value = 1.0\n"""',
        'value = 1.0\n[localization]\nenabled = true\n[sim]\ncameras = false\n"""',
        ["'localization.enabled'", "needs the cameras"],
    ),
    (
        "a player standing on the robot",
        'value = 1.0\n"""',
        'value = 1.0\n[[players]]\npath = [[-7.9, -1.6], [-5.0, -1.6]]\n"""',
        ["'players[0].path'", "would stand on the robot at its start"],
    ),
    (
        "particles for a filter that is off",
        'value = 1.0\n"""',
        'value = 1.0\n[localization]\nparticles = 500\n"""',
        ["'localization.particles'", "the filter is off"],
    ),
]


@pytest.mark.parametrize(
    ("old", "new", "expected"), [c[1:] for c in IMPOSSIBLE], ids=[c[0] for c in IMPOSSIBLE]
)
def test_what_would_crash_or_cannot_be_is_refused_at_load(tmp_path, old, new, expected):
    text = (GOOD + '"""').replace(old, new, 1).removesuffix('"""')
    assert text != GOOD
    with pytest.raises(ConfigError) as caught:
        load_scenario(write(tmp_path, text))
    message = str(caught.value)
    assert "\n" not in message
    for fragment in expected:
        assert fragment in message, message


def test_what_a_court_can_hold_is_accepted():
    # Beside the net, going round a post, a ball just clear of the net: all possible.
    scenario = scenario_from(
        {
            "robot": {"start": [-0.4, -3.0, 90.0]},
            "balls": [{"position": [0.06, 2.0]}, {"position": [-8.0, -2.5], "velocity": [70, 0]}],
            "players": [{"path": [[-3.0, 1.0], [-1.0, 7.5], [1.0, 7.5], [3.0, 1.0]]}],
            "kidnap": [{"at_s": 1.0, "to": [-0.5, 6.6, 0.0]}],
            "sim": {"odometry_rate_hz": 20.0, "physics_dt_s": 0.0025},
        }
    )
    assert scenario.sim.odometry_rate_hz == 20.0 and scenario.sim.physics_dt_s == 0.0025


def test_placement_geometry():
    # The footprint is a rectangle from 6 cm behind the rear axle to the pickup's front.
    rear, front, half = ROBOT.footprint_m
    assert robot_placement_problem(COURT, ROBOT, (-front - 0.02, 0.0, 0.0)) is None
    assert "net" in robot_placement_problem(COURT, ROBOT, (-front + 0.02, 0.0, 0.0))
    # Turned across the net's line beyond the posts: clear; its corner on the post: not.
    assert robot_placement_problem(COURT, ROBOT, (0.0, COURT.post_y_m + half + 0.1, 0.0)) is None
    assert "post" in robot_placement_problem(COURT, ROBOT, (0.0, COURT.post_y_m + half, 0.0))
    radius = 0.0335
    assert ball_placement_problem(COURT, radius, (0.01 + radius + 1e-3, 0.0)) is None
    assert ball_placement_problem(COURT, radius, (0.01 + radius - 1e-3, 0.0)) is not None
    assert ball_on_robot(ROBOT, (0.0, 0.0, math.pi / 2), radius, (0.0, front))
    assert not ball_on_robot(ROBOT, (0.0, 0.0, math.pi / 2), radius, (0.0, front + radius + 0.01))
    assert path_crosses_net(COURT, (-1.0, 0.0), (1.0, 0.0))
    assert not path_crosses_net(COURT, (-1.0, 7.0), (1.0, 7.0))
    assert path_crosses_net(COURT, (0.0, 8.0), (0.0, -8.0))  # along the net's line, through it
    assert not path_crosses_net(COURT, (0.0, 8.0), (0.0, 7.0))


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs FIFOs")
def test_a_fifo_or_a_device_is_refused_without_being_read(tmp_path):
    fifo = tmp_path / "scenario.toml"
    os.mkfifo(fifo)  # opening it to read would block until a writer came
    with pytest.raises(ConfigError, match="not a regular file"):
        load_scenario(fifo)
    with pytest.raises(ConfigError, match="not a regular file"):
        load_scenario("/dev/zero")
    with pytest.raises(ConfigError, match="not a regular file"):
        load_scenario(tmp_path)


def test_an_oversized_binary_or_nesting_file_is_refused(tmp_path):
    big = write(tmp_path, GOOD + "#" * MAX_SCENARIO_BYTES)
    with pytest.raises(ConfigError, match=f"at most {MAX_SCENARIO_BYTES}"):
        load_scenario(big)
    binary = tmp_path / "binary.toml"
    binary.write_bytes(b"name = \xff\xfe\n")
    with pytest.raises(ConfigError, match="not UTF-8"):
        load_scenario(binary)
    nested = tmp_path / "nested.toml"
    nested.write_text("x = " + "[" * 100_000 + "]" * 100_000 + "\n")
    with pytest.raises(ConfigError, match="nest too deep"):
        load_scenario(nested)


def test_a_byte_order_mark_is_read_past_and_control_characters_are_refused(tmp_path):
    bom = tmp_path / "bom.toml"
    bom.write_bytes(b"\xef\xbb\xbf" + GOOD.encode())  # as a Windows editor saves it
    assert load_scenario(bom).name == load_scenario(write(tmp_path, GOOD)).name
    named = GOOD.replace('name = "', 'name = "\\u001b[31m', 1)  # a terminal escape
    with pytest.raises(ConfigError, match=r"'name': control character '\\x1b' at 0"):
        load_scenario(write(tmp_path, named))
    described = GOOD.replace("\n", '\ndescription = """two\n\tlines"""\n', 1)
    assert load_scenario(write(tmp_path, described)).description == "two\n\tlines"


@pytest.mark.sim  # runs the twin
def test_a_criterion_may_let_a_missing_metric_pass():
    from sim.referee import judge  # noqa: PLC0415 - the twin's judge

    def criterion(missing: str):
        return scenario_from(
            {
                "metrics": [{"name": "trip", "kind": "watchdog_trip_after"}],
                "criteria": [{"metric": "trip", "op": "<=", "value": 0.3, "missing": missing}],
            }
        ).criteria

    assert [v.passed for v in judge(criterion("pass"), {"trip": math.nan})] == [True]
    assert [v.passed for v in judge(criterion("fail"), {"trip": math.nan})] == [False]
    assert [v.passed for v in judge(criterion("pass"), {"trip": 0.5})] == [False]


def test_counts_are_bounded_with_the_bound_named():
    balls = [{"position": [-10.0 + 0.2 * (i % 50), -4.0 + 0.2 * (i // 50)]} for i in range(101)]
    with pytest.raises(ConfigError, match="key 'balls': at most 100 tables, got 101"):
        scenario_from({"balls": balls})
    walk = {"path": [[-8.0, 1.0], [-8.0, 2.0]]}
    with pytest.raises(ConfigError, match="key 'players': at most 8 tables, got 9"):
        scenario_from({"players": [walk] * 9})
    long_walk = {"path": [[-8.0, 1.0 + (i % 2)] for i in range(1001)]}
    with pytest.raises(ConfigError, match=r"key 'players\[0\].path': at most 1000 points"):
        scenario_from({"players": [long_walk]})
    assert len(scenario_from({"balls": balls[:100]}).balls) == 100
