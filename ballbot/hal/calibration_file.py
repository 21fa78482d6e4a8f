"""Rig calibration files in OpenCV's FileStorage format (YAML), as stereoCalibrate leaves them.

Keys: ``image_width``, ``image_height``, ``camera_matrix_left`` / ``_right`` (3x3),
``distortion_left`` / ``_right`` (1x5: k1 k2 p1 p2 k3), ``R`` and ``T`` (x_right = R x_left + T,
metres), plus the mount geometry the robot adds: ``pan_joint_in_robot`` (3), ``tilt_joint_in_pan``
(3) and ``T_tilt_from_left`` (4x4). Any OpenCV tool reads the first part; ``cv::stereoRectify``
takes it as it is.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from ballbot.config import ConfigError
from ballbot.hal.calibration import CameraIntrinsics, RigCalibration


def save_rig_calibration(path: Path | str, rig: RigCalibration) -> None:
    """Write ``rig`` to ``path`` (YAML). Raises OSError if it cannot be written."""
    path = Path(path)
    storage = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    if not storage.isOpened():
        raise OSError(f"cannot write calibration file {path}")
    storage.write("image_width", rig.left.width_px)
    storage.write("image_height", rig.left.height_px)
    for side, intrinsics in (("left", rig.left), ("right", rig.right)):
        storage.write(f"camera_matrix_{side}", intrinsics.camera_matrix)
        storage.write(f"distortion_{side}", intrinsics.distortion.reshape(1, 5))
    storage.write("R", rig.stereo_R)
    storage.write("T", rig.stereo_T_m.reshape(3, 1))
    storage.write("pan_joint_in_robot", rig.pan_joint_in_robot_m.reshape(3, 1))
    storage.write("tilt_joint_in_pan", rig.tilt_joint_in_pan_m.reshape(3, 1))
    storage.write("T_tilt_from_left", rig.T_tilt_from_left)
    storage.release()


def load_rig_calibration(path: Path | str) -> RigCalibration:
    """Read a rig calibration.

    Raises:
        ConfigError: the file is missing, not FileStorage, or a key is missing or malformed;
            the message names the file and the key.
    """
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{path}: no such calibration file")
    try:
        storage = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    except cv2.error as error:
        raise ConfigError(f"{path}: not an OpenCV calibration file ({error.msg})") from None
    try:
        width, height = (
            int(_number(storage, path, key)) for key in ("image_width", "image_height")
        )
        sides = [
            CameraIntrinsics(
                camera_matrix=_matrix(storage, path, f"camera_matrix_{s}", 9).reshape(3, 3),
                distortion=_matrix(storage, path, f"distortion_{s}", 5),
                width_px=width,
                height_px=height,
            )
            for s in ("left", "right")
        ]
        return RigCalibration(
            left=sides[0],
            right=sides[1],
            pan_joint_in_robot_m=_matrix(storage, path, "pan_joint_in_robot", 3),
            tilt_joint_in_pan_m=_matrix(storage, path, "tilt_joint_in_pan", 3),
            T_tilt_from_left=_matrix(storage, path, "T_tilt_from_left", 16).reshape(4, 4),
            stereo_R=_matrix(storage, path, "R", 9).reshape(3, 3),
            stereo_T_m=_matrix(storage, path, "T", 3),
        )
    except ValueError as error:
        raise ConfigError(f"{path}: {error}") from None
    finally:
        storage.release()


def _node(storage: cv2.FileStorage, path: Path, key: str) -> cv2.FileNode:
    node = storage.getNode(key)
    if node.empty():
        raise ConfigError(f"{path}: missing key '{key}'")
    return node


def _number(storage: cv2.FileStorage, path: Path, key: str) -> float:
    node = _node(storage, path, key)
    if not node.isReal() and not node.isInt():
        raise ConfigError(f"{path}: key '{key}' must be a number")
    return node.real()


def _matrix(storage: cv2.FileStorage, path: Path, key: str, size: int) -> np.ndarray:
    value = _node(storage, path, key).mat()
    if value is None or value.size != size:
        raise ConfigError(f"{path}: key '{key}' must be a matrix of {size} numbers")
    return value.astype(float).reshape(-1)
