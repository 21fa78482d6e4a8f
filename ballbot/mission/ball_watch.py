"""Balls on the court as the ball boy sees them: each frame's sightings, tracked in the court frame.

The left image's detections (``BallSighter``, out to ``max_range_m``) are put on the court
through the pose estimate and handed to the ball tracker (one Kalman filter per ball,
``ballbot.perception.ball_tracker``), whose confirmed tracks are the match model's balls. A
sighting's position error grows with its range (the ground ray flattens), and so does the
covariance handed to the tracker. Which court places a frame shows well (``shown``) lets the
match model forget a remembered ball whose place is in plain view and empty.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

import ballbot.transcendental as tm
from ballbot.hal.calibration import RigCalibration
from ballbot.hal.messages import StereoFrame
from ballbot.hal.rig_frames import Side, T_court_from_camera
from ballbot.perception.ball_sighting import BALL_RADIUS_M, BallSighter
from ballbot.perception.ball_tracker import BallTracker, TrackerParams
from ballbot.perception.stereo import BallPosition, Method

# A sighting's standard deviation (m): this much, plus this fraction of its range.
SIGMA_M, SIGMA_PER_M = 0.03, 0.02
# Where a frame shows a ball well: inside the view less this margin each side, past where the
# pickup hides the ground, and out to where the detector still finds one reliably.
VIEW_MARGIN_RAD = math.radians(6.0)
SHOWN_RANGE_M = (1.3, 5.0)


class BallWatch:
    """Sightings into court-frame tracks.

    Args:
        tracker: the tracker's parameters (the stationary window is the dead-ball rule's).
        max_range_m: sightings farther than this are dropped (a few pixels across).
    """

    def __init__(self, tracker: TrackerParams, *, max_range_m: float = 12.0) -> None:
        self.tracker = BallTracker(tracker)
        self.sighter = BallSighter(max_range_m=max_range_m)

    def on_frame(
        self, frame: StereoFrame, rig: RigCalibration, pose: np.ndarray | None
    ) -> Callable[[np.ndarray], np.ndarray] | None:
        """Track the balls ``frame`` shows from ``pose``; which places it showed (None: no pose).

        Without a pose the tracks only age (nothing can be placed).
        """
        if pose is None:
            self.tracker.update(frame.t_s, [])
            return None
        c, s = tm.cos(pose[2]), tm.sin(pose[2])
        positions = []
        for seen in self.sighter.sight(frame, rig):
            x, y = seen.position_robot_m
            court = np.array([pose[0] + c * x - s * y, pose[1] + s * x + c * y, BALL_RADIUS_M])
            sigma = SIGMA_M + SIGMA_PER_M * seen.range_m
            positions.append(
                BallPosition(
                    position_m=court,
                    covariance_m2=np.eye(2) * sigma**2,
                    method=Method.MONO,
                    range_m=seen.range_m,
                )
            )
        self.tracker.update(frame.t_s, positions)
        return _shown(T_court_from_camera(pose, rig, frame.pan_rad, frame.tilt_rad, Side.LEFT), rig)


def _shown(camera: np.ndarray, rig: RigCalibration) -> Callable[[np.ndarray], np.ndarray]:
    """The court places a camera at ``camera`` (court from camera) shows well."""
    axis = camera[:2, 2]
    heading = tm.arctan2(axis[1], axis[0])
    half = tm.arctan2(rig.left.cx_px, rig.left.fx_px) - VIEW_MARGIN_RAD
    origin = camera[:2, 3].copy()

    def shown(places: np.ndarray) -> np.ndarray:
        d = np.asarray(places, dtype=float).reshape(-1, 2) - origin
        bearing = np.abs(np.remainder(tm.arctan2(d[:, 1], d[:, 0]) - heading + np.pi, 2 * np.pi))
        bearing = np.abs(bearing - np.pi)
        distance = tm.hypot(d[:, 0], d[:, 1])
        return (bearing <= half) & (distance >= SHOWN_RANGE_M[0]) & (distance <= SHOWN_RANGE_M[1])

    return shown
