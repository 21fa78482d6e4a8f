"""Ball tracking on the court: one Kalman filter per ball, gated, confirmed, stationary-aware.

The paper's mean-shift detector trades false negatives for false positives, "which can be
improved by filtering the position of the ball between frames" (§VI-B). Each track is a
filterpy constant-velocity Kalman filter in the court frame. A measurement joins the track it
is statistically close to (Mahalanobis gate); a new track stays tentative until it has been
seen in ``confirm_hits`` of its first ``confirm_window`` frames, so a one-frame false positive
never becomes a target; a track not seen for ``lost_after_s`` is dropped. Between the two it
coasts: kept, so the ball regains its track (and id) when it shows again, but not offered as a
target after ``report_unseen_s``, since its position is then a guess (a flicker confirmed in
three quick frames would otherwise wander off on its noisy velocity for the rest of the time).

A confirmed track whose speed stays below ``stationary_speed_mps`` for ``stationary_after_s``
is stationary: the mission's dead ball. Speed here is measured over that window (how far the
filtered position moved), which is steadier than the filter's velocity state for a ball that
sits still under noisy measurements.
"""

from __future__ import annotations

import collections
import itertools
import math
from dataclasses import dataclass, field

import numpy as np

import ballbot.products as pr
import ballbot.transcendental as tm
from ballbot.perception.cv_kalman import KalmanFilter, cv_filter, cv_predict
from ballbot.perception.stereo import BallPosition

CHI2_2DOF_99 = 9.21


@dataclass(frozen=True, slots=True, kw_only=True)
class TrackerParams:
    """Tuning of the tracker.

    Attributes:
        accel_std_mps2: white-acceleration process noise (a rolling, bouncing ball).
        gate: squared Mahalanobis distance for a measurement to join a track.
        confirm_hits: hits within ``confirm_window`` frames that confirm a track.
        confirm_window: frames over which a new track must prove itself.
        lost_after_s: a track unseen this long is dropped.
        report_unseen_s: a confirmed track unseen this long is no target until seen again.
        stationary_speed_mps: a ball that moved less than this speed ...
        stationary_after_s: ... over this window is stationary (dead).
        initial_speed_std_mps: velocity uncertainty of a new track.
        noise_sigmas: a stationary track may spread this many times its measurements' standard
            deviation more (far balls are ranged to tens of centimetres; 0: no allowance).
    """

    accel_std_mps2: float = 3.0
    gate: float = CHI2_2DOF_99
    confirm_hits: int = 3
    confirm_window: int = 5
    lost_after_s: float = 0.7
    report_unseen_s: float = 0.2
    stationary_speed_mps: float = 0.1
    stationary_after_s: float = 1.0
    initial_speed_std_mps: float = 3.0
    noise_sigmas: float = 0.0


@dataclass(slots=True)
class Track:
    """One ball as tracked."""

    track_id: int
    kf: KalmanFilter
    born_s: float
    last_seen_s: float
    frames: int = 1
    hits: int = 1
    confirmed: bool = False
    history: list[bool] = field(default_factory=lambda: [True])
    recent: collections.deque = field(default_factory=collections.deque)  # (t_s, (2,) xy)
    noise_m: float = 0.0  # its measurements' standard deviation, smoothed

    @property
    def position_m(self) -> np.ndarray:
        """(2,) estimated x_m, y_m."""
        return self.kf.x[:2, 0].copy()

    @property
    def velocity_mps(self) -> np.ndarray:
        """(2,) estimated velocity."""
        return self.kf.x[2:, 0].copy()

    @property
    def speed_mps(self) -> float:
        """Estimated speed."""
        return float(tm.hypot(*self.velocity_mps))

    def is_stationary(self, now_s: float, params: TrackerParams) -> bool:
        """Confirmed, seen lately over the whole window, and moved less than slow x window."""
        if not self.confirmed or len(self.recent) < 2:
            return False
        if now_s - self.last_seen_s > params.lost_after_s:
            return False
        if self.recent[-1][0] - self.recent[0][0] < 0.9 * params.stationary_after_s:
            return False
        points = np.array([p for _, p in self.recent])
        spread = 2.0 * float(np.max(pr.norm_rows(points - points.mean(axis=0))))
        allowance = params.noise_sigmas * self.noise_m
        return spread <= params.stationary_speed_mps * params.stationary_after_s + allowance


