"""Pinhole camera model of the pan/tilt stereo rig: extrinsics and projection.

Extrinsics chain the robot pose on the court, the pan and tilt joints and each camera's place
on the tilt bracket: T_court_from_cam = T_court_from_robot(pose) . T_robot_from_pan(pan) .
T_pan_from_tilt(tilt) . T_tilt_from_cam. Projection is OpenCV's model (pinhole plus radial and
tangential distortion), written in numpy so it vectorizes over points.
"""

from __future__ import annotations

import enum

import numpy as np

from ballbot.hal.calibration import CameraIntrinsics, RigCalibration


class Side(enum.Enum):
    """Which camera of the stereo pair."""

    LEFT = "left"
    RIGHT = "right"


def rotation_z(angle_rad: float) -> np.ndarray:
    """Rotation matrix (3, 3) about z by ``angle_rad`` (counter-clockwise positive)."""
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rotation_y(angle_rad: float) -> np.ndarray:
    """Rotation matrix (3, 3) about y by ``angle_rad``; positive pitches +x downwards."""
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def transform(rotation: np.ndarray, translation: np.ndarray) -> np.ndarray:
    """Homogeneous transform (4, 4) from a rotation (3, 3) and a translation (3,)."""
    t = np.eye(4)
    t[:3, :3] = rotation
    t[:3, 3] = translation
    return t


def T_court_from_robot(pose_court: np.ndarray) -> np.ndarray:
    """Robot frame in the court frame for a pose (3,): x_m, y_m, theta_rad (rear-axle centre)."""
    x_m, y_m, theta_rad = (float(v) for v in pose_court)
    return transform(rotation_z(theta_rad), np.array([x_m, y_m, 0.0]))


def T_robot_from_camera(
    rig: RigCalibration, pan_rad: float, tilt_rad: float, side: Side
) -> np.ndarray:
    """Optical frame of one camera in the robot frame, (4, 4), for given mount angles."""
    t_robot_from_pan = transform(rotation_z(pan_rad), rig.pan_joint_in_robot_m)
    t_pan_from_tilt = transform(rotation_y(tilt_rad), rig.tilt_joint_in_pan_m)
    t_tilt_from_cam = rig.T_tilt_from_left if side is Side.LEFT else rig.T_tilt_from_right()
    return t_robot_from_pan @ t_pan_from_tilt @ t_tilt_from_cam


def T_court_from_camera(
    pose_court: np.ndarray, rig: RigCalibration, pan_rad: float, tilt_rad: float, side: Side
) -> np.ndarray:
    """Optical frame of one camera in the court frame, (4, 4)."""
    return T_court_from_robot(pose_court) @ T_robot_from_camera(rig, pan_rad, tilt_rad, side)


def distort(normalized: np.ndarray, distortion: np.ndarray) -> np.ndarray:
    """Apply OpenCV's radial-tangential distortion to normalized image points (N, 2)."""
    k1, k2, p1, p2, k3 = distortion
    x, y = normalized[:, 0], normalized[:, 1]
    r2 = x * x + y * y
    radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
    x_d = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x)
    y_d = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y
    return np.stack([x_d, y_d], axis=1)


def project_points(
    points_court: np.ndarray,
    T_court_from_cam: np.ndarray,
    intrinsics: CameraIntrinsics,
) -> tuple[np.ndarray, np.ndarray]:
    """Project court-frame points into pixels.

    Args:
        points_court: (N, 3) points, metres, court frame.
        T_court_from_cam: (4, 4) optical frame in the court frame.
        intrinsics: the camera's intrinsics.

    Returns:
        (pixels, in_front): pixels (N, 2) as (u, v) with OpenCV's convention (pixel centres at
        integers), and a boolean (N,) mask of points in front of the camera (z > 1 cm). Pixels
        of points behind the camera are NaN. Points outside the image are not masked.
    """
    points = np.asarray(points_court, dtype=float).reshape(-1, 3)
    r = T_court_from_cam[:3, :3]
    t = T_court_from_cam[:3, 3]
    points_cam = (points - t) @ r  # r.T @ (p - t) for each row
    in_front = points_cam[:, 2] > 0.01
    z = np.where(in_front, points_cam[:, 2], np.nan)
    normalized = points_cam[:, :2] / z[:, None]
    if np.any(intrinsics.distortion):
        normalized = distort(normalized, intrinsics.distortion)
    k = intrinsics.camera_matrix
    u = k[0, 0] * normalized[:, 0] + k[0, 1] * normalized[:, 1] + k[0, 2]
    v = k[1, 1] * normalized[:, 1] + k[1, 2]
    return np.stack([u, v], axis=1), in_front
