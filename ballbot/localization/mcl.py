"""Monte Carlo localization on court lines (paper §IV-B), with the paper's open problem closed.

The filter: particles moved by the odometry motion model, re-weighted by Fig. 5's line
likelihood, resampled (systematic) only when the effective sample size falls below a fraction
of N, so a bimodal posterior is not collapsed by resampling noise while the evidence cannot yet
tell its modes apart (the paper's "resample less frequently").

Recovery (the paper's "global initialization failures"), two mechanisms:

- augmented MCL (Thrun et al., Probabilistic Robotics 8.3.5): short- and long-term averages of
  how well the particles explain the lines (each particle's w1 + w2 over the best it could be,
  2^J + 1 for J detected lines); when the short-term one falls below the long-term one the
  particles have lost the robot and a share 1 - w_fast / (r w_slow) (capped; r = 0.5 leaves a
  dead band for false detections that come and go) is replaced;
- the replacements are drawn from the observation (sensor resetting, Lenser and Veloso 2000,
  the proposal of Mixture MCL, Thrun et al. 2001): a detected line back-projected onto the
  ground is laid on a random court line, either way round, at a random place along it: a pose
  that explains that line. Most are wrong and die; the right ones are there to be found. Most
  are placed near the last confident pose (a slip or a knock moves the robot metres, not across
  the court), the rest anywhere.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ballbot.hal.calibration import CameraIntrinsics
from ballbot.localization.court_model import CourtModel, wrap_angle
from ballbot.localization.estimate import Mode, ModeParams, find_modes
from ballbot.localization.motion import MotionNoise, sample_motion
from ballbot.localization.observation import ObservationParams, line_likelihood
from ballbot.localization.resampling import effective_sample_size, systematic_resample
from ballbot.perception.camera import backproject_to_plane


@dataclass(frozen=True, slots=True, kw_only=True)
class MclParams:
    """Tuning of the filter.

    Attributes:
        motion: odometry noise.
        observation: line likelihood.
        modes: clustering for the estimate.
        resample_below: resample when the effective sample size falls below this share of N.
        alpha_slow: long-term average's rate (per update with lines).
        alpha_fast: short-term average's rate.
        max_injection: largest share of particles replaced at one resampling.
        injection_ratio: replace only once the short-term average falls below this share of
            the long-term one (a dead band: false detections come and go).
        reset_radius_m: replacements near the last confident pose fall within this distance.
        local_share: share of the replacements placed near it (when there is one).
        max_line_range_m: detected lines farther than this on the ground seed no replacements.
        roughen_m: position jitter added after resampling (against depletion).
        roughen_rad: heading jitter.
        localize_weight: the dominant mode must hold this share of the weight ...
        localize_std_m: ... and be this tight (position) ...
        localize_std_rad: ... and heading, to become localized;
        lose_weight: localized is lost below this share ...
        lose_std_m: ... or above this spread.
    """

    motion: MotionNoise = MotionNoise()
    observation: ObservationParams = ObservationParams()
    modes: ModeParams = ModeParams()
    resample_below: float = 0.5
    alpha_slow: float = 0.02
    alpha_fast: float = 0.25
    max_injection: float = 0.1
    injection_ratio: float = 0.5
    reset_radius_m: float = 6.0
    local_share: float = 0.7
    max_line_range_m: float = 5.0
    roughen_m: float = 0.01
    roughen_rad: float = 0.004
    localize_weight: float = 0.6
    localize_std_m: float = 0.3
    localize_std_rad: float = math.radians(10.0)
    lose_weight: float = 0.35
    lose_std_m: float = 0.75


@dataclass(frozen=True, slots=True, kw_only=True)
class Estimate:
    """What the filter believes.

    Attributes:
        pose: (3,) the dominant mode's pose, or None when no mode stands out.
        covariance: (3, 3) its covariance, or None.
        modes: every mode, heaviest first.
        localized: the dominant mode is heavy and tight (with hysteresis).
        ess: effective sample size after the last update.
        injected: particles replaced at the last update.
    """

    pose: np.ndarray | None
    covariance: np.ndarray | None
    modes: tuple[Mode, ...]
    localized: bool
    ess: float
    injected: int = 0

    @property
    def n_modes(self) -> int:
        """How many modes hold a real share of the weight."""
        return len(self.modes)


@dataclass(slots=True)
class _Averages:
    slow: float | None = None
    fast: float | None = None


@dataclass
class MonteCarloLocalization:
    """The particle filter. Pure state and arithmetic; the caller brings events and images.

    Args:
        particles: (N, 3) the prior.
        model: the court's lines.
        rng: all randomness.
        params: tuning.
    """

    particles: np.ndarray
    model: CourtModel
    rng: np.random.Generator
    params: MclParams = MclParams()
    weights: np.ndarray = field(init=False)
    localized: bool = field(init=False, default=False)
    last_confident: np.ndarray | None = field(init=False, default=None)
    _averages: _Averages = field(init=False, default_factory=_Averages)
    _ess: float = field(init=False)
    _injected: int = field(init=False, default=0)
    _modes: list[Mode] | None = field(init=False, default=None)

    def __post_init__(self) -> None:
        self.particles = np.array(self.particles, dtype=float).reshape(-1, 3)
        self.particles[:, 2] = wrap_angle(self.particles[:, 2])
        n = len(self.particles)
        self.weights = np.full(n, 1.0 / n)
        self._ess = float(n)

    @property
    def n(self) -> int:
        """Number of particles."""
        return len(self.particles)

    def predict(self, distance_m: float, turn_rad: float) -> None:
        """Move every particle by the odometry since the last call."""
        self.particles = sample_motion(
            self.particles, distance_m, turn_rad, self.params.motion, self.rng
        )
        self._modes = None

    def update(
        self, detected: np.ndarray, T_robot_from_cam: np.ndarray, intrinsics: CameraIntrinsics
    ) -> None:
        """Re-weight by the lines detected in one image (pixel segments (J, 4)).

        Then resample if the weights have degenerated or the particles have lost the robot.
        """
        detected = np.asarray(detected, dtype=float).reshape(-1, 4)
        likelihood = line_likelihood(
            self.particles,
            detected,
            self.model,
            T_robot_from_cam,
            intrinsics,
            self.params.observation,
        )
        injection = 0.0
        if len(detected):
            quality = float(self.weights @ likelihood) / (2.0 ** len(detected) + 1.0)
            injection = self._track_quality(quality)
        weights = self.weights * likelihood
        total = weights.sum()
        self.weights = (
            weights / total if total > 0 and np.isfinite(total) else np.full(self.n, 1.0 / self.n)
        )
        self._ess = effective_sample_size(self.weights)
        self._injected = 0
        if self._ess < self.params.resample_below * self.n or injection > 0.0:
            proposals = self._proposals(
                int(round(injection * self.n)), detected, T_robot_from_cam, intrinsics
            )
            self._resample(proposals)
        self._update_localized()

    def estimate(self) -> Estimate:
        """The modes and the dominant one."""
        if self._modes is None:
            self._modes = find_modes(self.particles, self.weights, self.params.modes)
        modes = tuple(self._modes)
        best = modes[0] if modes else None
        return Estimate(
            pose=None if best is None else best.pose,
            covariance=None if best is None else best.covariance,
            modes=modes,
            localized=self.localized,
            ess=self._ess,
            injected=self._injected,
        )

    # --- internals ----------------------------------------------------------------------------

    def _track_quality(self, quality: float) -> float:
        """Update the slow and fast averages; return the share of particles to replace."""
        p, a = self.params, self._averages
        if a.slow is None:
            a.slow = a.fast = quality
            return 0.0
        a.slow += p.alpha_slow * (quality - a.slow)
        a.fast += p.alpha_fast * (quality - a.fast)
        if a.slow <= 0.0:
            return 0.0
        return float(np.clip(1.0 - a.fast / (p.injection_ratio * a.slow), 0.0, p.max_injection))

    def _resample(self, proposals: np.ndarray) -> None:
        keep = self.n - len(proposals)
        survivors = self.particles[systematic_resample(self.weights, self.rng, keep)]
        jitter = self.rng.standard_normal(survivors.shape) * np.array(
            [self.params.roughen_m, self.params.roughen_m, self.params.roughen_rad]
        )
        self.particles = np.vstack([survivors + jitter, proposals])
        self.particles[:, 2] = wrap_angle(self.particles[:, 2])
        self.weights = np.full(self.n, 1.0 / self.n)
        self._injected = len(proposals)

    def _proposals(
        self,
        count: int,
        detected: np.ndarray,
        T_robot_from_cam: np.ndarray,
        intrinsics: CameraIntrinsics,
    ) -> np.ndarray:
        """``count`` poses each explaining one detected line (see the module docstring)."""
        if count <= 0 or len(detected) == 0:
            return np.zeros((0, 3))
        ends = detected.reshape(-1, 2)
        ground, hit = backproject_to_plane(ends, T_robot_from_cam, intrinsics, 0.0)
        ground = ground[:, :2].reshape(-1, 2, 2)
        hit = hit.reshape(-1, 2).all(axis=1)
        camera = T_robot_from_cam[:2, 3]
        far = np.linalg.norm(ground.mean(axis=1) - camera, axis=1) > self.params.max_line_range_m
        usable = hit & ~far & (np.linalg.norm(ground[:, 1] - ground[:, 0], axis=1) > 0.2)
        if not usable.any():
            return np.zeros((0, 3))
        lines = ground[usable]
        lengths = np.linalg.norm(lines[:, 1] - lines[:, 0], axis=1)
        local = self.last_confident is not None
        draws = count * (8 if local else 1)
        j = self.rng.choice(len(lines), size=draws, p=lengths / lengths.sum())
        k = self.rng.integers(0, len(self.model.segments_m), size=draws)
        flip = self.rng.integers(0, 2, size=draws)
        seen_dir = lines[j, 1] - lines[j, 0]
        court_dir = self.model.directions[k]
        heading = (
            np.arctan2(court_dir[:, 1], court_dir[:, 0])
            + math.pi * flip
            - np.arctan2(seen_dir[:, 1], seen_dir[:, 0])
        )
        u = self.rng.random(draws)
        a, b = self.model.segments_m[k, 0], self.model.segments_m[k, 1]
        on_court = a + u[:, None] * (b - a)
        mid = lines[j].mean(axis=1)
        cos, sin = np.cos(heading), np.sin(heading)
        position = on_court - np.column_stack(
            [cos * mid[:, 0] - sin * mid[:, 1], sin * mid[:, 0] + cos * mid[:, 1]]
        )
        poses = np.column_stack([position, wrap_angle(heading)])
        if not local:
            return poses
        near = (
            np.linalg.norm(poses[:, :2] - self.last_confident[:2], axis=1)
            <= self.params.reset_radius_m
        )
        n_local = min(int(round(self.params.local_share * count)), int(near.sum()))
        # The local ones first, then the others, then more local ones if the others run out.
        ordered = np.vstack([poses[near][:n_local], poses[~near], poses[near][n_local:]])
        return ordered[:count]

    def _update_localized(self) -> None:
        p = self.params
        self._modes = find_modes(self.particles, self.weights, p.modes)
        best = self._modes[0] if self._modes else None
        if self.localized:
            if best is None or best.weight < p.lose_weight or best.position_std_m > p.lose_std_m:
                self.localized = False
        elif (
            best is not None
            and best.weight >= p.localize_weight
            and best.position_std_m <= p.localize_std_m
            and best.heading_std_rad <= p.localize_std_rad
        ):
            self.localized = True
        if self.localized and best is not None:
            self.last_confident = best.pose.copy()