class BallTracker:
    """Tracks balls from per-frame positions. Call ``update`` once per frame, in time order."""

    def __init__(self, params: TrackerParams = TrackerParams()) -> None:
        self.params = params
        self.tracks: list[Track] = []
        self._ids = itertools.count(1)
        self._last_s: float | None = None

    def confirmed(self) -> list[Track]:
        """Confirmed tracks, seen lately or coasting."""
        return [t for t in self.tracks if t.confirmed]

    def targets(self, now_s: float) -> list[Track]:
        """Confirmed tracks seen within ``report_unseen_s`` of ``now_s``."""
        limit = self.params.report_unseen_s
        return [t for t in self.tracks if t.confirmed and now_s - t.last_seen_s <= limit]

    def stationary(self, now_s: float) -> list[Track]:
        """Confirmed tracks of balls at rest."""
        return [t for t in self.tracks if t.is_stationary(now_s, self.params)]

    def update(self, t_s: float, measurements: list[BallPosition]) -> list[Track]:
        """Predict to ``t_s``, associate, update, create and prune; returns the targets."""
        dt = 0.0 if self._last_s is None else max(0.0, t_s - self._last_s)
        self._last_s = t_s
        for track in self.tracks:
            self._predict(track, dt)
        unmatched = self._associate(measurements, t_s)
        for measurement in unmatched:
            self.tracks.append(self._new_track(measurement, t_s))
        self._prune(t_s)
        return self.targets(t_s)

    def _predict(self, track: Track, dt: float) -> None:
        cv_predict(track.kf, dt, self.params.accel_std_mps2)
        track.frames += 1
        track.history.append(False)

    def _associate(self, measurements: list[BallPosition], t_s: float) -> list[BallPosition]:
        """Greedy nearest-first assignment inside the gate; returns what matched no track."""
        costs = []
        for i, m in enumerate(measurements):
            for j, track in enumerate(self.tracks):
                innovation = m.position_m[:2] - track.position_m
                s = track.kf.P[:2, :2] + m.covariance_m2
                d2 = pr.dot_rows(innovation, pr.solve_2x2(s, innovation))
                if d2 <= self.params.gate:
                    costs.append((d2, i, j))
        used_m, used_t = set(), set()
        for _, i, j in sorted(costs):
            if i in used_m or j in used_t:
                continue
            used_m.add(i)
            used_t.add(j)
            self._correct(self.tracks[j], measurements[i], t_s)
        return [m for i, m in enumerate(measurements) if i not in used_m]

    def _correct(self, track: Track, measurement: BallPosition, t_s: float) -> None:
        track.kf.update(measurement.position_m[:2].reshape(2, 1), R=measurement.covariance_m2)
        track.noise_m = 0.8 * track.noise_m + 0.2 * _sigma_m(measurement)
        track.last_seen_s = t_s
        track.hits += 1
        track.history[-1] = True
        window = track.history[: self.params.confirm_window]
        if not track.confirmed and sum(window) >= self.params.confirm_hits:
            track.confirmed = True
        track.recent.append((t_s, track.position_m))
        while t_s - track.recent[0][0] > self.params.stationary_after_s:
            track.recent.popleft()

    def _new_track(self, measurement: BallPosition, t_s: float) -> Track:
        kf = cv_filter(
            measurement.position_m, measurement.covariance_m2, self.params.initial_speed_std_mps
        )
        return Track(
            track_id=next(self._ids), kf=kf, born_s=t_s, last_seen_s=t_s,
            noise_m=_sigma_m(measurement),
        )  # fmt: skip

    def _prune(self, t_s: float) -> None:
        params = self.params
        keep = []
        for track in self.tracks:
            lost = t_s - track.last_seen_s > params.lost_after_s
            failed = (
                not track.confirmed
                and track.frames >= params.confirm_window
                and sum(track.history[: params.confirm_window]) < params.confirm_hits
            )
            if not (lost or failed):
                keep.append(track)
        self.tracks = keep


def _sigma_m(measurement: BallPosition) -> float:
    """A measurement's largest standard deviation (m)."""
    return math.sqrt(max(pr.largest_eigenvalue_2x2(measurement.covariance_m2), 0.0))
