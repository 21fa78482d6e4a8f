"""The referee: records ground truth during a run and computes the scenario's metrics from it.

Metrics are pure functions of the truth log over a time window; each kind is documented in
docs/scenarios.md. Truth never reaches the stack: only the runner feeds this module.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ballbot.scenario import Criterion, MetricConfig, MetricKind
from sim.world import Truth


@dataclass(frozen=True, slots=True, kw_only=True)
class TruthLog:
    """Ground truth sampled at every odometry event of a run.

    Attributes:
        t_s: (N,) sample times.
        pose: (N, 3) x_m, y_m, theta_rad of the rear-axle centre.
        speed_mps: (N,) true signed forward speed.
        commanded_speed_mps: (N,) speed the stack commanded (after limits).
        encoder_distance_m: (N,) the encoder's cumulative distance.
        balls_m: (N, B, 3) ball centres.
        balls_held: (N, B) ball inside the pickup.
        ball_in_front: (N, B) ball ahead of the car.
        watchdog_trips: (last DRIVE received, motors stopped) firmware times of every trip.
        link_cut_s: when the serial line was cut, if it was.
    """

    t_s: np.ndarray
    pose: np.ndarray
    speed_mps: np.ndarray
    commanded_speed_mps: np.ndarray
    encoder_distance_m: np.ndarray
    balls_m: np.ndarray
    balls_held: np.ndarray
    ball_in_front: np.ndarray
    watchdog_trips: tuple[tuple[float, float], ...] = ()
    link_cut_s: float | None = None


class TruthRecorder:
    """Accumulates truth samples; ``log()`` turns them into arrays."""

    def __init__(self, n_balls: int) -> None:
        self._n_balls = n_balls
        self._rows: list[tuple[Truth, float, float]] = []

    def record(
        self, truth: Truth, *, commanded_speed_mps: float, encoder_distance_m: float
    ) -> None:
        """Add one sample."""
        self._rows.append((truth, commanded_speed_mps, encoder_distance_m))

    def log(
        self,
        *,
        watchdog_trips: tuple[tuple[float, float], ...] = (),
        link_cut_s: float | None = None,
    ) -> TruthLog:
        """The samples so far as arrays, with the run's firmware events."""
        truths = [row[0] for row in self._rows]
        n, b = len(truths), self._n_balls
        return TruthLog(
            t_s=np.array([t.t_s for t in truths]),
            pose=np.array([t.pose for t in truths]).reshape(-1, 3),
            speed_mps=np.array([t.speed_mps for t in truths]),
            commanded_speed_mps=np.array([row[1] for row in self._rows]),
            encoder_distance_m=np.array([row[2] for row in self._rows]),
            balls_m=np.array([t.ball_positions_m for t in truths]).reshape(n, b, 3),
            balls_held=np.array([t.balls_held for t in truths], dtype=bool).reshape(n, b),
            ball_in_front=np.array([t.ball_in_front for t in truths], dtype=bool).reshape(n, b),
            watchdog_trips=tuple(watchdog_trips),
            link_cut_s=link_cut_s,
        )


def circle_fit_radius_m(points: np.ndarray) -> float:
    """Least-squares (Kasa) circle radius through (N, 2) points; NaN for fewer than 3."""
    if len(points) < 3:
        return math.nan
    a = np.column_stack([points, np.ones(len(points))])
    b = np.sum(points**2, axis=1)
    (c0, c1, c2), *_ = np.linalg.lstsq(a, b, rcond=None)
    return float(np.sqrt(c2 + (c0 / 2.0) ** 2 + (c1 / 2.0) ** 2))


def _window(log: TruthLog, metric: MetricConfig) -> np.ndarray:
    return (log.t_s >= metric.from_s - 1e-9) & (log.t_s <= metric.to_s + 1e-9)


def _last(mask: np.ndarray) -> int:
    indices = np.nonzero(mask)[0]
    return int(indices[-1]) if indices.size else -1


def _turning_radius(log: TruthLog, w: np.ndarray) -> float:
    return circle_fit_radius_m(log.pose[w, :2])


def _mean_speed(log: TruthLog, w: np.ndarray) -> float:
    return float(np.mean(log.speed_mps[w])) if w.any() else math.nan


def _max_speed_error(log: TruthLog, w: np.ndarray) -> float:
    """Worst relative deviation of the true speed from the commanded speed."""
    commanded = log.commanded_speed_mps[w]
    if not w.any() or np.any(np.abs(commanded) < 1e-6):
        return math.nan
    return float(np.max(np.abs(log.speed_mps[w] - commanded) / np.abs(commanded)))


