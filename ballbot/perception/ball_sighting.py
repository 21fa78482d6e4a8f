"""Balls seen from the robot: the left image's detections put on the ground, in the robot frame.

What a ball approach steers by in its last metres (the original team servoed on the ball the
same way): the ball detector (``ball_detector.detect_balls``, the camera's size model, the
robot's own pickup masked) on the left image, each detection's centre ray met with the plane a
ball's radius above the ground (``stereo.monocular_position``) in the *robot* frame. The pose
estimate does not enter: a ball placed in the court frame through the same estimate the car
steers by is where the car must go, whatever that estimate's error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

import ballbot.transcendental as tm
from ballbot.geometry import Robot, ballbot_robot, regulation_ball
from ballbot.hal.calibration import RigCalibration
from ballbot.hal.messages import StereoFrame
from ballbot.hal.rig_frames import Side, T_robot_from_camera
from ballbot.perception.ball_detector import BallDetectorParams, detect_balls
from ballbot.perception.ball_size import CameraSizeModel
from ballbot.perception.camera import horizon_row
from ballbot.perception.self_mask import self_mask
from ballbot.perception.stereo import monocular_position

BALL_RADIUS_M = regulation_ball().diameter_m / 2.0


@dataclass(frozen=True, slots=True, kw_only=True)
class Sighting:
    """A ball seen in one frame.

    Attributes:
        t_s: the frame's time.
        position_robot_m: (2,) x_m, y_m of its centre on the ground, robot frame.
        range_m: its distance from the camera.
        score: the detector's confidence.
    """

    t_s: float
    position_robot_m: np.ndarray
    range_m: float
    score: float


@dataclass(slots=True)
class BallSighter:
    """Finds balls in frames, with the camera's models cached per mount angle."""

    robot: Robot = field(default_factory=ballbot_robot)
    params: BallDetectorParams = field(default_factory=BallDetectorParams)
    max_range_m: float = 4.0  # beyond this a ball is a few pixels: no steering by it
    _cache: dict = field(default_factory=dict)

    def sight(self, frame: StereoFrame, rig: RigCalibration) -> list[Sighting]:
        """The balls in ``frame``'s left image, nearest first."""
        t_rc, size, ignore, horizon = self._models(rig, frame.pan_rad, frame.tilt_rad)
        found = []
        for detection in detect_balls(
            frame.left, size, self.params, horizon_row=horizon, ignore=ignore
        ):
            position = monocular_position(detection, t_rc, rig.left, BALL_RADIUS_M)
            if position is None or position.range_m > self.max_range_m:
                continue
            found.append(
                Sighting(
                    t_s=frame.t_s,
                    position_robot_m=position.position_m[:2].copy(),
                    range_m=position.range_m,
                    score=detection.score,
                )
            )
        return sorted(found, key=lambda s: s.range_m)

    def _models(self, rig: RigCalibration, pan_rad: float, tilt_rad: float) -> tuple:
        key = (round(pan_rad, 3), round(tilt_rad, 3), id(rig))
        if key not in self._cache:
            t_rc = T_robot_from_camera(rig, pan_rad, tilt_rad, Side.LEFT)
            self._cache[key] = (
                t_rc,
                CameraSizeModel(t_rc, rig.left, BALL_RADIUS_M),
                self_mask(self.robot, rig, pan_rad, tilt_rad, Side.LEFT),
                horizon_row(rig.left, tilt_rad),
            )
        return self._cache[key]


def nearest_to(
    sightings: list[Sighting], expected_robot_m: np.ndarray, within_m: float
) -> Sighting | None:
    """The sighting nearest where the ball is expected (robot frame), if within ``within_m``."""
    best, best_gap = None, math.inf
    for sighting in sightings:
        gap = float(tm.hypot(*(sighting.position_robot_m - expected_robot_m)))
        if gap < best_gap:
            best, best_gap = sighting, gap
    return best if best_gap <= within_m else None
