"""The Brief: everything the stack is told when it starts, and nothing a robot could not know.

A real robot is put down by the court and told a few things: roughly where it stands (a prior:
the corner start, one of two zones, nowhere in particular, or its surveyed parking spot), the
court it is on and the colour of its surface, where its camera mount should point, and what to
do. That is a ``Brief``. The twin builds one from a scenario (``Scenario.brief()``); the robot's
runtime builds one from its own config. The stack's drivers are made from a Brief and never see
a scenario: not the true start pose, not where the balls are, not the players' paths.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from ballbot.court_raster import SurfaceColours
from ballbot.geometry import Court, itf_doubles_court
from ballbot.localization.priors import StartPrior
from ballbot.mission.ball_boy_task import BallBoyTask
from ballbot.mission.goto_task import GotoTask
from ballbot.mission.script import ScriptTask

# What the stack can be told to do: one frozen dataclass per ``[driver] kind``, each with a
# ``kind`` class attribute. New kinds join the union and the composition's registry.
Task = ScriptTask | GotoTask | BallBoyTask


@dataclass(frozen=True, slots=True, kw_only=True)
class LocalizationConfig:
    """Whether the stack localizes as it goes, and with how many particles."""

    enabled: bool = False
    particles: int | None = None  # None: the default for the start prior

    def __post_init__(self) -> None:
        if self.particles is not None and self.particles < 1:
            raise ValueError(f"particles must be positive, got {self.particles}")


@dataclass(frozen=True, slots=True, kw_only=True)
class Brief:
    """What the stack is told at start (made once, before the first event).

    Attributes:
        prior: what the stack knows of where it starts.
        parked_at: the surveyed parking spot (x_m, y_m, theta_rad), with ``StartPrior.PARKED``
            only.
        prior_spread: (position_std_m, heading_std_rad) of a known start (the corner, the
            parking spot) when it is known better or worse than the prior's default (placed by
            hand: 0.3 m, 8 degrees); None: the default.
        court: the court's geometry (ITF lines, net, posts).
        surface: the court's, run-off's and lines' colours.
        mount_rad: the camera mount's setpoint at start (pan_rad, tilt_rad); the twin starts the
            rig there, a robot's runtime sends it first.
        task: what to do (the ``[driver]`` table).
        localization: whether and how to localize.
    """

    prior: StartPrior
    parked_at: tuple[float, float, float] | None = None
    prior_spread: tuple[float, float] | None = None
    court: Court = field(default_factory=itf_doubles_court)
    surface: SurfaceColours
    mount_rad: tuple[float, float]
    task: Task
    localization: LocalizationConfig = field(default_factory=LocalizationConfig)

    def __post_init__(self) -> None:
        if (self.prior is StartPrior.PARKED) != (self.parked_at is not None):
            raise ValueError(
                f"a parking spot goes with the parked prior and only with it (prior "
                f"{self.prior.value}, parked_at {self.parked_at})"
            )
        if self.prior_spread is not None and not all(v > 0.0 for v in self.prior_spread):
            raise ValueError(f"a prior's spread is positive, got {self.prior_spread}")
        values = (*self.mount_rad, *(self.parked_at or ()), *(self.prior_spread or ()))
        if not all(math.isfinite(v) for v in values):
            raise ValueError(f"a Brief needs finite numbers, got {self!r}")
