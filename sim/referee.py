"""The referee: records ground truth during a run and computes the scenario's metrics from it.

Metrics are pure functions of the truth log over a time window; each kind is documented in
docs/scenarios.md. Truth never reaches the stack: only the runner feeds this module.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ballbot.geometry import ballbot_robot
from ballbot.hal.messages import PoseEstimate
from ballbot.mission.driver import Tracking
from ballbot.scenario import Criterion, MetricConfig, MetricKind
from sim.contacts import ContactEpisode
from sim.match_metrics import MATCH_METRICS, MatchLog
from sim.obstacle_metrics import OBSTACLE_METRICS, ObstacleLog, obstacle_log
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
        estimates: per stack estimator ("mcl", "odometry"), (N, 3) poses, NaN where it had none.
        localized: per estimator, (N,) whether it said it was localized.
        link: the serial link's counters at the end (None without a serial link).
        tracking_id: (N,) the stack's path in force at each sample (``Tracking.path_id``; -1:
            none).
        tracking_arrived: (N,) whether the stack said it had arrived.
        paths: ``path_id`` -> the last ``Tracking`` the stack gave for that path.
        obstacles: the players at each sample and what the car touched (obstacle_metrics).
        match: the live windows, the ball boy's poses, what its mission said (match_metrics).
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
    estimates: dict[str, np.ndarray] = field(default_factory=dict)
    localized: dict[str, np.ndarray] = field(default_factory=dict)
    link: dict[str, Any] | None = None
    tracking_id: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    tracking_arrived: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    paths: dict[int, Tracking] = field(default_factory=dict)
    obstacles: ObstacleLog = field(default_factory=ObstacleLog)
    match: MatchLog = field(default_factory=MatchLog)


class TruthRecorder:
    """Accumulates truth samples; ``log()`` turns them into arrays."""

    def __init__(self, n_balls: int) -> None:
        self._n_balls = n_balls
        self._rows: list[tuple[Truth, float, float]] = []
        self._estimates: list[dict[str, PoseEstimate]] = []
        self._tracking: list[tuple[int, bool]] = []
        self._paths: dict[int, Tracking] = {}

    def record(
        self,
        truth: Truth,
        *,
        commanded_speed_mps: float,
        encoder_distance_m: float,
        estimates: dict[str, PoseEstimate] | None = None,
        tracking: Tracking | None = None,
    ) -> None:
        """Add one sample, with what the stack's estimators said and the path it followed."""
        self._rows.append((truth, commanded_speed_mps, encoder_distance_m))
        self._estimates.append(estimates or {})
        if tracking is None:
            self._tracking.append((-1, False))
        else:
            self._tracking.append((tracking.path_id, tracking.arrived))
            self._paths[tracking.path_id] = tracking

    def log(
        self,
        *,
        watchdog_trips: tuple[tuple[float, float], ...] = (),
        link_cut_s: float | None = None,
        link: dict[str, Any] | None = None,
        player_radius_m: tuple[float, ...] = (),
        contacts: tuple[ContactEpisode, ...] = (),
    ) -> TruthLog:
        """The samples so far as arrays, with the run's firmware events and contacts."""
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
            link=link,
            estimates={name: self._poses(name) for name in self._names()},
            localized={
                name: np.array(
                    [bool(e[name].localized) if name in e else False for e in self._estimates]
                )
                for name in self._names()
            },
            tracking_id=np.array([row[0] for row in self._tracking], dtype=int),
            tracking_arrived=np.array([row[1] for row in self._tracking], dtype=bool),
            paths=dict(self._paths),
            obstacles=obstacle_log(truths, player_radius_m, contacts),
        )

    def _names(self) -> list[str]:
        return sorted({name for row in self._estimates for name in row})

    def _poses(self, name: str) -> np.ndarray:
        poses = np.full((len(self._estimates), 3), np.nan)
        for i, row in enumerate(self._estimates):
            estimate = row.get(name)
            if estimate is not None and estimate.pose is not None:
                poses[i] = estimate.pose
        return poses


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


WHEELBASE_M = ballbot_robot().wheelbase_m
INTAKE_X_M = ballbot_robot().intake_x_m  # where a ball goto puts the ball, ahead of the rear axle
MIN_TURN_FOR_RADIUS_RAD = math.pi / 2.0  # less of a circle than this is no circle to fit


def _turning_radius(log: TruthLog, w: np.ndarray) -> float:
    """The circle through the track; null unless the car turned a quarter circle in it."""
    heading = np.unwrap(log.pose[w, 2])
    if heading.size < 3 or np.ptp(heading) < MIN_TURN_FOR_RADIUS_RAD:
        return math.nan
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
    if not w.any():
        return math.nan  # no sample in the window: nothing was measured, not 0 m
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


