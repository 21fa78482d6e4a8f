"""What the ball boy is told (``[driver] kind = "ball_boy"``): where to wait, where to deliver.

The task, as the Brief carries it; ``ballbot.mission.ball_boy`` is the driver that does it.
Everything here is something a person standing by the court could tell the robot: its parking
spot beside the net post, where the server wants the balls, and how patient to be. Nothing of
the match itself (where balls will die, who plays) is in it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar


@dataclass(frozen=True, slots=True, kw_only=True)
class BallBoyTask:
    """Wait parked, fetch dead balls, deliver them, re-park.

    Attributes:
        park: (x_m, y_m, theta_rad) the rear axle's parking pose (beside the net post, outside
            the doubles sideline, facing the court).
        deliver: (x_m, y_m, theta_rad) where balls are handed over (the server's side of the
            baseline, in the run-off).
        tick_hz: the behaviour tree's rate.
        dead_after_s: a tracked ball at rest this long, with no live play, is dead.
        live_ball_mps: a tracked ball faster than this means the point is live ...
        live_player_mps: ... and so does a player moving faster than this (running) ...
        quiet_s: ... until this long has passed without either.
        player_clear_m: no player may stand within this of a dead ball (they may pick it up).
        max_balls: balls per trip (the pickup's tube holds three).
        retries: pickup attempts after the first, each from a new approach, before giving up.
        cruise_mps: the speed on clear, straight path.
        deliver_wait_s: at the delivery pose, the longest wait for a request before ejecting.
        tour_after_delivery: after a delivery the point's search goes on, from the delivery
            pose: its tour from where its first ball cut it short, or from its first viewpoint
            (False: the point's first ball taken ends its search).
    """

    kind: ClassVar[str] = "ball_boy"
    park: tuple[float, float, float]
    deliver: tuple[float, float, float]
    tick_hz: float = 10.0
    dead_after_s: float = 1.2
    live_ball_mps: float = 2.0
    live_player_mps: float = 1.6
    quiet_s: float = 2.0
    player_clear_m: float = 1.0
    max_balls: int = 3
    retries: int = 2
    cruise_mps: float = 1.5
    deliver_wait_s: float = 0.0
    tour_after_delivery: bool = False

    def __post_init__(self) -> None:
        if not all(math.isfinite(v) for v in (*self.park, *self.deliver)):
            raise ValueError(f"a ball boy's poses are finite, got {self.park}, {self.deliver}")
        if not (1.0 <= self.tick_hz <= 50.0):
            raise ValueError(f"tick_hz must be in [1, 50], got {self.tick_hz}")
        positive = {
            "dead_after_s": self.dead_after_s,
            "live_ball_mps": self.live_ball_mps,
            "live_player_mps": self.live_player_mps,
            "quiet_s": self.quiet_s,
            "player_clear_m": self.player_clear_m,
        }
        for name, value in positive.items():
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be positive, got {value}")
        if not (1 <= self.max_balls <= 3):
            raise ValueError(
                f"max_balls must be 1 to 3 (the tube holds three), got {self.max_balls}"
            )
        if not (0 <= self.retries <= 5):
            raise ValueError(f"retries must be 0 to 5, got {self.retries}")
        if not (0.05 <= self.cruise_mps <= 2.0):
            raise ValueError(f"cruise_mps must be in [0.05, 2] m/s, got {self.cruise_mps}")
        if not (math.isfinite(self.deliver_wait_s) and self.deliver_wait_s >= 0.0):
            raise ValueError(f"deliver_wait_s must be >= 0, got {self.deliver_wait_s}")
