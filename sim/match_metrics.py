"""The referee's match metrics: which balls died, how the ball boy fetched them, how it kept out.

Pure functions of the truth log (``TruthLog``, with ``TruthLog.match``: the live windows, the
ball boy's poses, what its mission said), registered with the referee's other metrics
(``sim/referee.py``) and documented in docs/scenarios.md. A ball is dead from the first time it
lies at rest on the court (within the fence, not in the pickup, under 0.05 m/s for at least
0.5 s) with no live window in force: a ball that comes to rest during a point is dead when the
point ends. Each ball dies once (its first time), and is retrieved when it is then ejected from
the pickup (held, then out of it ahead of the car) with the rear axle within 1 m of the
delivery pose.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ballbot.geometry import itf_doubles_court
from ballbot.mission.driver import MissionStatus
from ballbot.scenario import MetricConfig, MetricKind, Scenario, placement

if TYPE_CHECKING:
    from sim.referee import TruthLog

REST_SPEED_MPS = 0.05  # a ball slower than this is at rest ...
REST_HOLD_S = 0.5  # ... if it stays so this long
DELIVER_RADIUS_M = 1.0  # an eject this near the delivery pose (the rear axle) is a delivery
COURT = itf_doubles_court()


@dataclass(frozen=True, slots=True, kw_only=True)
class MatchLog:
    """The match over a run (``TruthLog.match``).

    Attributes:
        live_s: the live windows, (t0_s, t1_s) each: play is on from t0 until t1.
        park: (x_m, y_m, theta_rad) the ball boy's parking pose (None: no ball boy).
        deliver: (x_m, y_m, theta_rad) its delivery pose (None: no ball boy).
        gave_up: (N,) at each truth sample, the balls the mission said it gave up on (NaN: it
            said nothing, no mission).
        attempts: (N,) likewise, the pickups it said it had tried (``MissionStatus.attempts``).
    """

    live_s: tuple[tuple[float, float], ...] = ()
    park: tuple[float, float, float] | None = None
    deliver: tuple[float, float, float] | None = None
    gave_up: np.ndarray = field(default_factory=lambda: np.zeros(0))
    attempts: np.ndarray = field(default_factory=lambda: np.zeros(0))


class MatchRecorder:
    """What the mission says at each truth sample, and the scenario's match: a ``MatchLog``."""

    def __init__(self, scenario: Scenario) -> None:
        # A ball boy's task (``BallBoyTask``) has both poses; other tasks neither.
        self._live = scenario.match.live_s
        self._park = getattr(scenario.driver, "park", None)
        self._deliver = getattr(scenario.driver, "deliver", None)
        self._gave_up: list[float] = []
        self._attempts: list[float] = []

    def record(self, status: MissionStatus | None) -> None:
        """Add one sample: the mission's status (``mission_status(driver)``), or None."""
        self._gave_up.append(math.nan if status is None else float(status.gave_up))
        self._attempts.append(math.nan if status is None else float(status.attempts))

    def log(self) -> MatchLog:
        """The samples so far, with the match."""
        return MatchLog(
            live_s=self._live,
            park=self._park,
            deliver=self._deliver,
            gave_up=np.array(self._gave_up, dtype=float),
            attempts=np.array(self._attempts, dtype=float),
        )


def is_live(t_s: np.ndarray, live_s: tuple[tuple[float, float], ...]) -> np.ndarray:
    """(N,) whether a live window is in force at each time (from its t0, until its t1)."""
    live = np.zeros(t_s.shape, dtype=bool)
    for t0, t1 in live_s:
        live |= (t_s >= t0 - 1e-9) & (t_s < t1 - 1e-9)
    return live


def ball_speeds_mps(t_s: np.ndarray, balls_m: np.ndarray) -> np.ndarray:
    """(N, B) each ball's speed from sample to sample (the first sample: the first step's)."""
    if len(t_s) < 2:
        return np.zeros(balls_m.shape[:2])
    step = np.linalg.norm(np.diff(balls_m, axis=0), axis=2) / np.diff(t_s)[:, None]
    return np.vstack([step[:1], step])


def _long_runs(flags: np.ndarray, t_s: np.ndarray, hold_s: float) -> np.ndarray:
    """(N,) the samples of ``flags``'s runs of True that last at least ``hold_s``."""
    edges = np.diff(np.concatenate([[0], flags.astype(int), [0]]))
    starts, ends = np.nonzero(edges == 1)[0], np.nonzero(edges == -1)[0] - 1
    out = np.zeros(flags.shape, dtype=bool)
    for start, end in zip(starts, ends, strict=True):
        if t_s[end] - t_s[start] >= hold_s - 1e-9:
            out[start : end + 1] = True
    return out


