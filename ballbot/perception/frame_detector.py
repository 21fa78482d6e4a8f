"""Both detectors on one image, with or without a calibration: what ``ballbot detect`` runs.

With the rig's calibration (and the mount's tilt) the horizon, the balls' plausible sizes per
row and the robot's own pickup come from the camera model. Without one (a photo from any
camera), the whole image is searched except black letterbox bars, and a ball may be any size
from 1.5 px to 6% of the image width in radius.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np

from ballbot.geometry import ballbot_robot, regulation_ball
from ballbot.hal.calibration import RigCalibration
from ballbot.hal.rig_frames import Side, T_court_from_camera
from ballbot.perception.ball_detector import (
    BallDetection,
    BallDetectorParams,
    DetectionTrace,
    detect_balls,
)
from ballbot.perception.ball_size import CameraSizeModel, PixelSizeModel
from ballbot.perception.camera import horizon_row
from ballbot.perception.court_lines import LineDetectorParams, detect_court_lines
from ballbot.perception.self_mask import self_mask


class ImageSizeMismatch(ValueError):
    """The image is not the size the calibration was made for."""


@dataclass(frozen=True, slots=True, kw_only=True)
class ImageDetections:
    """What one image shows.

    Attributes:
        balls: ball detections, best first.
        lines: (N, 4) line segments (u0, v0, u1, v1).
        horizon_row: the horizon used (None without a calibration).
    """

    balls: tuple[BallDetection, ...]
    lines: np.ndarray
    horizon_row: float | None

    def to_json(self) -> dict[str, Any]:
        """The balls, segments and horizon, rounded for a report (``ballbot detect --json``)."""
        return {
            "balls": [ball.to_json() for ball in self.balls],
            "lines": [[round(float(c), 1) for c in segment] for segment in self.lines],
            "horizon_row": None if self.horizon_row is None else round(self.horizon_row, 2),
        }


def letterbox_rows(
    image_bgr: np.ndarray, darkest: float = 50.0, flatness: float = 6.0, margin: int = 2
) -> np.ndarray:
    """(H, W) bool: black bars along the top and bottom edges.

    A bar is a run of rows from the edge that are dark (the edge row's median at most
    ``darkest``: an exposure boost lifts black to ~40) and flat (each row's 75th percentile
    within ``flatness`` of the edge row's, so sparse salt noise does not break the run), and
    ``margin`` rows beyond, where the bar's edge blurs into the picture.
    """
    gray = cv2.cvtColor(image_bgr, cv2.COLOR_BGR2GRAY)
    median = np.median(gray, axis=1)
    upper = np.percentile(gray, 75, axis=1)
    mask = np.zeros(gray.shape, bool)
    for rows in (np.arange(len(gray)), np.arange(len(gray))[::-1]):
        if median[rows[0]] > darkest:
            continue
        flat = upper[rows] <= upper[rows[0]] + flatness
        run = len(rows) if flat.all() else int(np.argmin(flat))
        if run:
            mask[rows[: run + margin]] = True
    return mask


def detect_image(
    image_bgr: np.ndarray,
    calibration: RigCalibration | None = None,
    *,
    tilt_rad: float = 0.0,
    pan_rad: float = 0.0,
    ball_params: BallDetectorParams | None = None,
    line_params: LineDetectorParams | None = None,
    trace: DetectionTrace | None = None,
) -> ImageDetections:
    """Run the ball and line detectors on a left-camera image.

    ``trace``, when given, is filled with the ball detector's intermediate stages.

    Raises:
        ImageSizeMismatch: a calibration is given and the image is another size.
    """
    ball_params = ball_params or BallDetectorParams()
    line_params = line_params or LineDetectorParams()
    height, width = image_bgr.shape[:2]
    if calibration is None:
        ignore = letterbox_rows(image_bgr)
        size = PixelSizeModel(1.5, 0.06 * width)
        balls = detect_balls(image_bgr, size, ball_params, ignore=ignore, trace=trace)
        lines = detect_court_lines(image_bgr, line_params, ignore=ignore)
        return ImageDetections(balls=tuple(balls), lines=lines, horizon_row=None)
    intrinsics = calibration.left
    if (width, height) != (intrinsics.width_px, intrinsics.height_px):
        raise ImageSizeMismatch(
            f"image is {width}x{height} but the calibration is for "
            f"{intrinsics.width_px}x{intrinsics.height_px}"
        )
    camera = T_court_from_camera(np.zeros(3), calibration, pan_rad, tilt_rad, Side.LEFT)
    horizon = horizon_row(intrinsics, tilt_rad)
    ignore = self_mask(ballbot_robot(), calibration, pan_rad, tilt_rad, Side.LEFT)
    size = CameraSizeModel(camera, intrinsics, regulation_ball().radius_m)
    balls = detect_balls(
        image_bgr, size, ball_params, horizon_row=horizon, ignore=ignore, trace=trace
    )
    lines = detect_court_lines(image_bgr, line_params, horizon_row=horizon, ignore=ignore)
    return ImageDetections(balls=tuple(balls), lines=lines, horizon_row=horizon)
