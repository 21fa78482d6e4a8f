"""One image as the filter sees it: the detections, the camera, what was computed from them."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ballbot.hal.calibration import CameraIntrinsics
from ballbot.perception.foreground import GroundView


@dataclass(slots=True)
class View:
    """One image's detections and camera, and what has been computed from them this update."""

    detected: np.ndarray
    T_robot_from_cam: np.ndarray
    intrinsics: CameraIntrinsics
    occluders: np.ndarray | None
    ground: GroundView | None = None
    band: np.ndarray | None = None  # segments above the horizon (net_band)
    scored: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None  # candidates, fit, x net

    @property
    def camera(self) -> tuple[np.ndarray, CameraIntrinsics]:
        """(T_robot_from_cam, intrinsics)."""
        return self.T_robot_from_cam, self.intrinsics
