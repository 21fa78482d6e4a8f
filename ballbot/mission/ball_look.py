"""A ball's last metres: where the frames show it, on the court through the car's own estimate.

The goto drives into a ball where the match model put it, from sightings made farther off; in
the approach's last metres (``WITHIN_M`` of it left: from where the detector sees it well, 4 m
from the camera, to where the pickup hides it) each frame's sighting nearest where the ball is
expected, within ``GATE_M`` (farther off it is another ball, or none), is put on the court
through the estimate, and the median of the last ``SIGHTINGS`` becomes the ball once it moves
``MOVE_M``: the estimate's error then cancels out where the rollers meet it.
"""

from __future__ import annotations

import numpy as np

import ballbot.transcendental as tm
from ballbot.hal.calibration import RigCalibration
from ballbot.hal.messages import StereoFrame
from ballbot.perception.ball_sighting import BallSighter, nearest_to

WITHIN_M, GATE_M, SIGHTINGS, MOVE_M = (0.5, 3.5), 0.5, 5, 0.01


class BallLook:
    """The sightings of one ball on its approach, and where they put it."""

    def __init__(self, sighter: BallSighter) -> None:
        self.sighter = sighter
        self._seen: list[np.ndarray] = []  # where frames put the ball (court, by the estimate)

    def moved(
        self,
        frame: StereoFrame,
        rig: RigCalibration,
        pose: np.ndarray,
        ball: np.ndarray,
        remaining_m: float,
    ) -> np.ndarray | None:
        """Where the ball is now if the sightings moved it off ``ball``; None: not moved."""
        if not WITHIN_M[0] < remaining_m <= WITHIN_M[1]:
            return None
        c, s = tm.cos(pose[2]), tm.sin(pose[2])
        d = ball - pose[:2]
        expected = np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1]])
        seen = nearest_to(self.sighter.sight(frame, rig), expected, GATE_M)
        if seen is None:
            return None
        x, y = seen.position_robot_m
        self._seen.append(pose[:2] + np.array([c * x - s * y, s * x + c * y]))
        measured = np.median(np.array(self._seen[-SIGHTINGS:]), axis=0)
        return measured if float(tm.hypot(*(measured - ball))) >= MOVE_M else None
