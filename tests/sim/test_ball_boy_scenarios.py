"""The ball boy in the twin: the shipped ball-boy scenarios and the demo pass, end to end.

Each runs the whole stack as ``ballbot sim run`` does (cameras at 15 Hz, the particle filter,
the obstacle watch, the tree) against the twin's physics and referee; the criteria are the
scenarios' own (every dead ball delivered, none given up, no incursion during play, no contact
or collision, re-parked within 0.15 m, and each scenario's own).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from ballbot.cli.compose import make_driver
from ballbot.scenario import load_scenario
from sim.runner import run_scenario

pytestmark = [pytest.mark.sim, pytest.mark.render]
SCENARIOS = Path(__file__).parent.parent.parent / "scenarios"


@pytest.mark.parametrize(
    "name",
    [
        "ball_boy_single",
        "ball_boy_three",
        "ball_boy_rally",
        "ball_boy_player",
        "ball_boy_far",
        "default",
    ],
)
def test_the_ball_boy_does_its_job(name):
    result = run_scenario(load_scenario(SCENARIOS / f"{name}.toml"), make_driver)
    failed = [v.criterion.name for v in result.verdicts if not v.passed]
    assert result.success, f"{name}: failed {failed} with {result.metrics}"