def dead_indices(log: TruthLog) -> np.ndarray:
    """(B,) the sample at which each ball became dead (-1: never).

    At rest on the court (within the fence, not held, under ``REST_SPEED_MPS``, for at least
    ``REST_HOLD_S``) with no live window in force; a ball waiting to appear is outside the
    fence, so it is not on the court.
    """
    half_x, half_y = COURT.area_half_extent_m
    xy = log.balls_m[..., :2]
    on_court = (np.abs(xy[..., 0]) <= half_x) & (np.abs(xy[..., 1]) <= half_y) & ~log.balls_held
    at_rest = on_court & (ball_speeds_mps(log.t_s, log.balls_m) < REST_SPEED_MPS)
    quiet = ~is_live(log.t_s, log.match.live_s)
    dead = np.full(log.balls_m.shape[1], -1)
    for ball in range(len(dead)):
        first = np.nonzero(_long_runs(at_rest[:, ball], log.t_s, REST_HOLD_S) & quiet)[0]
        dead[ball] = first[0] if first.size else -1
    return dead


def delivery_indices(log: TruthLog, dead: np.ndarray) -> np.ndarray:
    """(B,) the sample at which each dead ball was delivered (-1: never).

    The first sample after it died at which it left the pickup (held at the sample before) and
    lay ahead of the car, with the rear axle within ``DELIVER_RADIUS_M`` of the delivery pose.
    """
    out = np.full(len(dead), -1)
    if log.match.deliver is None or len(log.t_s) < 2:
        return out
    near = np.hypot(*(log.pose[:, :2] - np.asarray(log.match.deliver[:2])).T) <= DELIVER_RADIUS_M
    ejected = log.balls_held[:-1] & ~log.balls_held[1:] & log.ball_in_front[1:]  # (N - 1, B)
    for ball, died in enumerate(dead):
        if died < 0:
            continue
        hits = np.nonzero(ejected[died:, ball] & near[died + 1 :])[0]
        out[ball] = died + 1 + hits[0] if hits.size else -1
    return out


def _in_window(log: TruthLog, indices: np.ndarray, metric: MetricConfig) -> np.ndarray:
    """(B,) whether each sample index (-1: none) falls in the metric's window."""
    times = np.where(indices >= 0, log.t_s[np.maximum(indices, 0)], np.nan)
    return (times >= metric.from_s - 1e-9) & (times <= metric.to_s + 1e-9)


def _dead_balls(log: TruthLog, w: np.ndarray, metric: MetricConfig) -> float:
    """Balls that became dead in the window."""
    if not w.any():
        return math.nan
    return float(np.sum(_in_window(log, dead_indices(log), metric)))


def _retrieval_times_s(log: TruthLog, metric: MetricConfig) -> np.ndarray:
    """Seconds from dead to delivered, for each ball delivered in the window."""
    dead = dead_indices(log)
    delivered = delivery_indices(log, dead)
    mask = _in_window(log, delivered, metric)
    return log.t_s[delivered[mask]] - log.t_s[dead[mask]]


def _balls_retrieved(log: TruthLog, w: np.ndarray, metric: MetricConfig) -> float:
    """Dead balls delivered in the window."""
    return float(_retrieval_times_s(log, metric).size) if w.any() else math.nan


def _retrieval_time_mean(log: TruthLog, w: np.ndarray, metric: MetricConfig) -> float:
    times = _retrieval_times_s(log, metric)
    return float(np.mean(times)) if times.size else math.nan


def _retrieval_time_max(log: TruthLog, w: np.ndarray, metric: MetricConfig) -> float:
    times = _retrieval_times_s(log, metric)
    return float(np.max(times)) if times.size else math.nan