def _signed_path_m(log: TruthLog, w: np.ndarray) -> float:
    xy = log.pose[w, :2]
    steps = np.hypot(*np.diff(xy, axis=0).T)
    return float(np.sum(np.sign(log.speed_mps[w][1:]) * steps))


def _distance(log: TruthLog, w: np.ndarray) -> float:
    return float(np.sum(np.hypot(*np.diff(log.pose[w, :2], axis=0).T)))


def _encoder_error(log: TruthLog, w: np.ndarray) -> float:
    """|encoder distance - true signed path length| over the window."""
    encoder = log.encoder_distance_m[w]
    if encoder.size < 2:
        return math.nan
    return abs(float(encoder[-1] - encoder[0]) - _signed_path_m(log, w))


def _heading_change(log: TruthLog, w: np.ndarray) -> float:
    theta = np.unwrap(log.pose[w, 2])
    return float(theta[-1] - theta[0]) if theta.size else math.nan


def _displacement(log: TruthLog, w: np.ndarray) -> float:
    xy = log.pose[w, :2]
    return float(np.hypot(*(xy[-1] - xy[0]))) if len(xy) else math.nan


def _balls_collected(log: TruthLog, w: np.ndarray) -> float:
    end = _last(w)
    return float(np.sum(log.balls_held[end])) if end >= 0 else math.nan


def _balls_ejected(log: TruthLog, w: np.ndarray) -> float:
    """Balls held at some time in the window and, at its end, out of the pickup and ahead."""
    end = _last(w)
    if end < 0:
        return math.nan
    was_held = np.any(log.balls_held[w], axis=0)
    return float(np.sum(was_held & ~log.balls_held[end] & log.ball_in_front[end]))


def _watchdog_trip_after(log: TruthLog, w: np.ndarray) -> float:
    """Firmware time from the last DRIVE received to motors off, at the first trip.

    The first trip in the window, and after the cut if the line was cut.
    """
    start = log.t_s[w][0] if w.any() else math.inf
    if log.link_cut_s is not None:
        start = max(start, log.link_cut_s)
    for last_drive_s, stopped_s in log.watchdog_trips:
        if stopped_s >= start:
            return stopped_s - last_drive_s
    return math.nan


def _stopped_after(log: TruthLog, w: np.ndarray) -> float:
    """From the line being cut to the true speed falling below 0.05 m/s."""
    if log.link_cut_s is None:
        return math.nan
    after = w & (log.t_s >= log.link_cut_s) & (np.abs(log.speed_mps) < 0.05)
    return float(log.t_s[after][0] - log.link_cut_s) if after.any() else math.nan


METRICS: dict[MetricKind, Callable[[TruthLog, np.ndarray], float]] = {
    MetricKind.TURNING_RADIUS: _turning_radius,
    MetricKind.MEAN_SPEED: _mean_speed,
    MetricKind.MAX_SPEED_ERROR: _max_speed_error,
    MetricKind.DISTANCE: _distance,
    MetricKind.ENCODER_ERROR: _encoder_error,
    MetricKind.HEADING_CHANGE: _heading_change,
    MetricKind.DISPLACEMENT: _displacement,
    MetricKind.BALLS_COLLECTED: _balls_collected,
    MetricKind.BALLS_EJECTED: _balls_ejected,
    MetricKind.WATCHDOG_TRIP_AFTER: _watchdog_trip_after,
    MetricKind.STOPPED_AFTER: _stopped_after,
}


def compute_metrics(metrics: tuple[MetricConfig, ...], log: TruthLog) -> dict[str, float]:
    """Each metric's value over its window (NaN when the window holds no samples)."""
    return {m.name: METRICS[m.kind](log, _window(log, m)) for m in metrics}


@dataclass(frozen=True, slots=True, kw_only=True)
class Verdict:
    """One criterion, judged."""

    criterion: Criterion
    value: float
    passed: bool


def judge(criteria: tuple[Criterion, ...], values: dict[str, float]) -> tuple[Verdict, ...]:
    """Judge each criterion; a NaN value fails."""
    return tuple(
        Verdict(
            criterion=c,
            value=values[c.metric],
            passed=math.isfinite(values[c.metric]) and c.op.holds(values[c.metric], c.threshold),
        )
        for c in criteria
    )
