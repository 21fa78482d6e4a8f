"""Scenarios: what world to build, what the stack is told, what to do, how to judge it.

``schema`` holds the loaded form, ``loader`` reads the TOML files. Only the composition code
(the CLI, the twin, benchmarks and tests) imports this package: the stack gets a ``Brief``.
"""

from ballbot.scenario.loader import load_scenario, parse_scenario
from ballbot.scenario.schema import (
    BALL_BOY_METRICS,
    LINK_COUNTERS,
    LOCALIZATION_METRICS,
    MAX_LINK_CORRUPTION,
    SURFACES,
    BallConfig,
    CourtConfig,
    Criterion,
    Distractor,
    Kidnap,
    Kit,
    Lighting,
    LinkConfig,
    MatchConfig,
    MetricConfig,
    MetricKind,
    Op,
    PlayerConfig,
    RobotStart,
    Scenario,
    SimConfig,
)
from ballbot.scenario.tasks import TASK_READERS

__all__ = [
    "BALL_BOY_METRICS",
    "LINK_COUNTERS",
    "MAX_LINK_CORRUPTION",
    "LOCALIZATION_METRICS",
    "SURFACES",
    "TASK_READERS",
    "BallConfig",
    "CourtConfig",
    "Criterion",
    "Distractor",
    "Kidnap",
    "Kit",
    "Lighting",
    "LinkConfig",
    "MatchConfig",
    "MetricConfig",
    "MetricKind",
    "Op",
    "PlayerConfig",
    "RobotStart",
    "Scenario",
    "SimConfig",
    "load_scenario",
    "parse_scenario",
]
