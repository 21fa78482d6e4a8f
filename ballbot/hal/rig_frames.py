"""The stereo rig's frames: where each camera is, for a robot pose and the mount's angles.

Extrinsics chain the robot pose on the court, the pan and tilt joints and each camera's place
on the tilt bracket: T_court_from_cam = T_court_from_robot(pose) . T_robot_from_pan(pan) .
T_pan_from_tilt(tilt) . T_tilt_from_cam, the last from the rig's calibration. In the HAL because
both its backends (the kinematic robot's flat camera) and perception need them.
"""

from __future__ import annotations

import enum

import numpy as np

import ballbot.products as pr
import ballbot.transcendental as tm
from ballbot.hal.calibration import RigCalibration


class Side(enum.Enum):
    """Which camera of the stereo pair."""

    LEFT = "left"
    RIGHT = "right"


def rotation_z(angle_rad: float) -> np.ndarray:
    """Rotation matrix (3, 3) about z by ``angle_rad`` (counter-clockwise positive)."""
    c, s = tm.cos(angle_rad), tm.sin(angle_rad)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rotation_y(angle_rad: float) -> np.ndarray:
    """Rotation matrix (3, 3) about y by ``angle_rad``; positive pitches +x downwards."""
    c, s = tm.cos(angle_rad), tm.sin(angle_rad)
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
    return pr.matmul(pr.matmul(t_robot_from_pan, t_pan_from_tilt), t_tilt_from_cam)


def T_court_from_camera(
    pose_court: np.ndarray, rig: RigCalibration, pan_rad: float, tilt_rad: float, side: Side
) -> np.ndarray:
    """Optical frame of one camera in the court frame, (4, 4)."""
    return pr.matmul(
        T_court_from_robot(pose_court), T_robot_from_camera(rig, pan_rad, tilt_rad, side)
    )
