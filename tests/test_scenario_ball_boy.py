"""The ``ball_boy`` driver's table, loaded strictly into SI units; bad ones refused by name."""

from __future__ import annotations

import math

import pytest

from ballbot.config import ConfigError
from ballbot.mission.ball_boy_task import BallBoyTask
from tests.conftest import scenario_from

PARK, DELIVER = [-1.2, -6.6, 90.0], [-13.2, -4.5, 180.0]
LOCALIZING = {"sim": {"cameras": True}, "localization": {"enabled": True}}


def ball_boy(**driver) -> object:
    table = {"kind": "ball_boy", "park": PARK, "deliver": DELIVER, **driver}
    return scenario_from({"driver": table, **LOCALIZING})


def test_a_ball_boy_loads_into_si_with_its_defaults():
    task = ball_boy(quiet_s=3.0, max_balls=2).driver
    assert isinstance(task, BallBoyTask)
    assert task.park == pytest.approx((-1.2, -6.6, math.pi / 2))
    assert task.deliver == pytest.approx((-13.2, -4.5, math.pi))
    assert (task.quiet_s, task.max_balls, task.retries, task.tick_hz) == (3.0, 2, 2, 10.0)
    assert ball_boy(tour_after_delivery=True).driver.tour_after_delivery is True


@pytest.mark.parametrize(
    ("driver", "fragment"),
    [
        ({"park": [0.0, 0.5, 90.0]}, "overlaps the net"),
        ({"deliver": [30.0, 0.0, 0.0]}, "outside the fenced area"),
        ({"park": [1.0, 2.0]}, "expected an array of 3 numbers"),
        ({"max_balls": 4}, "max_balls"),
        ({"retries": -1}, "retries"),
        ({"quiet_s": 0.0}, "quiet_s"),
        ({"cruise_mps": 3.0}, "cruise_mps"),
        ({"deadafter_s": 2.0}, "did you mean 'dead_after_s'"),
        ({"park": [-5.0, 0.0, 0.0]}, "is on the court"),
        ({"deliver": [-11.8, -4.5, 0.0]}, "is on the court"),
        ({"tour_after_delivery": 1}, "expected true or false"),
    ],
    ids=[
        "park-in-net",
        "deliver-past-fence",
        "short",
        "tube",
        "retries",
        "quiet",
        "fast",
        "typo",
        "park-on-court",
        "deliver-on-line",
        "tour-flag",
    ],
)
def test_a_bad_ball_boy_is_refused_by_name(driver, fragment):
    with pytest.raises(ConfigError, match="driver") as error:
        ball_boy(**driver)
    assert fragment in str(error.value)


def test_a_ball_boy_needs_the_filter():
    table = {"kind": "ball_boy", "park": PARK, "deliver": DELIVER}
    with pytest.raises(ConfigError, match=r"set \[localization\] enabled = true"):
        scenario_from({"driver": table})
