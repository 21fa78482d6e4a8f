"""Drawing detections onto images, for people (``ballbot detect --draw``, docs figures)."""

from __future__ import annotations

import cv2
import numpy as np

from ballbot.perception.ball_detector import DetectionTrace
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


VERDICT_BGR = {"ball": (0, 255, 0), "not yellow": (255, 128, 0), "not round": (0, 128, 255)}
OTHER_VERDICT_BGR = (0, 0, 255)  # too large, too small, leaks out


def draw_stages(
    image_bgr: np.ndarray, trace: DetectionTrace, detections: ImageDetections
) -> np.ndarray:
    """The ball detector stage by stage, like the paper's Fig. 9, as one 2x2 image.

    (a) the input with the searched region (below the horizon, outside the ignored pixels);
    (b) candidate pixels, whose colour could be a ball's; (c) the mean-shift posterized crops
    around them on a darkened input; (d) each flood-filled component outlined by its verdict
    (green ball, orange not yellow, blue-ish not round, red wrong size or part of something
    larger) and the detections boxed, with the court lines found.
    """
    thickness = max(1, round(image_bgr.shape[1] / 320))
    searched = image_bgr.copy()
    if detections.horizon_row is not None:
        row = round(detections.horizon_row)
        cv2.line(searched, (0, row), (searched.shape[1] - 1, row), HORIZON_BGR, thickness)
    candidates = np.zeros_like(image_bgr)
    if trace.candidates is not None:
        candidates[trace.candidates] = (255, 255, 255)
    posterized = (image_bgr * 0.35).astype(np.uint8)
    for (x, y, w, h), crop in trace.crops:
        posterized[y : y + h, x : x + w] = crop
    verdicts = (image_bgr * 0.6).astype(np.uint8)
    for contour, verdict in trace.components:
        colour = VERDICT_BGR.get(verdict, OTHER_VERDICT_BGR)
        cv2.drawContours(verdicts, [contour.astype(np.int32)], -1, colour, thickness)
    verdicts = draw_detections(verdicts, detections)
    panels = [
        _caption(searched, "(a) input, horizon"),
        _caption(candidates, "(b) candidate pixels"),
        _caption(posterized, "(c) mean shift on crops"),
        _caption(verdicts, "(d) components, detections"),
    ]
    return np.vstack([np.hstack(panels[:2]), np.hstack(panels[2:])])


def _caption(image: np.ndarray, text: str) -> np.ndarray:
    out = image.copy()
    scale = 0.35 * max(1.0, out.shape[1] / 320)
    origin = (4, out.shape[0] - 6)
    cv2.putText(out, text, origin, cv2.FONT_HERSHEY_SIMPLEX, scale, (0, 0, 0), 3, cv2.LINE_AA)
    cv2.putText(out, text, origin, cv2.FONT_HERSHEY_SIMPLEX, scale, (255, 255, 255), 1, cv2.LINE_AA)
    return out
