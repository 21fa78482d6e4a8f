"""Balls that come into play later: where they wait, and putting each on the court on time.

A ball with ``appear_s`` > 0 (``BallConfig``) waits out of the scene until then: resting on the
ground plane (infinite to collisions) far outside the fence and beyond the cameras' far plane
(5 x the model's 20 m extent, from a camera on the court), the balls 0.5 m apart. At its time
it is put on the court at its position with its velocity: a serve into the net, a rally ball
rolling to the fence. The world checks before every physics step (``World.step``).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ballbot.scenario import BallConfig, placement

if TYPE_CHECKING:
    from sim.world import World

BALL_PARKING_M = (150.0, 0.0)
BALL_PARKING_SPACING_M = 0.5


def ball_parking_m(index: int, radius_m: float) -> tuple[float, float, float]:
    """Where ball ``index`` waits, out of the scene, until it appears (court frame, m)."""
    x_m, y_m = BALL_PARKING_M
    return (x_m, y_m + BALL_PARKING_SPACING_M * index, radius_m)


def ball_start(ball: BallConfig, index: int, radius_m: float) -> tuple[tuple, tuple]:
    """Ball ``index``'s centre and velocity at t = 0: on the court, or waiting at rest."""
    if ball.appear_s > 0.0:
        return ball_parking_m(index, radius_m), (0.0, 0.0, 0.0)
    return (*ball.position_m, radius_m), (*ball.velocity_mps, 0.0)


class BallSchedule:
    """The balls still to come, soonest first; ``next_s`` is when the next is due (inf: none)."""

    def __init__(self, balls: tuple[BallConfig, ...]) -> None:
        self._balls = balls
        self._due = sorted((b.appear_s, i) for i, b in enumerate(balls) if b.appear_s > 0.0)
        self.next_s = self._due[0][0] if self._due else math.inf

    def release(self, world: World) -> None:
        """Put each ball whose time has come on the court, at its position with its velocity.

        A ball due where the car's footprint, or another ball, is waits until the spot is free
        (a ball is not served into the robot): put there, the overlap would blow up.
        """
        pose = tuple(world.car_pose())
        balls_xy = world.ball_positions_m()[:, :2]
        radius = world.ball_radius_m
        for entry in [d for d in self._due if d[0] <= world.time_s + 1e-9]:
            ball = self._balls[entry[1]]
            gaps = np.hypot(*(balls_xy - np.asarray(ball.position_m)).T)
            if np.any(gaps < 2.0 * radius) or placement.ball_on_robot(
                placement.ROBOT, pose, radius, ball.position_m
            ):
                continue
            self._due.remove(entry)
            world.place_ball(entry[1], (*ball.position_m, radius), (*ball.velocity_mps, 0.0))
            balls_xy[entry[1]] = ball.position_m
        self.next_s = self._due[0][0] if self._due else math.inf
