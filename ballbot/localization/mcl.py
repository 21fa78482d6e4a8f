"""Monte Carlo localization on court lines (paper §IV-B), with the paper's open problem closed.

The filter: particles moved by the odometry motion model, re-weighted by Fig. 5's line
likelihood (and by the net's band while searching, ``net_band``; as an option by its mesh,
``net_view``), resampled (systematic) only when the effective sample size falls below a
fraction of N, so a bimodal posterior is not collapsed while the evidence cannot yet tell its
modes apart.

Recovery: augmented MCL (Thrun et al., Probabilistic Robotics 8.3.5): when the short-term
average of how well the particles explain the lines falls below half the long-term one, a share
of the particles is replaced, drawn from the observation (sensor resetting, Lenser and Veloso
2000; Mixture MCL's proposal): a detected line laid on every court line, either way round,
every 25 cm along it, scored by the whole image and by how plausible the place is given the
last confident pose (a Gaussian floored at ``far_weight``) and, while lost, the modes.

Honest confidence (``confidence.py``): ``localized`` also needs the images to agree with the
reported pose over the last second, and a lost fix must be earned again; a new answer is
claimed only once it leads every other place the lines allow over the last seconds' views
(``rivals.py``), and a place that has fitted clearly better since some view while tracking (a
kidnap) takes the fix away. Once lost, half the particles are reset to the places the lines
allow, and a trickle follows. The reported pose follows one mode: another replaces it only once
clearly heavier, and must then earn its fix.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

import ballbot.products as pr
from ballbot.hal.calibration import CameraIntrinsics
from ballbot.localization.confidence import Confidence
from ballbot.localization.court_model import CourtModel, half_turn, wrap_angle
from ballbot.localization.estimate import Mode, find_modes
from ballbot.localization.mcl_modes import ModeFollowing
from ballbot.localization.mcl_rivals import RivalChecks
from ballbot.localization.motion import arc_step, sample_motion
from ballbot.localization.net_band import band_centreline, band_factor
from ballbot.localization.net_view import net_factor
from ballbot.localization.observation import (
    line_likelihood,
    line_likelihood_terms,
    pose_consistency,
    reliability,
)
from ballbot.localization.proposals import (
    draw_proposals,
    line_candidates,
    near_modes,
    prior_weight,
)
from ballbot.localization.resampling import effective_sample_size, roughened_resample
from ballbot.localization.rivals import Rivals
from ballbot.localization.tuning import Estimate, MclParams
from ballbot.localization.view import View
from ballbot.perception.foreground import GroundView

__all__ = ["Estimate", "MclParams", "MonteCarloLocalization"]


@dataclass(slots=True)
class _Averages:
    slow: float | None = None
    fast: float | None = None


@dataclass
class MonteCarloLocalization(RivalChecks, ModeFollowing):
    """The particle filter. Pure state and arithmetic; the caller brings events and images.

    Args:
        particles: (N, 3) the prior.
        model: the court's lines.
        rng: all randomness.
        params: tuning.
        anchor: a pose known at the start (the corner start, the parking spot), the
            replacements' prior until the filter has a trusted fix of its own; None: anywhere.
        earned: the start is known well enough to claim a fix once the particles agree (a
            corner, a zone, the parking spot); False: it must be earned (an unknown start).
    """

    particles: np.ndarray
    model: CourtModel
    rng: np.random.Generator
    params: MclParams = MclParams()
    anchor: np.ndarray | None = None
    earned: bool = True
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
    _judged_modes: list[Mode] = field(init=False, default_factory=list)  # the last update's
    _reported: np.ndarray | None = field(init=False, default=None)  # the mode followed
    _lost_s: float | None = field(init=False, default=None)  # when the fix was lost
    _reset_due: bool = field(init=False, default=False)
    _travel: tuple[float, float] = field(init=False, default=(0.0, 0.0))  # |d|, |turn| so far
    _t_s: float = field(init=False, default=0.0)
    confidence: Confidence = field(init=False)
    _rivals: Rivals = field(init=False)

    def __post_init__(self) -> None:
        self.confidence = Confidence(self.params.confidence, earned=self.earned)
        self._rivals = Rivals(self.params.rivals)
        self.particles = np.array(self.particles, dtype=float).reshape(-1, 3)
        self.particles[:, 2] = wrap_angle(self.particles[:, 2])
        n = len(self.particles)
        self.weights = np.full(n, 1.0 / n)
        self._ess = float(n)
        if self.anchor is not None:
            self.last_confident = np.array(self.anchor, dtype=float).reshape(3)

    @property
    def t_s(self) -> float:
        """When the last update's image was taken (0 before any)."""
        return self._t_s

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
        self._rivals.move(distance_m, turn_rad)
        self._travel = (self._travel[0] + abs(distance_m), self._travel[1] + abs(turn_rad))
        if self.last_confident is not None:  # dead-reckoned on from the fix
            self.last_confident = arc_step(self.last_confident, distance_m, turn_rad)
        if self._reported is not None:
            self._reported = arc_step(self._reported, distance_m, turn_rad)
        self._modes = None

    def panned(self, pan_rad: float) -> None:
        """The mount panned: the view turned, which counts as a turn a fix is earned over."""
        self._travel = (self._travel[0], self._travel[1] + abs(pan_rad))

    def update(
        self,
        detected: np.ndarray,
        T_robot_from_cam: np.ndarray,
        intrinsics: CameraIntrinsics,
        occluders: np.ndarray | None = None,
        *,
        t_s: float,
        ground: GroundView | None = None,
        band: np.ndarray | None = None,
    ) -> None:
        """Re-weight by the lines detected in one image (pixel segments (J, 4)) taken at ``t_s``.

        ``occluders``: (H, W) bool, what stands in front of the ground (None: nothing);
        ``ground``: the image's ground (``ground_view``) where the net's mesh is seen, ``band``:
        (B, 4) segments above the horizon (``net_band``; None: the lines alone). Then resample
        if degenerate, replace particles if lost, and judge the answer against the image.
        """
        p = self.params
        self._t_s = t_s
        detected = np.asarray(detected, dtype=float).reshape(-1, 4)
        view = View(detected, T_robot_from_cam, intrinsics, occluders, ground, band)
        if len(detected):
            self._rivals.add(t_s, view)
        likelihood, explained = line_likelihood_terms(
            self.particles, detected, self.model, *view.camera, p.observation, occluders
        )
        explains = pr.dot_rows(self.weights, likelihood)  # how well the particles explain it
        injection = 0.0
        if len(detected):
            # Over the best the lines allow (w1's 2^J with short lines counting less, w2's 1).
            best = float(np.prod(1.0 + reliability(detected, p.observation))) + 1.0
            injection = self._track_quality(explains / best)
        weights = self.weights * likelihood * self._net(self.particles, view)
        total = weights.sum()
        self.weights = (
            weights / total if total > 0 and np.isfinite(total) else np.full(self.n, 1.0 / self.n)
        )
        self._count_unexplained(detected, explained)
        self._ess = effective_sample_size(self.weights)
        if self._ess < p.resample_below * self.n:
            self._resample()
        proposals = None
        if len(detected):
            injection = max(injection, self._standing_injection())
            injection, proposals = self._check_unexplained(view, explains, injection)
        weight = self._trickle_weight()
        if self._reset_due and len(detected):
            # Lost: a share of the particles goes to every place the lines now allow, at full
            # weight, so that look-alikes compete in the set and history picks between them.
            injection, weight, proposals = max(injection, p.reset_share), 1.0, None
            self._reset_due = False
        count = int(round(injection * self.n))
        drawn = np.zeros((0, 3))
        if count > 0:
            candidates, score = proposals if proposals is not None else self._scored(view)[:2]
            drawn = self._draw(count, candidates, score)
        self._inject(drawn, weight)
        self._judge(view)

    def _count_unexplained(self, detected: np.ndarray, explained: np.ndarray) -> None:
        """Count the updates in a row with a whole line the weighted particles do not explain.

        A short segment (a piece of a blurred near line, a speck near the horizon) is weak
        evidence: it is not a reason to suspect a kidnap.
        """
        p = self.params
        whole = reliability(detected, p.observation) >= 1.0
        shares = pr.matmul(self.weights, explained)  # of each detected line
        unexplained = bool(np.any((shares < p.unexplained_below) & whole))
        self._unexplained_updates = self._unexplained_updates + 1 if unexplained else 0

    def estimate(self) -> Estimate:
        """The modes and the one followed."""
        if self._modes is None:
            self._modes = find_modes(self.particles, self.weights, self.params.modes)
        modes = tuple(self._modes)
        best = self._followed(modes)
        return Estimate(
            pose=None if best is None else best.pose,
            covariance=None if best is None else best.covariance,
            modes=modes,
            localized=self.localized,
            ess=self._ess,
            injected=self._injected,
            quality=self.confidence.quality,
            recovering=self.confidence.recovering,
        )

    # --- internals ----------------------------------------------------------------------------

    def _standing_injection(self) -> float:
        """The share replaced at every update, whatever the averages say: while searching."""
        p = self.params
        share = 0.0 if self.localized else p.min_injection
        if self.confidence.recovering and self._lost_s is not None:
            share = max(share, p.recover_injection)
        return share

    def _trickle_weight(self) -> float:
        """A replacement's weight, relative to an average particle's.

        While a lost fix is earned again, or an unknown start has none yet, full: the true
        place, drawn a few times an image, survives resampling until the views differ (at a
        quarter it did not). While tracking, ``inject_weight``: a false alarm costs little.
        """
        return 1.0 if self._searching else self.params.inject_weight

    @property
    def _searching(self) -> bool:
        """A lost fix, or none yet (an unknown start)."""
        return self._lost_s is not None or self.last_confident is None

    def _check_unexplained(
        self, view: View, explains: float, injection: float
    ) -> tuple[float, tuple[np.ndarray, np.ndarray] | None]:
        """Tracking, a line the particles keep failing to explain: is there a better pose?

        A pose near the last fix that explains the image clearly better (a kidnap the averages
        missed) brings in ``max_injection`` replacements from such poses. Returns the injection
        share and the proposals to draw from (None: the usual ones).
        """
        p = self.params
        tracking = self._localized_updates >= p.trust_after_updates
        if not (tracking and self._unexplained_updates >= p.check_after_updates):
            return injection, None
        self._unexplained_updates = 0
        candidates, score, fit = self._scored(view)
        verdict = self._challenge(view, self._reported, change=True)
        if verdict is not None and verdict.overtaken.max(initial=0.0) >= p.rivals.change_margin:
            self._lose(new_answer=False)  # another place has fitted clearly better for a while
            self._back(verdict)
            return injection, None
        # Only a plausible place (near the last fix) counts: a look-alike across the court is
        # what the averages and the confidence, not one unexplained line, must call for.
        better = (fit >= p.better_by * explains) & (score > p.far_weight * fit)
        if not better.any():
            return injection, (candidates, score)
        return max(injection, p.max_injection), (candidates[better], score[better])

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
        p = self.params
        self.particles = roughened_resample(
            self.particles, self.weights, self.rng, (p.roughen_m, p.roughen_rad), p.keep_symmetry
        )
        self.weights = np.full(self.n, 1.0 / self.n)

    def _inject(self, proposals: np.ndarray, weight: float) -> None:
        """Replace the lightest particles with ``proposals`` (and, if symmetric, their twins).

        A replacement weighs ``weight`` times what an average particle does, times its prior
        plausibility; the next images confirm or drop it.
        """
        proposals = self._symmetric(proposals)
        self._injected = len(proposals)
        self._place(proposals, weight * self._prior_weight(proposals) / self.n)

    def _symmetric(self, poses: np.ndarray) -> np.ndarray:
        """With ``keep_symmetry``, the first half of the poses and their twins; else the poses."""
        if not (self.params.keep_symmetry and len(poses)):
            return poses
        half = poses[: max(1, len(poses) // 2)]
        return np.vstack([half, half_turn(half)])

    def _place(self, poses: np.ndarray, weights: np.ndarray) -> None:
        """Put poses where the lightest particles were, with these weights (then normalized)."""
        if not len(poses):
            return
        lightest = _lightest(self.weights, len(poses))
        self.particles[lightest] = poses
        self.weights[lightest] = weights
        self.weights /= self.weights.sum()

    def _prior_weight(self, poses: np.ndarray) -> np.ndarray:
        """How plausible each replacement's place is, given the last confident pose (0-1].

        The spread grows by the distance driven since that fix (the longer ago, the less it
        says) and, while lost, with the time lost, and the heading prior widens; while lost,
        a place near one of the particles' modes is plausible too (``mode_radius_m``).
        """
        p = self.params
        sigma = 0.5 * p.reset_radius_m + self._driven_m
        turn = p.reset_turn_rad
        if self._lost_s is not None:
            sigma += p.lost_growth_mps * max(0.0, self._t_s - self._lost_s)
            sigma = min(sigma, p.lost_radius_m)
            turn = p.lost_turn_rad
        weight = prior_weight(poses, self.last_confident, sigma, turn, p.far_weight)
        if self._lost_s is not None:  # the last update's three heaviest modes, too
            modes = self._judged_modes[:3]
            weight = np.maximum(weight, near_modes(poses, modes, p.mode_radius_m, p.mode_turn_rad))
        return weight

    @property
    def looks_for_band(self) -> bool:
        """Whether the next image's band is wanted: always, or only while searching."""
        band = self.params.band
        return band is not None and (band.while_tracking or self._searching)

    def _scored(self, view: View) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Candidate poses from the observation, each scored.

        Returns:
            (candidates (C, 3), score (C,): Fig. 5 likelihood times the net's times prior
            plausibility, fit (C,): Fig. 5 likelihood alone).
        """
        if view.scored is None:
            p = self.params
            candidates = line_candidates(
                view.detected,
                *view.camera,
                self.model,
                step_m=p.proposal_step_m,
                max_range_m=p.max_line_range_m,
            )
            fit = net = np.zeros(0)
            if len(candidates):
                fit = self._fit(candidates, view)
                net = fit * self._net(candidates, view)
            view.scored = (candidates, fit, net)
        candidates, fit, net = view.scored
        return candidates, net * self._prior_weight(candidates), fit

    def _fit(self, poses: np.ndarray, view: View, *, by_chance: bool = False) -> np.ndarray:
        """Fig. 5 likelihood of poses (C, 3) for the view (``by_chance``: line_likelihood)."""
        return line_likelihood(
            poses,
            view.detected,
            self.model,
            *view.camera,
            self.params.observation,
            view.occluders,
            by_chance=by_chance,
        )

    def _net(self, poses: np.ndarray, view: View) -> np.ndarray | float:
        """The net's likelihood factor of poses (C, 3) for the view: its mesh, its band."""
        p, factor = self.params, 1.0
        if view.ground is not None and p.net is not None:
            factor = net_factor(poses, self.model, view.ground, *view.camera, p.net)
        if view.band is not None and p.band is not None:
            band = band_centreline(depth_m=p.band.depth_m)
            factor = factor * band_factor(poses, band, view.band, *view.camera, p.band)
        return factor

    def _draw(self, count: int, candidates: np.ndarray, score: np.ndarray) -> np.ndarray:
        """``count`` proposals drawn in proportion to ``score``, with a little jitter."""
        return draw_proposals(self.rng, count, candidates, score, self.params.proposal_step_m)

    # --- the answer and its confidence ----------------------------------------------------------

    def _judge(self, view: View) -> None:
        """Follow a mode, judge it against the image, and say whether the robot is localized."""
        p = self.params
        self._modes = self._judged_modes = find_modes(self.particles, self.weights, p.modes)
        best = self._followed(self._modes)
        if (
            best is not None
            and self._reported is not None
            and not self._same_place(best.pose, self._reported)
        ):
            self._lose(new_answer=True)  # another mode took over: no silent jump
        self._reported = None if best is None else best.pose.copy()
        confidence = self.confidence
        if best is not None:
            confidence.observe(
                self._t_s,
                pose_consistency(
                    best.pose,
                    view.detected,
                    self.model,
                    *view.camera,
                    p.observation,
                    view.occluders,
                ),
            )
        weight = 0.0 if best is None else best.weight
        if best is not None and p.keep_symmetry:
            weight = sum(m.weight for m in self._modes if self._same_place(m.pose, best.pose))
        tight = best is not None and (
            best.position_std_m <= p.localize_std_m and best.heading_std_rad <= p.localize_std_rad
        )
        steady = tight and weight >= p.localize_weight and confidence.good
        if steady and not self.localized and confidence.recovering and self._new(best.pose):
            steady = self._unrivalled(view, best.pose)
        # Lost when the images disagree with the answer, or the particles suddenly explain them
        # much worse than usual (the averages: a kidnap) while the answer is not clearly good
        # (false lines move the averages too), or the particles no longer hold the answer.
        a = self._averages
        collapsed = a.fast is not None and a.fast < p.injection_ratio * a.slow
        if self.localized and (
            confidence.poor
            or (collapsed and not confidence.good)
            or best is None
            or weight < p.lose_weight
            or best.position_std_m > p.lose_std_m
        ):
            self._lose(new_answer=False)
        elif not self.localized:
            self.localized = confidence.earn(self._t_s, steady, self._travel)
        if self.localized:
            self._lost_s = None
        self._trust(best)

    def _lose(self, *, new_answer: bool) -> None:
        """The fix is gone: say so, and reset part of the particles at the next lines seen."""
        if self.localized:  # the views so far may be of the place the robot was taken from
            self._rivals.forget()
        self.localized = False
        self.confidence.lose(new_answer=new_answer)
        if self._lost_s is None and self.last_confident is not None:
            self._lost_s = self._t_s
            self._reset_due = True

    def _trust(self, best: Mode | None) -> None:
        """Trust the answer as the replacements' prior once localized a while.

        (A look-alike place can win for a few frames.) And only while the lines are explained
        as well as usual.
        """
        p = self.params
        self._localized_updates = self._localized_updates + 1 if self.localized else 0
        a = self._averages
        explained = a.fast is None or a.fast >= 0.8 * a.slow
        trusted = self._localized_updates >= p.trust_after_updates
        if trusted and best is not None and explained:
            self.last_confident = best.pose.copy()
            self._driven_m = 0.0


def _lightest(weights: np.ndarray, count: int) -> np.ndarray:
    """The indices of the ``count`` lightest weights, the same on every machine.

    Not ``np.argpartition``: which of equal weights it picks (a resampled particle's copies
    weigh the same) differs between numpy builds (x86-simd-sort on AVX-512 in numpy 2). Ties
    go by a fixed scrambling of the indices (Knuth's multiplicative hash), so the poses put in
    replace copies spread over the set, as a selection would, not one block of them.
    """
    spread = (np.arange(len(weights), dtype=np.uint64) * np.uint64(2654435761)) % np.uint64(2**32)
    return np.lexsort((spread, weights))[:count]
