"""The ``[match]`` table: the live points the referee knows of, and what needs a ball boy.

``live = [[t0_s, t1_s], ...]``: play is on from t0 until t1, the windows sorted, apart and
within the run. The match is truth: the referee judges the ball boy by it (``sim/
match_metrics.py``), the stack never hears of it (``Scenario.brief()``). The keys are
documented in docs/scenarios.md.
"""

from __future__ import annotations

from ballbot.config import Table
from ballbot.mission.ball_boy_task import BallBoyTask
from ballbot.scenario.schema import BALL_BOY_METRICS, MatchConfig, Scenario


def read_match(table: Table, duration_s: float) -> MatchConfig:
    """The ``[match]`` table (empty: no live points)."""
    live = table.rows("live", "t0_s, t1_s", min_count=0) if table.has("live") else ()
    end_s = 0.0
    for index, (t0, t1) in enumerate(live):
        if not 0.0 <= t0 < t1 <= duration_s:
            raise table.error(
                "live",
                f"window {index} [{t0:g}, {t1:g}]: give 0 <= t0 < t1 <= the run's "
                f"duration ({duration_s:g} s)",
            )
        if index and t0 <= end_s:
            raise table.error(
                "live",
                f"window {index} [{t0:g}, {t1:g}] does not start after window {index - 1} ends "
                f"({end_s:g} s): give the windows in time order, apart",
            )
        end_s = t1
    config = MatchConfig(live_s=tuple((t0, t1) for t0, t1 in live))
    table.finish()
    return config


def check_match(scenario: Scenario, top: Table) -> None:
    """The kinds measured against a ball boy's poses need a ball boy to measure."""
    if isinstance(scenario.driver, BallBoyTask):
        return
    for index, metric in enumerate(scenario.metrics):
        if metric.kind in BALL_BOY_METRICS:
            raise top.error(
                f"metrics[{index}].kind",
                f"{metric.kind.value!r} measures a ball boy (its delivery and parking poses): "
                "set [driver] kind = 'ball_boy'",
            )
