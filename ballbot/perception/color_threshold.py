"""The paper's baseline: naive colour thresholding (§VI-B: "only useful ... within 1-2 m").

A fixed HSV box for a well-lit optic yellow, a morphological opening against speckle, and the
largest remaining blob is the ball. What a first attempt looks like; kept for comparison.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from ballbot.perception.ball_detector import BallDetection


@dataclass(frozen=True, slots=True, kw_only=True)
class ThresholdParams:
    """The HSV box (OpenCV units) and the smallest blob that counts."""

    lower_hsv: tuple[int, int, int] = (25, 110, 130)
    upper_hsv: tuple[int, int, int] = (45, 255, 255)
    open_px: int = 3
    min_radius_px: float = 2.5


def detect_ball_by_threshold(
    image_bgr: np.ndarray, params: ThresholdParams = ThresholdParams()
) -> list[BallDetection]:
    """The largest blob inside the HSV box, as a one-element list (or empty)."""
    hsv = cv2.cvtColor(image_bgr, cv2.COLOR_BGR2HSV)
    mask = cv2.inRange(hsv, np.array(params.lower_hsv), np.array(params.upper_hsv))
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (params.open_px, params.open_px))
    mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, kernel)
    contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    if not contours:
        return []
    largest = max(contours, key=cv2.contourArea)
    (u, v), radius = cv2.minEnclosingCircle(largest)
    if radius < params.min_radius_px:
        return []
    x, y, w, h = cv2.boundingRect(largest)
    area = int(cv2.contourArea(largest))
    fill = area / (math.pi * radius * radius) if radius > 0 else 0.0
    return [
        BallDetection(
            centre_px=(float(u), float(v)),
            radius_px=float(radius),
            score=float(min(1.0, fill)),
            box_xywh=(x, y, w, h),
            area_px=area,
            rho=1.0,
            delta=max(0.0, 1.0 - fill),
        )
    ]
