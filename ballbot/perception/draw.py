"""Drawing detections onto images, for people (``ballbot detect --draw``, docs figures)."""

from __future__ import annotations

import cv2
import numpy as np

from ballbot.perception.frame_detector import ImageDetections

BALL_BGR = (0, 0, 255)
LINE_BGR = (255, 0, 255)
HORIZON_BGR = (255, 200, 0)


def draw_detections(image_bgr: np.ndarray, detections: ImageDetections) -> np.ndarray:
    """A copy of the image with balls (red boxes and scores), lines and the horizon."""
    out = image_bgr.copy()
    thickness = max(1, round(out.shape[1] / 320))
    if detections.horizon_row is not None:
        row = round(detections.horizon_row)
        cv2.line(out, (0, row), (out.shape[1] - 1, row), HORIZON_BGR, 1)
    for u0, v0, u1, v1 in np.round(detections.lines).astype(int):
        cv2.line(out, (u0, v0), (u1, v1), LINE_BGR, thickness)
    for ball in detections.balls:
        x, y, w, h = ball.box_xywh
        cv2.rectangle(out, (x - 2, y - 2), (x + w + 1, y + h + 1), BALL_BGR, thickness)
        cv2.putText(
            out,
            f"{ball.score:.2f}",
            (x, max(8, y - 4)),
            cv2.FONT_HERSHEY_SIMPLEX,
            0.3 * thickness,
            BALL_BGR,
            1,
            cv2.LINE_AA,
        )
    return out