def _errors(log: TruthLog, w: np.ndarray, metric: MetricConfig) -> tuple[np.ndarray, np.ndarray]:
    """Position and heading errors (NaN where the estimator had no pose) over the window."""
    estimate = log.estimates.get(metric.estimator)
    if estimate is None:
        n = int(w.sum())
        return np.full(n, np.nan), np.full(n, np.nan)
    truth, guess = log.pose[w], estimate[w]
    position = np.hypot(*(guess[:, :2] - truth[:, :2]).T)
    heading = np.abs((guess[:, 2] - truth[:, 2] + math.pi) % (2 * math.pi) - math.pi)
    if metric.up_to_symmetry:
        twin = np.column_stack([-truth[:, 0], -truth[:, 1], truth[:, 2] + math.pi])
        twin_position = np.hypot(*(guess[:, :2] - twin[:, :2]).T)
        twin_heading = np.abs((guess[:, 2] - twin[:, 2] + math.pi) % (2 * math.pi) - math.pi)
        use_twin = twin_position < position
        position = np.where(use_twin, twin_position, position)
        heading = np.where(use_twin, twin_heading, heading)
    return position, heading


def _position_rms(log: TruthLog, w: np.ndarray, metric: MetricConfig) -> float:
    """RMS position error over the window; a sample with no estimate counts as NaN."""
    position, _ = _errors(log, w, metric)
    return float(np.sqrt(np.mean(position**2))) if position.size else math.nan


def _heading_rms(log: TruthLog, w: np.ndarray, metric: MetricConfig) -> float:
    """RMS heading error (degrees) over the window."""
    _, heading = _errors(log, w, metric)
    return float(np.degrees(np.sqrt(np.mean(heading**2)))) if heading.size else math.nan


def _time_to_localize(log: TruthLog, w: np.ndarray, metric: MetricConfig) -> float:
    """From the window's start until the estimate is within tolerance, to stay so for hold_s.

    (Or to the window's end, if that comes first.) NaN if it never is.
    """
    position, heading = _errors(log, w, metric)
    times = log.t_s[w]
    good = (position <= metric.tolerance_m) & (heading <= metric.tolerance_rad)
    bad_before = np.concatenate([[0], np.cumsum(~good)])  # bad samples before index i
    until = np.searchsorted(times, times + metric.hold_s, side="right")
    held = good & (bad_before[until] - bad_before[np.arange(len(times))] == 0)
    first = np.nonzero(held)[0]
    return float(times[first[0]] - times[0]) if first.size else math.nan


def _sample_s(log: TruthLog, w: np.ndarray) -> np.ndarray:
    """How long each sample of the window stands for (to the next sample; the last: the median)."""
    times = log.t_s[w]
    if times.size < 2:
        return np.full(times.size, 0.0)
    dt = np.diff(times)
    return np.append(dt, np.median(dt))


def _false_confidence(log: TruthLog, w: np.ndarray, metric: MetricConfig) -> float:
    """Seconds the estimator said it was localized while off by more than the tolerance."""
    position, heading = _errors(log, w, metric)
    said = log.localized.get(metric.estimator)
    if said is None or not w.any():
        return math.nan
    wrong = ~((position <= metric.tolerance_m) & (heading <= metric.tolerance_rad))
    return float(np.sum(_sample_s(log, w)[said[w] & wrong]))


def _localized_fraction(log: TruthLog, w: np.ndarray, metric: MetricConfig) -> float:
    """Share of the window's samples in which the estimator said it was localized."""
    said = log.localized.get(metric.estimator)
    if said is None or not w.any():
        return math.nan
    return float(np.mean(said[w]))


def _link_counter(log: TruthLog, w: np.ndarray, metric: MetricConfig) -> float:
    """A serial-link counter at the end of the run (NaN without a serial link)."""
    if log.link is None or metric.counter not in log.link:
        return math.nan
    return float(log.link[metric.counter])


def _cross_track(log: TruthLog, w: np.ndarray) -> np.ndarray:
    """The true tracked point's distance to the stack's path at each sample it drove one.

    Going forwards the true front axle against the path's front-axle trace; reversing, the true
    rear axle against the rear axle's path (each against the path's parts driven that way).
    Samples with no path, standing still (under 0.05 m/s), or after arrival are left out.
    """
    ids = log.tracking_id
    driving = w & (ids >= 0) & (np.abs(log.speed_mps) >= 0.05) & ~log.tracking_arrived
    errors = []
    for path_id in np.unique(ids[driving]):
        tracking = log.paths[int(path_id)]
        rows = driving & (ids == path_id)
        pose = log.pose[rows]
        forward = log.speed_mps[rows] > 0.0
        front = pose[:, :2] + WHEELBASE_M * np.column_stack(
            [np.cos(pose[:, 2]), np.sin(pose[:, 2])]
        )
        point = np.where(forward[:, None], front, pose[:, :2])
        for ahead, trace in ((True, tracking.front), (False, tracking.poses[:, :2])):
            use = forward == ahead
            steps = tracking.reverse[:-1] != ahead
            if use.any() and steps.any():
                errors.append(_to_polyline(point[use], trace, steps))
            elif use.any():
                errors.append(_to_polyline(point[use], trace, np.ones(len(trace) - 1, dtype=bool)))
    return np.concatenate(errors) if errors else np.zeros(0)


