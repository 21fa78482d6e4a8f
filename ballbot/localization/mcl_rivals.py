"""The particle filter's side of the window test (``rivals.py``): a mixin of the filter.

Before a new answer is claimed it must lead every other place the lines allow over the last
seconds' views; while tracking, a place that has fitted clearly better since some view takes
the fix away, and gets particles (at most half the answer's weight, and the top two rivals the
answer does not clearly lead with it), so the filter's own images decide between them.
"""

from __future__ import annotations

import numpy as np

import ballbot.transcendental as tm
from ballbot.localization.proposals import far_from
from ballbot.localization.rivals import Verdict


class RivalChecks:
    """What ``MonteCarloLocalization`` asks of its rivals (uses its particles and scoring)."""

    def _challenge(
        self, view, answer: np.ndarray | None, *, change: bool = False
    ) -> Verdict | None:
        """The answer against the other places this image's lines allow, over the window."""
        if answer is None:
            return None
        candidates, score, _ = self._scored(view)
        return self._rivals.judge(
            answer,
            candidates,
            np.argsort(-score, kind="stable"),
            lambda poses, seen: self._fit(poses, seen, by_chance=True) * self._net(poses, seen),
            twin_is_answer=self.params.keep_symmetry,
            log_prior=lambda poses: tm.log(self._prior_weight(poses)),
            change=change,
        )

    def _new(self, answer: np.ndarray) -> bool:
        """An answer not where the last fix has been carried by odometry (or there is none)."""
        return self.last_confident is None or not self._same_place(answer, self.last_confident)

    def _unrivalled(self, view, answer: np.ndarray) -> bool:
        """No other place fits the window nearly as well.

        (Those that do are not given particles: a look-alike backed so then won by the images'
        noise, and a fix found beside the net was lost.)
        """
        verdict = self._challenge(view, answer)
        return verdict is None or verdict.clear

    def _back(self, verdict: Verdict) -> None:
        """Particles for the (two) rivals the answer does not clearly lead.

        Together as heavy as the answer's particles times the rival's likelihood ratio over
        the window (or since it took the lead), capped: the next images decide.
        """
        p, r, c = self.params, self.params.rivals, self.params.confidence
        gain = np.maximum(-verdict.lead, verdict.overtaken)
        near = ~far_from(self.particles, self._reported, c.same_distance_m, c.same_turn_rad)
        answer_weight = max(float(self.weights[near].sum()), 1.0 / self.n)
        count = max(1, int(round(p.max_injection * self.n / 2)))
        for k in [k for k in np.argsort(-gain, kind="stable") if verdict.lead[k] < r.margin][:2]:
            drawn = self._symmetric(self._draw(count, verdict.rivals[k][None], np.ones(1)))
            share = answer_weight * tm.exp(min(gain[k], r.max_ratio_log))
            self._place(drawn, np.full(len(drawn), share / len(drawn)))
        self._modes = None
