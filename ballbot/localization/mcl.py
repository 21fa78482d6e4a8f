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
  ground is laid on every court line, either way round, at places every 25 cm along it; each
  such pose explains that line, and is scored by the whole observation and by how plausible
  its place is given the last confident pose (a Gaussian of ``reset_radius_m / 2``, floored
  at ``far_weight``: a slip or a knock moves the robot metres, not across the court, and
  without that prior the court's half-turn twin of the true pose would be as likely as the
  pose itself). Replacements are drawn in proportion to that score and take the place of the
  lightest particles.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ballbot.hal.calibration import CameraIntrinsics
from ballbot.localization.court_model import CourtModel, half_turn, wrap_angle
from ballbot.localization.estimate import Mode, ModeParams, find_modes
from ballbot.localization.motion import MotionNoise, sample_motion
from ballbot.localization.observation import (
    ObservationParams,
    line_likelihood,
    line_likelihood_terms,
)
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
        max_injection: largest share of particles replaced at one update.
        min_injection: share replaced at every update with lines, lost or not (Mixture MCL's
            constant mix of observation-driven samples; 0 once the start is known).
        injection_ratio: replace only once the short-term average falls below this share of
            the long-term one (a dead band: false detections come and go).
        reset_radius_m: replacements are plausible within about this of the last confident
            pose (a Gaussian of half this).
        reset_turn_rad: and within about this of its heading (a knock turns the robot, it
            rarely turns it round: the court's many local look-alikes facing the other way
            would otherwise be as good).
        far_weight: the least prior weight of a replacement, relative to a survivor.
        unexplained_below: a detected line is unexplained when the particles' weighted mean
            of its best match (max_k p_jk) is below this.
        check_after_updates: while tracking (localized ``trust_after_updates`` in a row), a
            detected line unexplained this many updates in a row makes the filter look for a
            better explanation among the observation's candidates ...
        better_by: ... and a candidate that explains the image this many times better than
            the particles do (Fig. 5 likelihood), at a plausible place (prior above
            ``far_weight``), brings in ``max_injection`` replacements.
        proposal_step_m: spacing of the candidate places along each court line.
        max_line_range_m: detected lines farther than this on the ground seed no replacements.
        roughen_m: position jitter added after resampling (against depletion).
        roughen_rad: heading jitter.
        localize_weight: the dominant mode must hold this share of the weight ...
        localize_std_m: ... and be this tight (position) ...
        localize_std_rad: ... and heading, to become localized;
        lose_weight: localized is lost below this share ...
        lose_std_m: ... or above this spread.
        trust_after_updates: the filter must have been localized this many updates in a row
            before its pose becomes the prior for replacements.
        keep_symmetry: keep the particle set symmetric under the court's half turn (for an
            unknown start, where nothing the lines show can ever break the symmetry: resampling
            noise would otherwise pick one twin at random and call it the answer).
    """

    motion: MotionNoise = MotionNoise()
    observation: ObservationParams = ObservationParams()
    modes: ModeParams = ModeParams()
    resample_below: float = 0.5
    alpha_slow: float = 0.02
    alpha_fast: float = 0.25
    max_injection: float = 0.1
    min_injection: float = 0.0
    injection_ratio: float = 0.5
    reset_radius_m: float = 6.0
    reset_turn_rad: float = math.radians(60.0)
    far_weight: float = 0.02
    unexplained_below: float = 0.3
    check_after_updates: int = 5
    better_by: float = 1.5
    proposal_step_m: float = 0.25
    max_line_range_m: float = 5.0
    roughen_m: float = 0.01
    roughen_rad: float = 0.004
    localize_weight: float = 0.6
    localize_std_m: float = 0.3
    localize_std_rad: float = math.radians(10.0)
    lose_weight: float = 0.35
    lose_std_m: float = 0.75
    trust_after_updates: int = 45
    keep_symmetry: bool = False


@dataclass(frozen=True, slots=True, kw_only=True)
class Estimate:
    """What the filter believes.

    Attributes:
        pose: (3,) the dominant mode's pose, or None when no mode stands out.
        covariance: (3, 3) its covariance, or None.
        modes: every mode, heaviest first.
        localized: the dominant mode is heavy and tight (with hysteresis); with
            ``keep_symmetry``, the dominant mode and its twin together.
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
        anchor: a pose known at the start (the corner start, the parking spot), the
            replacements' prior until the filter has a trusted fix of its own; None: anywhere.
    """

    particles: np.ndarray
    model: CourtModel
    rng: np.random.Generator
    params: MclParams = MclParams()
    anchor: np.ndarray | None = None
    weights: np.ndarray = field(init=False)
    localized: bool = field(init=False, default=False)
    last_confident: np.ndarray | None = field(init=False, default=None)
    _driven_m: float = field(init=False, default=0.0)  # since the last confident fix
    _localized_updates: int = field(init=False, default=0)
    _unexplained_updates: int = field(init=False, default=0)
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
        if self.anchor is not None:
            self.last_confident = np.array(self.anchor, dtype=float).reshape(3)

    @property
    def n(self) -> int:
        """Number of particles."""
        return len(self.particles)

    def predict(self, distance_m: float, turn_rad: float, gap_s: float = 0.0) -> None:
        """Move every particle by the odometry since the last call (``gap_s`` of it bridged)."""
        self.particles = sample_motion(
            self.particles, distance_m, turn_rad, self.params.motion, self.rng, gap_s
        )
        self._driven_m += abs(distance_m)
        self._modes = None

    def update(
        self,
        detected: np.ndarray,
        T_robot_from_cam: np.ndarray,
        intrinsics: CameraIntrinsics,
        occluders: np.ndarray | None = None,
    ) -> None:
        """Re-weight by the lines detected in one image (pixel segments (J, 4)).

        ``occluders``: (H, W) bool, what stands in front of the ground (None: nothing). Then
        resample if the weights have degenerated or the particles have lost the robot.
        """
        p = self.params
        detected = np.asarray(detected, dtype=float).reshape(-1, 4)
        likelihood, explained = line_likelihood_terms(
            self.particles,
            detected,
            self.model,
            T_robot_from_cam,
            intrinsics,
            p.observation,
            occluders,
        )
        explains = float(self.weights @ likelihood)  # how well the particles explain this image
        injection = 0.0
        if len(detected):
            injection = self._track_quality(explains / (2.0 ** len(detected) + 1.0))
        weights = self.weights * likelihood
        total = weights.sum()
        self.weights = (
            weights / total if total > 0 and np.isfinite(total) else np.full(self.n, 1.0 / self.n)
        )
        unexplained = bool(np.any(self.weights @ explained < p.unexplained_below))
        self._unexplained_updates = self._unexplained_updates + 1 if unexplained else 0
        self._ess = effective_sample_size(self.weights)
        if self._ess < p.resample_below * self.n:
            self._resample()
        candidates = None
        if len(detected):
            injection = max(injection, p.min_injection)
            tracking = self._localized_updates >= p.trust_after_updates
            if tracking and self._unexplained_updates >= p.check_after_updates:
                # Tracking, a line the particles keep failing to explain: is there a pose near
                # the last fix that explains the image clearly better (a kidnap the averages
                # missed)? (While the filter converges, that is the averages' business.)
                self._unexplained_updates = 0
                candidates, score, fit = self._scored_candidates(
                    detected, T_robot_from_cam, intrinsics
                )
                # Only a plausible place (near the last fix) counts: a look-alike across the
                # court is what the averages, not one unexplained line, must call for.
                plausible = score > p.far_weight * fit
                better = (fit >= p.better_by * explains) & plausible
                if better.any():
                    injection = max(injection, p.max_injection)
                    candidates, score = candidates[better], score[better]
        count = int(round(injection * self.n))
        proposals = np.zeros((0, 3))
        if count > 0:
            if candidates is None:
                candidates, score, _ = self._scored_candidates(
                    detected, T_robot_from_cam, intrinsics
                )
            proposals = self._draw(count, candidates, score)
        self._inject(proposals)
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

    def _resample(self) -> None:
        """Systematic resampling, roughened; with ``keep_symmetry`` half, and their twins."""
        if self.params.keep_symmetry:
            half = self.particles[systematic_resample(self.weights, self.rng, self.n // 2)]
            survivors = np.vstack([half, half_turn(half)])
            if len(survivors) < self.n:
                survivors = np.vstack([survivors, survivors[: self.n - len(survivors)]])
        else:
            survivors = self.particles[systematic_resample(self.weights, self.rng)]
        jitter = self.rng.standard_normal(survivors.shape) * np.array(
            [self.params.roughen_m, self.params.roughen_m, self.params.roughen_rad]
        )
        self.particles = survivors + jitter
        self.particles[:, 2] = wrap_angle(self.particles[:, 2])
        self.weights = np.full(self.n, 1.0 / self.n)

    def _inject(self, proposals: np.ndarray) -> None:
        """Replace the lightest particles with ``proposals`` (and, if symmetric, their twins).

        A replacement weighs what an average particle does, times its prior plausibility.
        """
        if self.params.keep_symmetry and len(proposals):
            half = proposals[: max(1, len(proposals) // 2)]
            proposals = np.vstack([half, half_turn(half)])
        self._injected = len(proposals)
        if not len(proposals):
            return
        lightest = np.argpartition(self.weights, len(proposals) - 1)[: len(proposals)]
        self.particles[lightest] = proposals
        self.weights[lightest] = self._prior_weight(proposals) / self.n
        self.weights /= self.weights.sum()

    def _prior_weight(self, poses: np.ndarray) -> np.ndarray:
        """How plausible each replacement's place is, given the last confident pose (0-1].

        The spread grows by the distance driven since that fix: the longer ago, the less
        it says.
        """
        if self.last_confident is None or len(poses) == 0:
            return np.ones(len(poses))
        sigma = 0.5 * self.params.reset_radius_m + self._driven_m
        d2 = np.sum((poses[:, :2] - self.last_confident[:2]) ** 2, axis=1)
        turn = wrap_angle(poses[:, 2] - self.last_confident[2])
        exponent = 0.5 * d2 / sigma**2 + 0.5 * (turn / self.params.reset_turn_rad) ** 2
        return np.maximum(np.exp(-exponent), self.params.far_weight)

    def _scored_candidates(
        self, detected: np.ndarray, T_robot_from_cam: np.ndarray, intrinsics: CameraIntrinsics
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Candidate poses from the observation (see ``_candidates``), each scored.

        Returns:
            (candidates (C, 3), score (C,): Fig. 5 likelihood times prior plausibility,
            fit (C,): the likelihood alone).
        """
        candidates = self._candidates(detected, T_robot_from_cam, intrinsics)
        if len(candidates) == 0:
            return candidates, np.zeros(0), np.zeros(0)
        fit = line_likelihood(
            candidates, detected, self.model, T_robot_from_cam, intrinsics, self.params.observation
        )
        return candidates, fit * self._prior_weight(candidates), fit

    def _draw(self, count: int, candidates: np.ndarray, score: np.ndarray) -> np.ndarray:
        """``count`` proposals drawn in proportion to ``score``, with a little jitter."""
        if count <= 0 or len(candidates) == 0 or not score.sum() > 0:
            return np.zeros((0, 3))
        picks = self.rng.choice(len(candidates), size=count, p=score / score.sum())
        jitter = self.rng.standard_normal((count, 3)) * np.array(
            [0.5 * self.params.proposal_step_m, 0.5 * self.params.proposal_step_m, 0.01]
        )
        poses = candidates[picks] + jitter
        poses[:, 2] = wrap_angle(poses[:, 2])
        return poses

    def _candidates(
        self, detected: np.ndarray, T_robot_from_cam: np.ndarray, intrinsics: CameraIntrinsics
    ) -> np.ndarray:
        """(C, 3) poses each of which lays a detected line exactly on a court line."""
        ends = detected.reshape(-1, 2)
        ground, hit = backproject_to_plane(ends, T_robot_from_cam, intrinsics, 0.0)
        ground = ground[:, :2].reshape(-1, 2, 2)
        hit = hit.reshape(-1, 2).all(axis=1)
        camera = T_robot_from_cam[:2, 3]
        lengths = np.linalg.norm(ground[:, 1] - ground[:, 0], axis=1)
        near = np.linalg.norm(ground.mean(axis=1) - camera, axis=1) <= self.params.max_line_range_m
        usable = np.nonzero(hit & near & (np.nan_to_num(lengths) > 0.3))[0]
        if not len(usable):
            return np.zeros((0, 3))
        usable = usable[np.argsort(-lengths[usable])][:3]
        # Places along every court line, and the line's direction there.
        step = self.params.proposal_step_m
        places, directions = [], []
        for (a, b), direction in zip(self.model.segments_m, self.model.directions, strict=True):
            n = max(1, int(np.linalg.norm(b - a) / step))
            u = (np.arange(n) + 0.5) / n
            places.append(a + u[:, None] * (b - a))
            directions.append(np.repeat(direction[None], n, axis=0))
        places, directions = np.vstack(places), np.vstack(directions)
        court_angle = np.arctan2(directions[:, 1], directions[:, 0])
        out = []
        for j in usable:
            seen = ground[j, 1] - ground[j, 0]
            mid = ground[j].mean(axis=0)
            for flip in (0.0, math.pi):
                heading = court_angle + flip - math.atan2(seen[1], seen[0])
                cos, sin = np.cos(heading), np.sin(heading)
                position = places - np.column_stack(
                    [cos * mid[0] - sin * mid[1], sin * mid[0] + cos * mid[1]]
                )
                out.append(np.column_stack([position, wrap_angle(heading)]))
        return np.vstack(out)

    def _update_localized(self) -> None:
        p = self.params
        self._modes = find_modes(self.particles, self.weights, p.modes)
        best = self._modes[0] if self._modes else None
        weight = 0.0 if best is None else best.weight
        if best is not None and p.keep_symmetry:
            twin = half_turn(best.pose)
            weight += sum(
                m.weight for m in self._modes[1:] if np.linalg.norm(m.pose[:2] - twin[:2]) < 1.0
            )
        lost = self._averages.fast is not None and self._averages.fast < (
            p.injection_ratio * self._averages.slow
        )
        if self.localized:
            if lost or best is None or weight < p.lose_weight or best.position_std_m > p.lose_std_m:
                self.localized = False
        elif (
            best is not None
            and weight >= p.localize_weight
            and best.position_std_m <= p.localize_std_m
            and best.heading_std_rad <= p.localize_std_rad
        ):
            self.localized = True
        # A fix is trusted once the filter has been localized for a while (a look-alike place
        # can win for a few frames) and while the lines are explained as well as usual.
        self._localized_updates = self._localized_updates + 1 if self.localized else 0
        explained = self._averages.fast is None or self._averages.fast >= 0.8 * self._averages.slow
        trusted = self._localized_updates >= p.trust_after_updates
        if trusted and best is not None and explained:
            self.last_confident = best.pose.copy()
            self._driven_m = 0.0