def _to_polyline(points: np.ndarray, vertices: np.ndarray, steps: np.ndarray) -> np.ndarray:
    """(M,) distance from each point to the polyline's segments chosen by ``steps`` (K - 1,)."""
    a, b = vertices[:-1][steps], vertices[1:][steps]
    d = b - a
    length2 = np.maximum(np.einsum("ij,ij->i", d, d), 1e-12)
    out = np.empty(len(points))
    for start in range(0, len(points), 256):  # (256, K) at a time
        p = points[start : start + 256, None, :]
        t = np.clip(np.einsum("mki,ki->mk", p - a, d) / length2, 0.0, 1.0)
        gap = p - (a + t[..., None] * d)
        out[start : start + 256] = np.sqrt(np.min(np.einsum("mki,mki->mk", gap, gap), axis=1))
    return out


def _cross_track_mean(log: TruthLog, w: np.ndarray) -> float:
    errors = _cross_track(log, w)
    return float(np.mean(errors)) if errors.size else math.nan


def _cross_track_max(log: TruthLog, w: np.ndarray) -> float:
    errors = _cross_track(log, w)
    return float(np.max(errors)) if errors.size else math.nan


def _goal_errors(log: TruthLog, w: np.ndarray) -> tuple[float, float]:
    """The true rear axle against the goal of the last path, at the window's end.

    A ball's goal is where the true ball puts it: the pose, at the goal's heading, with the ball
    (the one nearest where the stack aimed, where it lay at the start) in the rollers' pinch.
    """
    end = _last(w & (log.tracking_id >= 0))
    if end < 0:
        return math.nan, math.nan
    tracking = log.paths[int(log.tracking_id[end])]
    goal = tracking.goal_pose.copy()
    if tracking.ball_m is not None and log.balls_m.shape[1]:
        balls = log.balls_m[0][:, :2]
        ball = balls[int(np.argmin(np.hypot(*(balls - tracking.ball_m).T)))]
        goal[:2] = ball - INTAKE_X_M * np.array([math.cos(goal[2]), math.sin(goal[2])])
    last = _last(w)
    pose = log.pose[last]
    heading = abs((pose[2] - goal[2] + math.pi) % (2 * math.pi) - math.pi)
    return float(np.hypot(*(pose[:2] - goal[:2]))), float(heading)


def _goal_position_error(log: TruthLog, w: np.ndarray) -> float:
    return _goal_errors(log, w)[0]


def _goal_heading_error(log: TruthLog, w: np.ndarray) -> float:
    return _goal_errors(log, w)[1]


def _arrived(log: TruthLog, w: np.ndarray) -> float:
    """1 if the stack said it had arrived by the window's end, else 0."""
    end = _last(w)
    return float(log.tracking_arrived[end]) if end >= 0 else math.nan


# The kinds that read their MetricConfig too (estimator, counter, the window's own times).
ESTIMATE_METRICS: dict[MetricKind, Callable[[TruthLog, np.ndarray, MetricConfig], float]] = {
    MetricKind.POSITION_RMS: _position_rms,
    MetricKind.HEADING_RMS: _heading_rms,
    MetricKind.TIME_TO_LOCALIZE: _time_to_localize,
    MetricKind.FALSE_CONFIDENCE: _false_confidence,
    MetricKind.LOCALIZED_FRACTION: _localized_fraction,
    MetricKind.LINK_COUNTER: _link_counter,
    **OBSTACLE_METRICS,
    **MATCH_METRICS,
}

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
    MetricKind.CROSS_TRACK_MEAN: _cross_track_mean,
    MetricKind.CROSS_TRACK_MAX: _cross_track_max,
    MetricKind.GOAL_POSITION_ERROR: _goal_position_error,
    MetricKind.GOAL_HEADING_ERROR: _goal_heading_error,
    MetricKind.ARRIVED: _arrived,
}


def compute_metrics(metrics: tuple[MetricConfig, ...], log: TruthLog) -> dict[str, float]:
    """Each metric's value over its window (NaN when the window holds no samples)."""
    return {
        m.name: (
            ESTIMATE_METRICS[m.kind](log, _window(log, m), m)
            if m.kind in ESTIMATE_METRICS
            else METRICS[m.kind](log, _window(log, m))
        )
        for m in metrics
    }


@dataclass(frozen=True, slots=True, kw_only=True)
class Verdict:
    """One criterion, judged."""

    criterion: Criterion
    value: float
    bound: float  # what it was compared with (the threshold, or factor x the other metric)
    passed: bool


def judge(criteria: tuple[Criterion, ...], values: dict[str, float]) -> tuple[Verdict, ...]:
    """Judge each criterion; a NaN value (or a NaN metric compared with) fails.

    Unless the criterion says a missing value passes: then a NaN metric passes (a NaN bound
    still fails: there is nothing to compare a value with). An infinite value is compared as
    it is (a ``min_player_distance_m`` with no players is more than any threshold).
    """
    verdicts = []
    for c in criteria:
        value, bound = values[c.metric], c.bound(values)
        if math.isnan(value) and c.missing_passes:
            passed = True
        else:
            passed = not (math.isnan(value) or math.isnan(bound)) and c.op.holds(value, bound)
        verdicts.append(Verdict(criterion=c, value=value, bound=bound, passed=passed))
    return tuple(verdicts)
