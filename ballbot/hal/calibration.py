"""Calibration of the pan/tilt stereo rig, as the HAL reports it.

The real robot reads it from a stereo calibration (OpenCV's camera matrix, distortion, image
size and stereo R, T) plus the mount's geometry; the sim derives it from the MJCF cameras. The
camera model in ``ballbot.perception.camera`` turns it into projections.

Frames: ``robot`` (rear-axle centre on the ground, x forward, z up), ``pan`` (rotates about
the robot's z at the pan joint), ``tilt`` (rotates about the pan frame's y at the tilt joint),
and each camera's optical frame in OpenCV's convention (x right, y down, z forward).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import ballbot.products as pr
from ballbot.geometry import Robot as RobotGeometry

# Optical frame (x right, y down, z forward) of a camera looking along its parent's +x
# (x forward, y left, z up): the columns are the optical axes in the parent frame.
R_TILT_FROM_OPTICAL = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


MAX_IMAGE_SIDE_PX = 16384  # the largest image side any camera or photo is taken to have
MAX_FOCAL_IMAGES = 100  # a focal length of 100 image widths is a 0.6 degree telescope
MAX_DISTORTION = 1000.0  # OpenCV's fits stay within tens even for fisheyes; 1e10 is garbage


def _said(array: np.ndarray) -> str:
    """An array on one line, for an error message."""
    return str(np.round(np.asarray(array, dtype=float), 6).tolist())


def _frozen_array(value: np.ndarray, shape: tuple[int, ...], name: str) -> np.ndarray:
    array = np.array(value, dtype=float)
    if array.shape != shape or not np.all(np.isfinite(array)):
        raise ValueError(f"{name} must be a finite array of shape {shape}, got {_said(array)}")
    array.setflags(write=False)
    return array


def _is_rotation(r: np.ndarray) -> bool:
    """Orthonormal with determinant +1 (a reflection is not a rotation)."""
    det = pr.dot_rows(r[0], np.cross(r[1], r[2]))
    return bool(np.allclose(pr.matmul(r, r.T), np.eye(3), atol=1e-6) and det > 0.0)


@dataclass(frozen=True, slots=True, kw_only=True)
class CameraIntrinsics:
    """Pinhole intrinsics with OpenCV's distortion model.

    Attributes:
        camera_matrix: (3, 3) [[fx, 0, cx], [0, fy, cy], [0, 0, 1]] in pixels, with pixel
            centres at integer coordinates (OpenCV's convention).
        distortion: (5,) k1, k2, p1, p2, k3.
        width_px: image width.
        height_px: image height.
    """

    camera_matrix: np.ndarray
    distortion: np.ndarray
    width_px: int
    height_px: int

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "camera_matrix", _frozen_array(self.camera_matrix, (3, 3), "camera_matrix")
        )
        object.__setattr__(self, "distortion", _frozen_array(self.distortion, (5,), "distortion"))
        k = self.camera_matrix
        if np.abs(self.distortion).max() > MAX_DISTORTION:
            raise ValueError(
                f"distortion coefficients beyond +-{MAX_DISTORTION:g}: {_said(self.distortion)}"
            )
        if max(k[0, 0], k[1, 1]) > MAX_FOCAL_IMAGES * max(self.width_px, self.height_px):
            raise ValueError(
                f"focal length {max(k[0, 0], k[1, 1]):g} px is over {MAX_FOCAL_IMAGES} image "
                f"widths: not a camera"
            )
        if not (k[0, 0] > 0 and k[1, 1] > 0 and k[2, 2] == 1.0):
            raise ValueError(
                f"camera_matrix needs positive focal lengths and K[2,2] = 1, got {_said(k)}"
            )
        if not (0 < self.width_px <= MAX_IMAGE_SIDE_PX and 0 < self.height_px <= MAX_IMAGE_SIDE_PX):
            raise ValueError(
                f"image size must be 1 to {MAX_IMAGE_SIDE_PX} px a side, "
                f"got {self.width_px}x{self.height_px}"
            )

    @property
    def fx_px(self) -> float:
        """Horizontal focal length."""
        return float(self.camera_matrix[0, 0])

    @property
    def fy_px(self) -> float:
        """Vertical focal length."""
        return float(self.camera_matrix[1, 1])

    @property
    def cx_px(self) -> float:
        """Principal point, column."""
        return float(self.camera_matrix[0, 2])

    @property
    def cy_px(self) -> float:
        """Principal point, row."""
        return float(self.camera_matrix[1, 2])


def pinhole_intrinsics(focal_px: float, width_px: int, height_px: int) -> CameraIntrinsics:
    """Distortion-free intrinsics with the principal point at the image centre."""
    k = np.array(
        [
            [focal_px, 0.0, (width_px - 1) / 2.0],
            [0.0, focal_px, (height_px - 1) / 2.0],
            [0.0, 0.0, 1.0],
        ]
    )
    return CameraIntrinsics(
        camera_matrix=k, distortion=np.zeros(5), width_px=width_px, height_px=height_px
    )


@dataclass(frozen=True, slots=True, kw_only=True)
class RigCalibration:
    """Intrinsics of both cameras and the geometry of the mount that carries them.

    Attributes:
        left: intrinsics of the left camera.
        right: intrinsics of the right camera.
        pan_joint_in_robot_m: (3,) pan joint origin in the robot frame.
        tilt_joint_in_pan_m: (3,) tilt joint origin in the pan frame.
        T_tilt_from_left: (4, 4) left optical frame in the tilt frame.
        stereo_R: (3, 3) OpenCV's stereo rotation, x_right = R x_left + T.
        stereo_T_m: (3,) OpenCV's stereo translation.
    """

    left: CameraIntrinsics
    right: CameraIntrinsics
    pan_joint_in_robot_m: np.ndarray
    tilt_joint_in_pan_m: np.ndarray
    T_tilt_from_left: np.ndarray
    stereo_R: np.ndarray
    stereo_T_m: np.ndarray

    def __post_init__(self) -> None:
        for name, shape in (
            ("pan_joint_in_robot_m", (3,)),
            ("tilt_joint_in_pan_m", (3,)),
            ("T_tilt_from_left", (4, 4)),
            ("stereo_R", (3, 3)),
            ("stereo_T_m", (3,)),
        ):
            object.__setattr__(self, name, _frozen_array(getattr(self, name), shape, name))
        if not _is_rotation(self.stereo_R):
            raise ValueError(f"stereo_R must be a rotation matrix, got {_said(self.stereo_R)}")
        rigid = self.T_tilt_from_left
        if not (_is_rotation(rigid[:3, :3]) and np.allclose(rigid[3], (0.0, 0.0, 0.0, 1.0))):
            raise ValueError(f"T_tilt_from_left must be a rigid transform, got {_said(rigid)}")

    @property
    def baseline_m(self) -> float:
        """Distance between the two optical centres."""
        return pr.norm_rows(self.stereo_T_m)

    def T_tilt_from_right(self) -> np.ndarray:
        """Right optical frame in the tilt frame, (4, 4), from the left one and stereo R, T."""
        T_left_from_right = np.eye(4)  # the rigid inverse: R^T, -R^T T
        T_left_from_right[:3, :3] = self.stereo_R.T
        T_left_from_right[:3, 3] = -pr.matmul(self.stereo_R.T, self.stereo_T_m)
        return pr.matmul(self.T_tilt_from_left, T_left_from_right)


def ideal_rig_calibration(robot: RobotGeometry) -> RigCalibration:
    """The rig as designed (ballbot.geometry): distortion-free PS Eyes on the tilt axis.

    Both camera centres sit on the tilt axis, which crosses the pan axis at
    ``robot.mount_position_m``; the cameras look along the tilt frame's +x, half the stereo
    baseline to either side. The real robot replaces this with its stereo calibration.
    """
    focal = robot.focal_length_px
    intrinsics = pinhole_intrinsics(focal, robot.image_width_px, robot.image_height_px)
    t_tilt_from_left = np.eye(4)
    t_tilt_from_left[:3, :3] = R_TILT_FROM_OPTICAL
    t_tilt_from_left[:3, 3] = (0.0, robot.stereo_baseline_m / 2.0, 0.0)
    return RigCalibration(
        left=intrinsics,
        right=intrinsics,
        pan_joint_in_robot_m=np.array(robot.mount_position_m),
        tilt_joint_in_pan_m=np.zeros(3),
        T_tilt_from_left=t_tilt_from_left,
        stereo_R=np.eye(3),
        stereo_T_m=np.array([-robot.stereo_baseline_m, 0.0, 0.0]),
    )
