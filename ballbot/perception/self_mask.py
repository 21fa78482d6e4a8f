"""The part of each camera image where the robot sees itself (its pickup), from geometry.

The cameras look over the pickup, which fills the bottom of the image at the usual tilt; its
translucent plates make edges that look like court lines and colours that look like nothing on a
court. The detectors ignore this region: boxes around the pickup's parts, projected for the
mount's current pan and tilt.
"""

from __future__ import annotations

import itertools

import cv2
import numpy as np

from ballbot.geometry import Robot
from ballbot.hal.calibration import RigCalibration
from ballbot.hal.rig_frames import Side, T_robot_from_camera
from ballbot.perception.camera import project_points


def self_mask(
    robot: Robot,
    rig: RigCalibration,
    pan_rad: float,
    tilt_rad: float,
    side: Side,
    margin_px: int = 3,
) -> np.ndarray:
    """(H, W) bool: pixels showing the robot's pickup (dilated by ``margin_px``)."""
    intrinsics = rig.left if side is Side.LEFT else rig.right
    mask = np.zeros((intrinsics.height_px, intrinsics.width_px), np.uint8)
    t_robot_from_cam = T_robot_from_camera(rig, pan_rad, tilt_rad, side)
    for low, high in robot.pickup_boxes_m:
        corners = np.array(list(itertools.product(*zip(low, high, strict=True))))
        pixels, in_front = project_points(corners, t_robot_from_cam, intrinsics)
        if in_front.sum() >= 3:
            hull = cv2.convexHull(pixels[in_front].astype(np.float32))
            cv2.fillConvexPoly(mask, np.round(hull).astype(np.int32), 1)
    if margin_px > 0:
        mask = cv2.dilate(mask, np.ones((2 * margin_px + 1,) * 2, np.uint8))
    return mask.astype(bool)
