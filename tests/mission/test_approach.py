"""A goto's ball: when the intake has it, whatever the follower says next."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ballbot.geometry import ballbot_robot
from ballbot.mission.approach import BALL_RADIUS_M, ball_obstacle, ball_taken

ROBOT = ballbot_robot()


def ahead(pose, along_m: float, across_m: float = 0.0) -> np.ndarray:
    """The point ``along_m`` ahead of the rear axle and ``across_m`` to the left, court frame."""
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return np.array([pose[0] + c * along_m - s * across_m, pose[1] + s * along_m + c * across_m])


@pytest.mark.parametrize("heading", [0.0, 1.46, -2.5])
def test_a_ball_in_the_rollers_reach_within_their_opening_is_taken(heading):
    # Randomized sweep runs: off the run-in's end with the ball in the tube, or blocked by the
    # net with the ball at the rollers, the goto replanned towards the ball it had, found its
    # start occupied by it, and gave up.
    pose = (-1.64, -2.84, heading)
    assert ball_taken(pose, ahead(pose, ROBOT.intake_x_m), ROBOT)
    assert ball_taken(pose, ahead(pose, 0.413, 0.007), ROBOT)  # touching the top roller
    assert ball_taken(pose, ahead(pose, 0.1, 0.05), ROBOT)


@pytest.mark.parametrize(
    ("along", "across", "why"),
    [
        (ROBOT.roller_reach_m + 0.01, 0.0, "short of the top roller"),
        (0.6, 0.0, "in front of the car"),
        (ROBOT.intake_x_m, ROBOT.roller_opening_m / 2.0, "at the opening's edge: not in"),
        (ROBOT.intake_x_m, -0.3, "beside the car"),
        (-0.1, 0.0, "behind the rear axle"),
    ],
)
def test_a_ball_anywhere_else_is_not(along, across, why):
    pose = (2.0, 1.0, 0.7)
    assert not ball_taken(pose, ahead(pose, along, across), ROBOT), why


def test_no_ball_is_never_taken_and_no_obstacle():
    assert not ball_taken((0.0, 0.0, 0.0), None, ROBOT)
    assert ball_obstacle(None) is None
    disc = ball_obstacle(np.array([1.0, 2.0]))
    assert disc is not None and disc.centre == (1.0, 2.0) and disc.radius_m == BALL_RADIUS_M
