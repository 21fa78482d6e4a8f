"""The particle filter's answer: which mode it reports, and what counts as one answer.

A mixin of ``MonteCarloLocalization`` (uses its particles, weights, params and the answer
reported so far). The reported pose follows one mode; another replaces it only once
``switch_ratio`` times heavier, counting each answer's particles (and its half-turn twin's,
with ``keep_symmetry``) rather than only the modes heavy enough to be listed: driving along
the net with nothing in view for 2 s, the true answer's mode fell under the listing's 5% while
the particles spread, and the estimate jumped 12 m to a look-alike for 0.3 s.
"""

from __future__ import annotations

import numpy as np

from ballbot.localization.court_model import half_turn
from ballbot.localization.estimate import Mode, mode_of
from ballbot.localization.proposals import far_from


class ModeFollowing:
    """What ``MonteCarloLocalization`` reports of its modes."""

    def _followed(self, modes: tuple[Mode, ...] | list[Mode]) -> Mode | None:
        """The mode reported: the one followed so far while it holds its own, else the heaviest.

        Its own particles say how heavy it is when it is too light to count as a mode: no
        answer is dropped for another just because nothing has been in view for a while.
        """
        if not modes or self._reported is None:
            return modes[0] if modes else None
        here = next((m for m in modes if self._same_place(m.pose, self._reported)), None)
        if here is not None and self._same_place(here.pose, modes[0].pose):
            return here  # the heaviest answer already (tracking: no weighing over the set)
        if here is None:  # too light to count as a mode (a spell with nothing in view)
            here = mode_of(*self._near(self._reported, twins=False))
        held = self._near(self._reported)[1].sum() * self.params.switch_ratio
        return here if here is not None and held >= self._near(modes[0].pose)[1].sum() else modes[0]

    def _near(self, pose: np.ndarray, *, twins: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """The particles at one answer (its twin's too, with ``keep_symmetry``), and weights."""
        c = self.params.confidence
        near = ~far_from(self.particles, pose, c.same_distance_m, c.same_turn_rad)
        if twins and self.params.keep_symmetry:
            near |= ~far_from(self.particles, half_turn(pose), c.same_distance_m, c.same_turn_rad)
        return self.particles[near], self.weights[near]

    def _same_place(self, a: np.ndarray, b: np.ndarray) -> bool:
        """Whether two poses are one answer (with ``keep_symmetry``, a pose and its twin are)."""
        c = self.params.confidence
        poses = np.vstack([b, half_turn(b)]) if self.params.keep_symmetry else b[None]
        return not far_from(poses, a, c.same_distance_m, c.same_turn_rad).all()
