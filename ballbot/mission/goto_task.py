"""What a ``goto`` is told to do (``[driver] kind = "goto"``): a pose or a ball, and how.

The task, as the Brief carries it; ``ballbot.mission.goto`` is the driver that does it.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import ClassVar


class PoseSource(enum.Enum):
    """Where the goto driver's pose comes from."""

    MCL = "mcl"
    MOCAP = "mocap"


@dataclass(frozen=True, slots=True, kw_only=True)
class GotoTask:
    """Drive to a pose, or into a ball (exactly one of ``goal`` and ``ball``).

    Attributes:
        goal: (x_m, y_m, theta_rad) where the rear axle should stop.
        ball: (x_m, y_m) of a ball to pick up.
        controller: the steering law's name (the composition's registry).
        pose: where the pose comes from.
        cruise_mps: the speed on straight, clear path.
        tolerance_m: arrival: the rear axle this near the goal ...
        tolerance_rad: ... and this near its heading.
        max_replans: give up after this many replans.
        obstacles: look for obstacles in stereo, put them in the cost map, drive round them.
    """

    kind: ClassVar[str] = "goto"
    goal: tuple[float, float, float] | None = None
    ball: tuple[float, float] | None = None
    controller: str = "stanley"
    pose: PoseSource = PoseSource.MCL
    cruise_mps: float = 1.0
    tolerance_m: float = 0.05
    tolerance_rad: float = math.radians(5.0)
    max_replans: int = 5
    obstacles: bool = True

    def __post_init__(self) -> None:
        if (self.goal is None) == (self.ball is None):
            raise ValueError("a goto task has a goal pose or a ball, one of them")
        if not all(math.isfinite(v) for v in (*(self.goal or ()), *(self.ball or ()))):
            raise ValueError(f"a goto task needs finite numbers, got {self!r}")
        if not (0.05 <= self.cruise_mps <= 2.0):
            raise ValueError(f"cruise_mps must be in [0.05, 2] m/s, got {self.cruise_mps}")
        if not (self.tolerance_m > 0.0 and 0.0 < self.tolerance_rad <= math.pi):
            raise ValueError("arrival tolerances must be positive")
