"""Whether the particle filter's unclaimed answer is where the car has driven to.

The filter reports the mode it follows; when another mode takes over it says so by dropping its
fix, and its quality starts afresh. A look-alike place the images agree with then soon scores
as well as the true one did: in sweep run 9 (sunset, a bench filling the view, no line in
sight) the answer moved 8.6 m in 2 s while the car moved centimetres, scored 0.72 a second
later, and the car drove on it into the fence; in ``ball_boy_player`` (with a look from the
delivery pose, since taken out) a re-park's answer moved 10 m onto the court, quality 1.0.

Dead reckoning knows better over a few metres: the encoder and the IMU drift centimetres in
them. So the ball boy keeps an anchor, the last answer it trusted with the dead-reckoned pose
of that moment, and takes an unclaimed answer only where the odometry since carries the
anchor (within the filter's own "same answer": ``ConfidenceParams.same_distance_m`` and
``same_turn_rad``); every answer taken moves the anchor on. An answer
elsewhere is a jump, not acted on until the filter claims its fix (it earns it over views that
differ: the hold's sweeping mount gives them) or the answer comes back to where the car is.
(Taking a jump that stayed put, the images agreeing, for 10 s was tried: in sweep run 3 a
look-alike 10.9 m off did, for 10 s with the car standing still, and was taken, where the true
answer came back 2 s later.)
"""

from __future__ import annotations

import numpy as np

from ballbot.localization.confidence import ConfidenceParams
from ballbot.localization.proposals import far_from
from ballbot.localization.rivals import between, compose

DEFAULT_CONFIDENCE = ConfidenceParams()  # the filter's own, unless told otherwise


def carried(anchor: np.ndarray, odometry_then: np.ndarray, odometry_now: np.ndarray) -> np.ndarray:
    """(3,) ``anchor`` moved by what dead reckoning drove from ``odometry_then`` to ``_now``.

    The motion is taken in the odometry's own frame (its start is arbitrary) and applied in the
    anchor's: the same distances ahead and aside, the same turn.
    """
    return compose(anchor, between(np.asarray(odometry_then, float), odometry_now))


class Continuity:
    """The anchor and the judging of each answer against it (pure state).

    Args:
        params: the filter's confidence tuning, whose "same answer" bounds a step (farther: a
            jump).
    """

    def __init__(self, params: ConfidenceParams = DEFAULT_CONFIDENCE) -> None:
        self.params = params
        self._anchor: tuple[np.ndarray, np.ndarray] | None = None  # (answer, odometry) trusted
        self.held = False  # the last answer judged was not taken
        self.jumps = 0  # times an answer was not taken after one was

    def judge(self, pose: np.ndarray | None, claimed: bool, odometry: np.ndarray | None) -> bool:
        """Whether the answer ``pose`` may be acted on now; the anchor follows what is taken.

        Args:
            pose: the filter's answer (None: none yet: not taken).
            claimed: the filter claims its fix (localized): always taken.
            odometry: dead reckoning's pose now (None: none, and the answer is taken).
        """
        if pose is None:
            return False
        pose = np.asarray(pose, float)
        if odometry is None:
            return True
        odometry = np.asarray(odometry, float)
        if claimed or self._anchor is None or self._near(pose, *self._anchor, odometry):
            self._anchor, self.held = (pose.copy(), odometry.copy()), False
            return True
        self.jumps += not self.held
        self.held = True
        return False

    def _near(
        self, pose: np.ndarray, then: np.ndarray, at: np.ndarray, odometry: np.ndarray
    ) -> bool:
        """Whether ``pose`` is where odometry since ``at`` carries ``then``."""
        p, carried_to = self.params, carried(then, at, odometry)
        return not far_from(pose[None], carried_to, p.same_distance_m, p.same_turn_rad)[0]
