"""The particle filter's tuning and what it reports (``mcl.MonteCarloLocalization``)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ballbot.localization.confidence import ConfidenceParams
from ballbot.localization.estimate import Mode, ModeParams
from ballbot.localization.motion import MotionNoise
from ballbot.localization.net_band import BandParams
from ballbot.localization.net_view import NetParams
from ballbot.localization.observation import ObservationParams
from ballbot.localization.rivals import RivalParams


@dataclass(frozen=True, slots=True, kw_only=True)
class MclParams:
    """Tuning of the filter.

    Attributes:
        motion: odometry noise.
        observation: line likelihood.
        net: the net's likelihood (None, the default: the lines alone; measured not to help
            yet, docs/localization.md, The net).
        band: the net's white band seen above the horizon (``net_band``; None, the default:
            not looked for; the unknown start's filter looks for it).
        modes: clustering for the estimate.
        confidence: the images' agreement with the answer, and the earning of a fix.
        rivals: the window test of the answer against other places (``rivals.py``).
        resample_below: resample when the effective sample size falls below this share of N.
        alpha_slow: long-term average's rate (per update with lines).
        alpha_fast: short-term average's rate.
        max_injection: largest share of particles replaced at one update.
        min_injection: share replaced at every update with lines while not localized
            (Mixture MCL's mix of observation-driven samples, while searching).
        recover_injection: share replaced at every update while the fix is lost.
        lost_growth_mps: while lost, the replacements' radius grows this fast with the time
            lost (a kidnap can carry the robot far; the prior only orders the guesses) ...
        lost_radius_m: ... up to this (a Gaussian's sigma: the court's half-turn twin of a
            place, tens of metres off, stays implausible); and the heading prior widens to
        lost_turn_rad: (a robot carried off may be turned any way; turned round is less likely,
            and a view of one line looks much the same from either way along it).
        mode_radius_m: while lost, a replacement within about this of one of the particles'
            modes (a Gaussian's sigma; weighted by the mode's weight) is as plausible as one
            near the last fix: a mode a line just come into view places a little off (along a
            sideline, where nothing else fixes the position) is corrected by its neighbours ...
        mode_turn_rad: ... and within about this of its heading.
        switch_ratio: the reported mode gives way to another only once that one is this many
            times heavier.
        inject_weight: a replacement's weight while tracking, relative to an average
            particle's (full while searching: an unknown start, a lost fix) ...
        reset_share: ... except when the fix is lost: at the first lines seen then, this share
            of the particles is replaced at full weight.
        injection_ratio: replace only once the short-term average falls below this share of
            the long-term one (a dead band: false detections come and go).
        reset_radius_m: replacements are plausible within about this of the last confident
            pose (a Gaussian of half this).
        reset_turn_rad: and within about this of its heading (a knock turns the robot, it
            rarely turns it round: the court's many local look-alikes facing the other way
            would otherwise be as good).
        far_weight: the least prior weight of a replacement, relative to a survivor.
        unexplained_below: a detected line at least ``observation.full_length_px`` long is
            unexplained when the particles' weighted mean of its best match (max_k p_jk) is
            below this (a shorter one never is).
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
    net: NetParams | None = None
    band: BandParams | None = None
    modes: ModeParams = ModeParams()
    confidence: ConfidenceParams = ConfidenceParams()
    rivals: RivalParams = RivalParams()
    resample_below: float = 0.5
    alpha_slow: float = 0.02
    alpha_fast: float = 0.25
    max_injection: float = 0.1
    min_injection: float = 0.0
    recover_injection: float = 0.05
    lost_growth_mps: float = 1.0
    lost_radius_m: float = 8.0
    lost_turn_rad: float = math.radians(120.0)
    mode_radius_m: float = 0.5
    mode_turn_rad: float = math.radians(10.0)
    switch_ratio: float = 2.0
    inject_weight: float = 0.25
    reset_share: float = 0.5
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
        quality: how well the images have agreed with the pose over the last second (0-1;
            None before any evidence).
        recovering: the fix was lost and is not yet earned again.
    """

    pose: np.ndarray | None
    covariance: np.ndarray | None
    modes: tuple[Mode, ...]
    localized: bool
    ess: float
    injected: int = 0
    quality: float | None = None
    recovering: bool = False

    @property
    def n_modes(self) -> int:
        """How many modes hold a real share of the weight."""
        return len(self.modes)
