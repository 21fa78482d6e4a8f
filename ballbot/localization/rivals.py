"""Rival answers: does another place fit the last few seconds of images as well as the answer?

The particles' weights compare only the places the particles still cover. Once resampling has
thinned a look-alike out (or the true place, drawn once an image among a thousand candidates
that fit as well, never gathered particles), nothing in the set says the answer is ambiguous,
and a tight, heavy mode is claimed though it is wrong. So before a fix is claimed, and while
tracking when a line stays unexplained, the filter asks the images themselves.

The rivals are the observation's candidates (``proposals.line_candidates``) far from the
answer, best first, screened on a few views of the window. They and the answer are refined by
a small pattern search on those views, carried back through the last ``window_s`` of views
along the odometry (the robot's own motion is the same whichever place it is at), and their
log-likelihoods summed (Fig. 5 with expected lines costed by the detector's chance of finding
them, and the net's factor when it is on). The answer's lead over a rival is the difference of
the sums; since a kidnap may lie inside the window, a rival's lead is also taken over every
suffix of it (since view k), and its best (a CUSUM's statistic: a place that has fitted better
since some moment).

A fix is claimed only while the answer leads every rival by ``margin`` (an ambiguous place is
never claimed, however long the robot waits: only views that differ decide); a rival that has
led by ``change_margin`` since some view takes a tracked fix away (``mcl_rivals``).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

import ballbot.transcendental as tm
from ballbot.localization.court_model import half_turn, wrap_angle
from ballbot.localization.motion import arc_step
from ballbot.localization.proposals import far_from


@dataclass(frozen=True, slots=True, kw_only=True)
class RivalParams:
    """Tuning of the window test.

    Attributes:
        window_s: views this old or newer are compared ...
        spacing_s: ... one kept every this often (the views between are much the same: the
            sum would count one view's false lines many times) ...
        max_views: ... at most this many (the newest).
        count: rivals tested: of ``screen`` times as many distinct candidates, best first by
            this image's score, those that fit a few views spread over the window best ...
        screen: (see count) ...
        screen_views: ... this many (or, looking for a change, spread over the last
        change_s).
        margin: the log-likelihood an answer must lead every rival by to be claimed (e^3:
            twenty times) ...
        change_margin: ... and a rival must have led a tracked answer by, since some view, to
            take the fix away (a kidnap: the sooner said, the less the mission drives on a
            wrong pose; a false alarm costs the fix, which the unchanged answer earns back).
        apart_m: a rival is a place at least this far from the answer (and from the other
            rivals) ...
        apart_rad: ... or turned this much.
        refine_m: the pattern search's first position step (halved once) ...
        refine_rad: ... and heading step.
        max_ratio_log: a rival's particles weigh its likelihood ratio over the window times
            the answer's, at most e^this (a half: the filter's own images then decide; a
            window that a passing player's lines favour does not, nor a false kidnap).
    """

    window_s: float = 4.0
    spacing_s: float = 0.1
    max_views: int = 40
    count: int = 10
    screen: int = 4
    screen_views: int = 6
    change_s: float = 1.0
    margin: float = 3.0
    change_margin: float = 2.0
    apart_m: float = 1.0
    apart_rad: float = math.radians(30.0)
    refine_m: float = 0.1
    refine_rad: float = math.radians(2.0)
    max_ratio_log: float = -tm.log(2.0)

    def __post_init__(self) -> None:
        counts = (self.max_views, self.count, self.screen, self.screen_views)
        if not (self.window_s > 0 and self.change_s > 0 and min(counts) >= 1):
            raise ValueError(
                f"RivalParams: window_s {self.window_s}, change_s {self.change_s}, max_views "
                f"{self.max_views}, count {self.count}, screen {self.screen} and screen_views "
                f"{self.screen_views} must be positive"
            )
        if not self.spacing_s >= 0:
            raise ValueError(f"RivalParams: spacing_s {self.spacing_s} must not be negative")
        if not (self.margin > 0 and self.change_margin > 0):
            raise ValueError(
                f"RivalParams: margin {self.margin} and change_margin {self.change_margin} must "
                "be positive"
            )


@dataclass(frozen=True, slots=True)
class Verdict:
    """The answer against its rivals.

    Attributes:
        rivals: (K, 3) the rivals now, refined (K may be 0).
        lead: (K,) the answer's log-likelihood lead over each, the whole window.
        overtaken: (K,) each rival's best lead over the answer since some view (>= 0).
        views: the views compared.
        margin: the lead a claim needs.
    """

    rivals: np.ndarray
    lead: np.ndarray
    overtaken: np.ndarray
    views: int
    margin: float

    @property
    def clear(self) -> bool:
        """The answer leads every rival by the margin (no rival: clear)."""
        return bool(np.all(self.lead >= self.margin))


Score = Callable[[np.ndarray, object], np.ndarray]  # (M, 3) poses, a view -> (M,) likelihood


def compose(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Poses a (..., 3) followed by the relative motion b (..., 3), broadcast."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    cos, sin = tm.cos(a[..., 2]), tm.sin(a[..., 2])
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a[..., 0] + cos * b[..., 0] - sin * b[..., 1]
    out[..., 1] = a[..., 1] + sin * b[..., 0] + cos * b[..., 1]
    out[..., 2] = wrap_angle(a[..., 2] + b[..., 2])
    return out


def between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The relative motion from pose a (3,) to pose b (..., 3), in a's frame."""
    d = np.asarray(b, float)[..., :2] - a[:2]
    cos, sin = tm.cos(a[2]), tm.sin(a[2])
    out = np.empty(np.shape(b))
    out[..., 0] = cos * d[..., 0] + sin * d[..., 1]
    out[..., 1] = -sin * d[..., 0] + cos * d[..., 1]
    out[..., 2] = wrap_angle(np.asarray(b, float)[..., 2] - a[2])
    return out


class Rivals:
    """The recent views (with the odometry pose at each) and the window test. Pure state."""

    def __init__(self, params: RivalParams) -> None:
        self.params = params
        self._odometry = np.zeros(3)  # dead reckoned from wherever the filter started
        self._views: deque[tuple[float, np.ndarray, object]] = deque(maxlen=params.max_views)

    def move(self, distance_m: float, turn_rad: float) -> None:
        """Carry the odometry on."""
        self._odometry = arc_step(self._odometry, distance_m, turn_rad)

    def add(self, t_s: float, view: object) -> None:
        """Keep a view with lines, taken at ``t_s``; forget those older than the window."""
        if self._views and t_s - self._views[-1][0] < self.params.spacing_s:
            return
        self._views.append((t_s, self._odometry.copy(), view))
        while self._views and self._views[0][0] < t_s - self.params.window_s:
            self._views.popleft()

    def forget(self) -> None:
        """Drop the views: the fix is lost, and the views before may be of another place.

        (A kidnap: the odometry does not see the robot carried, so no pose carried back along
        it is where the robot was.)
        """
        self._views.clear()

    def judge(
        self,
        answer: np.ndarray,
        candidates: np.ndarray,
        order: np.ndarray,
        score: Score,
        *,
        twin_is_answer: bool,
        log_prior: Callable[[np.ndarray], np.ndarray] | None = None,
        change: bool = False,
    ) -> Verdict:
        """The answer (3,) against the candidates (C, 3), tried in ``order`` (best first).

        ``twin_is_answer``: the answer's half-turn twin is the same answer (an unknown start:
        nothing the lines show tells them apart), not a rival; ``log_prior``: how plausible
        each place is now, (M, 3) -> (M,) logs (None: all alike), added once to each sum;
        ``change``: looking for a change (a kidnap), the rivals are screened on the last
        ``change_s`` (before that, the answer was perhaps right).
        """
        p = self.params
        views = list(self._views)
        empty = Verdict(np.zeros((0, 3)), np.zeros(0), np.zeros(0), len(views), p.margin)
        if not views or not len(candidates):
            return empty
        rivals = self._pick(answer, candidates[order], twin_is_answer)
        if not len(rivals):
            return empty
        first = 0
        if change:
            first = int(np.searchsorted([t for t, _, _ in views], views[-1][0] - p.change_s))
        spread = np.linspace(first, len(views) - 1, p.screen_views).round().astype(int)
        screen = [views[k] for k in np.unique(spread)]
        if len(rivals) > p.count:  # screened on a few views: the window, not this one image
            fit = self._window_log_likelihood(rivals, screen, score)
            rivals = rivals[np.argsort(-fit.sum(axis=1), kind="stable")[: p.count]]
        hypotheses = self._refine(np.vstack([answer, rivals]), screen, score)
        log = self._window_log_likelihood(hypotheses, views, score)  # (K + 1, W)
        if log_prior is not None:
            log[:, -1] += log_prior(hypotheses)
        gain = log[1:] - log[0]  # (K, W): each rival over the answer, view by view
        since = np.cumsum(gain[:, ::-1], axis=1)[:, ::-1]  # since view k, to now
        return Verdict(
            rivals=hypotheses[1:],
            lead=-gain.sum(axis=1),
            overtaken=np.maximum(since.max(axis=1), 0.0),
            views=len(views),
            margin=p.margin,
        )

    def _pick(self, answer: np.ndarray, ordered: np.ndarray, twin_is_answer: bool) -> np.ndarray:
        """Candidates far from the answer (and its twin) and from each other, best first."""
        p = self.params
        taken = [answer] + ([half_turn(answer)] if twin_is_answer else [])
        excluded = len(taken)
        for pose in ordered:
            if all(far_from(pose[None], other, p.apart_m, p.apart_rad)[0] for other in taken):
                taken.append(pose)
                if len(taken) - excluded >= p.count * p.screen:
                    break
        return np.array(taken[excluded:]).reshape(-1, 3)

    def _window_log_likelihood(
        self, poses: np.ndarray, views: list[tuple[float, np.ndarray, object]], score: Score
    ) -> np.ndarray:
        """(M, W) log-likelihood of poses (M, 3), now, carried back to each view."""
        now = self._odometry
        out = np.empty((len(poses), len(views)))
        for k, (_, odometry, view) in enumerate(views):
            then = compose(poses, between(now, odometry)[None])
            out[:, k] = tm.log(np.maximum(score(then, view), 1e-300))
        return out

    def _refine(
        self, poses: np.ndarray, views: list[tuple[float, np.ndarray, object]], score: Score
    ) -> np.ndarray:
        """Each pose moved to the best of a 3 x 3 x 3 pattern around it, twice (steps halved).

        By its fit to ``views``: one image would pull a pose along its one line, off the rest
        of the window. The answer is refined alike, or every rival would gain on it.
        """
        p = self.params
        steps = np.array(np.meshgrid([-1, 0, 1], [-1, 0, 1], [-1, 0, 1], indexing="ij"))
        steps = steps.reshape(3, -1).T  # (27, 3)
        poses = np.array(poses, float)
        scale = np.array([p.refine_m, p.refine_m, p.refine_rad])
        for _ in range(2):
            trial = poses[:, None, :] + steps[None] * scale  # (M, 27, 3)
            fit = self._window_log_likelihood(trial.reshape(-1, 3), views, score).sum(axis=1)
            poses = trial[np.arange(len(poses)), np.argmax(fit.reshape(len(poses), -1), axis=1)]
            scale = scale / 2.0
        poses[:, 2] = wrap_angle(poses[:, 2])
        return poses
