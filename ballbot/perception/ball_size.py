"""How big a ball can look at an image row: from the camera model, or one range without it.

The ball detector (ball_detector.py) refuses blobs of a size no ball can have where they are:
a ball on the court centred at image row v lies at a distance the camera model gives (the
ray through the row meets the plane z = ball radius), and is about f R / D pixels in radius
there (paper §VI-A, "size from the camera model").
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

import ballbot.products as pr
from ballbot.hal.calibration import CameraIntrinsics
from ballbot.perception.camera import backproject_to_plane


class BallSizeModel(Protocol):
    """How big a ball can look at an image row."""

    def radius_range_px(self, row: float) -> tuple[float, float]:
        """(smallest, largest) plausible image radius of a ball centred at ``row``."""
        ...


@dataclass(frozen=True, slots=True)
class PixelSizeModel:
    """Without a calibration: one pixel-radius range for the whole image."""

    min_radius_px: float = 1.0
    max_radius_px: float = 30.0

    def radius_range_px(self, row: float) -> tuple[float, float]:
        """The fixed range."""
        return self.min_radius_px, self.max_radius_px


class CameraSizeModel:
    """From the camera model: a ball on the court centred at row v is at a known distance.

    The row's ray (at the centre column) meets the plane z = ball radius at distance D; the
    ball's image radius is then about f R / D. The range allows for balls off the centre
    column, in the air, or partly hidden: [low x, high x] that, plus or minus ``slack_px``.
    """

    def __init__(
        self,
        T_court_from_cam: np.ndarray,
        intrinsics: CameraIntrinsics,
        ball_radius_m: float,
        *,
        low: float = 0.45,
        high: float = 1.8,
        slack_px: float = 1.2,
    ) -> None:
        rows = np.arange(intrinsics.height_px, dtype=float)
        pixels = np.column_stack([np.full_like(rows, intrinsics.cx_px), rows])
        centres, hit = backproject_to_plane(pixels, T_court_from_cam, intrinsics, ball_radius_m)
        distance = pr.norm_rows(centres - T_court_from_cam[:3, 3])
        expected = np.where(hit, intrinsics.fx_px * ball_radius_m / distance, 0.0)
        self._low = np.maximum(expected * low - slack_px, 0.5)
        self._high = np.where(hit, expected * high + slack_px, 0.0)

    def radius_range_px(self, row: float) -> tuple[float, float]:
        """The range at ``row`` (nothing fits above the horizon)."""
        i = int(np.clip(round(row), 0, len(self._low) - 1))
        return float(self._low[i]), float(self._high[i])
