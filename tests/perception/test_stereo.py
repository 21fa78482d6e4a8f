"""Ball positions from detections: stereo matching and fusion with the monocular range."""

from __future__ import annotations

import numpy as np
import pytest

from ballbot.geometry import ballbot_robot, regulation_ball
from ballbot.hal.calibration import ideal_rig_calibration
from ballbot.hal.rig_frames import Side, T_court_from_camera
from ballbot.perception.ball_detector import BallDetection
from ballbot.perception.camera import project_points
from ballbot.perception.stereo import locate_balls

RIG = ideal_rig_calibration(ballbot_robot())
BALL_R = regulation_ball().radius_m
POSE, TILT = np.array([0.0, 0.0, 0.0]), 0.2


def seen(point: np.ndarray, side: Side) -> BallDetection:
    camera = T_court_from_camera(POSE, RIG, 0.0, TILT, side)
    intrinsics = RIG.left if side is Side.LEFT else RIG.right
    pixels, _ = project_points(point[None], camera, intrinsics)
    u, v = (float(c) for c in pixels[0])
    return BallDetection(
        centre_px=(u, v),
        radius_px=1.5,
        score=0.9,
        box_xywh=(0, 0, 3, 3),
        area_px=7,
        rho=1.0,
        delta=0.0,
    )


def test_two_balls_side_by_side_are_each_matched_with_their_own_image():
    # 7 m out, 0.3 m apart: the same row in both images, and each left ball has two right
    # candidates on it; only the disparity its monocular range predicts tells them apart.
    balls = [np.array([7.0, 0.15, BALL_R]), np.array([7.0, -0.15, BALL_R])]
    balls_left = balls[::-1]  # the right-hand ball first: its wrong partner comes first too
    left = [seen(b, Side.LEFT) for b in balls_left]
    right = [seen(b, Side.RIGHT) for b in balls]
    positions = locate_balls(left, right, POSE, RIG, 0.0, TILT, BALL_R)
    assert len(positions) == 2
    for truth, estimate in zip(balls_left, positions, strict=True):
        assert estimate.method.value == "stereo"
        assert estimate.position_m[:2] == pytest.approx(truth[:2], abs=0.05)
