"""Honest confidence: whether the filter's answer agrees with what the camera sees, and is earned.

The particles' spread says how sure the filter is of its answer, not whether the answer is
right: after a kidnap, or once a look-alike place has won, the particles can be tight and
wrong. So the localization also asks the images. At every update the reported pose's expected
lines are compared with the detected ones (``observation.pose_consistency``: the share of the
detected lines it explains and of the visible lines it expects that are seen), and the score is
averaged over about a second (an exponential window in time). The filter is localized only
while that quality is good; once it falls below ``poor`` the robot is lost and recovery runs.

A fix lost (a kidnap, a jump to another mode, an unknown start) must be earned again: the
filter's answer must stay steady (a heavy, tight mode, good quality) for ``hold_s``. The filter
spreads half its particles over every place the lines allow once lost (the look-alikes compete
in the set, each weighed by how plausible its place is), and the hold must span some travel
(``hold_m`` or ``hold_rad``): only views that differ tell look-alikes apart, and a robot
standing still sees one view however long it waits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import ballbot.transcendental as tm
from ballbot.localization.observation import Consistency


@dataclass(frozen=True, slots=True, kw_only=True)
class ConfidenceParams:
    """Tuning of the localization's confidence.

    Attributes:
        time_constant_s: the quality's averaging window (exponential, in time).
        good: localized needs at least this quality ...
        poor: ... and below this the robot is lost.
        min_evidence: an image with less evidence than this (detected plus visible expected
            lines, short ones counting less) leaves the quality as it is.
        hold_s: a lost fix is earned again after holding steady this long ...
        hold_m: ... while the robot drove this far ...
        hold_rad: ... or turned this much.
        same_distance_m: two answers this near ...
        same_turn_rad: ... and this near in heading are the same one (farther: a jump).
    """

    time_constant_s: float = 0.8
    good: float = 0.6
    poor: float = 0.35
    min_evidence: float = 0.5
    hold_s: float = 3.0
    hold_m: float = 2.0
    hold_rad: float = math.radians(30.0)
    same_distance_m: float = 1.0
    same_turn_rad: float = math.radians(30.0)


class Confidence:
    """The quality window and the earning of a fix. Pure state; time comes with each call.

    Args:
        params: tuning.
        earned: whether the filter starts with a fix it may claim (a known start) or must
            earn one (an unknown start).
    """

    def __init__(self, params: ConfidenceParams, *, earned: bool) -> None:
        self.params = params
        self.quality: float | None = None
        self.recovering = not earned
        self._last_s: float | None = None
        self._held_since: tuple[float, float, float] | None = None  # t_s, travelled, turned

    @property
    def poor(self) -> bool:
        """The images disagree with the answer: the robot is lost."""
        return self.quality is not None and self.quality < self.params.poor

    @property
    def good(self) -> bool:
        """The images agree with the answer."""
        return self.quality is not None and self.quality >= self.params.good

    def observe(self, t_s: float, consistency: Consistency) -> None:
        """Fold one image's agreement with the reported pose into the quality."""
        score = consistency.score
        if consistency.evidence < self.params.min_evidence or not math.isfinite(score):
            return
        if self.quality is None or self._last_s is None:
            self.quality = score
        else:
            dt = max(0.0, t_s - self._last_s)
            alpha = 1.0 - tm.exp(-dt / self.params.time_constant_s)
            self.quality += alpha * (score - self.quality)
        self._last_s = t_s

    def lose(self, *, new_answer: bool) -> None:
        """The fix is gone (lost, or another mode took over): it must be earned again.

        ``new_answer``: the reported pose is another one now, whose quality starts afresh.
        """
        self.recovering = True
        self._held_since = None
        if new_answer:
            self.quality = None
            self._last_s = None

    def earn(self, t_s: float, steady: bool, travel: tuple[float, float]) -> bool:
        """Whether the fix may be claimed now.

        Args:
            t_s: now.
            steady: the answer is a heavy, tight mode with good quality this update.
            travel: (distance_m, turn_rad) the robot has driven and turned in all, so far.
        """
        if not self.recovering:
            return steady
        if not steady:
            self._held_since = None
            return False
        if self._held_since is None:
            self._held_since = (t_s, *travel)
        since_s, since_m, since_rad = self._held_since
        p = self.params
        moved = travel[0] - since_m >= p.hold_m or travel[1] - since_rad >= p.hold_rad
        if moved and t_s - since_s >= p.hold_s - 1e-9:
            self.recovering = False
        return not self.recovering
