"""A camera that sees a flat, empty court: the ground plane warped through a homography.

The kinematic robot's frames come from here: court lines where the camera model says they are,
the run-off and fence colour beyond, sky above the horizon. No net, balls or lighting; it is a
fast stand-in for the twin's renderer in tests of the stack's geometry.
"""

from __future__ import annotations

import cv2
import numpy as np

from ballbot.court_raster import SurfaceColours, court_texture
from ballbot.geometry import Court
from ballbot.hal.calibration import CameraIntrinsics

DEFAULT_COLOURS = SurfaceColours(
    court_rgb=(0.24, 0.42, 0.30), runoff_rgb=(0.24, 0.42, 0.30), line_rgb=(0.93, 0.93, 0.92)
)
SKY_BGR = (215, 190, 160)
FENCE_BGR = (28, 43, 18)


class FlatCourtCamera:
    """Renders BGR views of the court's ground plane for any camera pose.

    Args:
        court: whose lines to draw.
        colours: court, run-off and line colours.
        texel_m: resolution of the top-down raster the views are warped from.
    """

    def __init__(
        self, court: Court, colours: SurfaceColours = DEFAULT_COLOURS, texel_m: float = 0.02
    ) -> None:
        half_x, half_y = court.area_half_extent_m
        rgb = court_texture(court, colours, half_extent_m=(half_x, half_y), texel_m=texel_m)
        self._raster_bgr = np.ascontiguousarray(rgb[:, :, ::-1])
        # Court (x, y, 1) -> raster (column, row, 1), pixel centres at integers.
        self._raster_from_ground = np.array(
            [
                [1.0 / texel_m, 0.0, half_x / texel_m - 0.5],
                [0.0, -1.0 / texel_m, half_y / texel_m - 0.5],
                [0.0, 0.0, 1.0],
            ]
        )

    def render(self, T_court_from_cam: np.ndarray, intrinsics: CameraIntrinsics) -> np.ndarray:
        """What the camera sees: (H, W, 3) BGR uint8. Distortion is not applied."""
        k = intrinsics.camera_matrix
        r_cc = T_court_from_cam[:3, :3].T  # court -> camera rotation
        t_cc = -r_cc @ T_court_from_cam[:3, 3]
        img_from_ground = k @ np.column_stack([r_cc[:, 0], r_cc[:, 1], t_cc])
        img_from_raster = img_from_ground @ np.linalg.inv(self._raster_from_ground)
        size = (intrinsics.width_px, intrinsics.height_px)
        image = cv2.warpPerspective(
            self._raster_bgr,
            img_from_raster,
            size,
            flags=cv2.INTER_LINEAR,
            borderMode=cv2.BORDER_CONSTANT,
            borderValue=FENCE_BGR,
        )
        image[~self._sees_ground(T_court_from_cam, k, size)] = SKY_BGR
        return image

    @staticmethod
    def _sees_ground(T_court_from_cam: np.ndarray, k: np.ndarray, size: tuple) -> np.ndarray:
        """(H, W) bool: pixels whose ray goes down, so it meets the ground in front."""
        width, height = size
        u, v = np.meshgrid(np.arange(width, dtype=float), np.arange(height, dtype=float))
        rays_cam = np.linalg.inv(k) @ np.stack([u.ravel(), v.ravel(), np.ones(u.size)])
        down = (T_court_from_cam[2, :3] @ rays_cam).reshape(height, width)
        return down < -1e-6