def on_court_lines(pose: np.ndarray, footprint_m: tuple[float, float, float]) -> np.ndarray:
    """(N,) whether the footprint at each pose (N, 3) overlaps the doubles court, lines and all.

    The separating axis test of the footprint (an oriented rectangle) against the court's
    outer rectangle (``Court.outer_corners_m``; the lines lie inside it).
    """
    rear, front, half = footprint_m
    hx, hy = COURT.half_length_m, COURT.doubles_width_m / 2.0
    cos, sin = np.cos(pose[:, 2])[:, None], np.sin(pose[:, 2])[:, None]
    local = np.array([[rear, -half], [front, -half], [front, half], [rear, half]])
    x = pose[:, :1] + cos * local[:, 0] - sin * local[:, 1]  # (N, 4) the corners
    y = pose[:, 1:2] + sin * local[:, 0] + cos * local[:, 1]
    along = (pose[:, :1] * cos + pose[:, 1:2] * sin)[:, 0]  # the rear axle on the car's axes
    across = (-pose[:, :1] * sin + pose[:, 1:2] * cos)[:, 0]
    # The court's half extent along the car's axes.
    reach_along = (hx * np.abs(cos) + hy * np.abs(sin))[:, 0]
    reach_across = (hx * np.abs(sin) + hy * np.abs(cos))[:, 0]
    return (
        (x.min(axis=1) <= hx)
        & (x.max(axis=1) >= -hx)
        & (y.min(axis=1) <= hy)
        & (y.max(axis=1) >= -hy)
        & (along + rear <= reach_along)
        & (along + front >= -reach_along)
        & (np.abs(across) - half <= reach_across)
    )


def _incursions_during_play(log: TruthLog, w: np.ndarray, metric: MetricConfig) -> float:
    """Entries of the footprint onto the doubles court while play is live, in the window."""
    if not w.any():
        return math.nan
    inside = on_court_lines(log.pose, placement.ROBOT.footprint_m) & is_live(
        log.t_s, log.match.live_s
    )
    entries = inside & ~np.concatenate([[False], inside[:-1]])
    return float(np.sum(entries & w))


def _repark_errors(log: TruthLog, w: np.ndarray) -> tuple[float, float]:
    """Distance (m) and heading error (rad) of the true pose from the parking pose at the end."""
    end = np.nonzero(w)[0]
    if log.match.park is None or not end.size:
        return math.nan, math.nan
    pose, park = log.pose[end[-1]], np.asarray(log.match.park)
    heading = abs((pose[2] - park[2] + math.pi) % (2.0 * math.pi) - math.pi)
    return float(np.hypot(*(pose[:2] - park[:2]))), float(heading)


def _repark_error(log: TruthLog, w: np.ndarray, metric: MetricConfig) -> float:
    return _repark_errors(log, w)[0]


def _repark_heading_error(log: TruthLog, w: np.ndarray, metric: MetricConfig) -> float:
    return math.degrees(_repark_errors(log, w)[1])


def _gave_up(log: TruthLog, w: np.ndarray, metric: MetricConfig) -> float:
    """What the mission last said in the window it had given up on (NaN: no mission)."""
    return _last_said(log.match.gave_up, w)


def _pickup_attempts(log: TruthLog, w: np.ndarray, metric: MetricConfig) -> float:
    """The pickups the mission last said in the window it had tried (NaN: no mission)."""
    return _last_said(log.match.attempts, w)


def _balls_picked_up(log: TruthLog, w: np.ndarray, metric: MetricConfig) -> float:
    """Balls that went into the pickup in the window (each once: held after not held)."""
    held = log.balls_held[w]
    if len(held) < 2:
        return math.nan if not len(held) else 0.0
    came = held[1:] & ~held[:-1]
    return float(np.sum(np.any(came, axis=0)))


def _last_said(said: np.ndarray, w: np.ndarray) -> float:
    end = np.nonzero(w)[0]
    if said.size != w.size or not end.size:
        return math.nan
    return float(said[end[-1]])


# Kinds computed here, by the window's samples and the metric's own window (its times).
MATCH_METRICS: dict[MetricKind, Callable[[TruthLog, np.ndarray, MetricConfig], float]] = {
    MetricKind.DEAD_BALLS: _dead_balls,
    MetricKind.BALLS_RETRIEVED: _balls_retrieved,
    MetricKind.RETRIEVAL_TIME_MEAN: _retrieval_time_mean,
    MetricKind.RETRIEVAL_TIME_MAX: _retrieval_time_max,
    MetricKind.INCURSIONS_DURING_PLAY: _incursions_during_play,
    MetricKind.REPARK_ERROR: _repark_error,
    MetricKind.REPARK_HEADING_ERROR: _repark_heading_error,
    MetricKind.GAVE_UP: _gave_up,
    MetricKind.PICKUP_ATTEMPTS: _pickup_attempts,
    MetricKind.BALLS_PICKED_UP: _balls_picked_up,
}
