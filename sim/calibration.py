"""The rig's calibration, derived from the compiled MJCF cameras and mount joints.

This is what the real robot reads from its stereo calibration file; here it is read off the
model, so the stack's camera model and MuJoCo's renderer agree by construction (and
tests/perception/test_camera.py checks that they do, pixel for pixel).
"""

from __future__ import annotations

import mujoco
import numpy as np

from ballbot.hal.calibration import CameraIntrinsics, RigCalibration
from sim import names

# MuJoCo's camera frame (x right, y up, looking along -z) to OpenCV's optical frame
# (x right, y down, looking along +z): a half turn about x.
R_MJCAM_FROM_OPTICAL = np.diag([1.0, -1.0, -1.0])


def camera_intrinsics(model: mujoco.MjModel, camera: str) -> CameraIntrinsics:
    """Intrinsics of an MJCF camera defined by resolution, sensorsize and focalpixel."""
    cam = model.camera(camera)
    width, height = (int(v) for v in model.cam_resolution[cam.id])
    sensor_w, sensor_h = model.cam_sensorsize[cam.id]
    focal_x, focal_y, offset_x, offset_y = model.cam_intrinsic[cam.id]
    if sensor_w <= 0 or sensor_h <= 0:
        raise ValueError(f"camera {camera!r} needs sensorsize and focalpixel set")
    if offset_x != 0.0 or offset_y != 0.0:
        raise ValueError(f"camera {camera!r}: principal point offsets are not supported")
    k = np.array(
        [
            [focal_x / sensor_w * width, 0.0, (width - 1) / 2.0],
            [0.0, focal_y / sensor_h * height, (height - 1) / 2.0],
            [0.0, 0.0, 1.0],
        ]
    )
    return CameraIntrinsics(
        camera_matrix=k, distortion=np.zeros(5), width_px=width, height_px=height
    )


def _camera_in_parent(model: mujoco.MjModel, camera: str) -> np.ndarray:
    cam = model.camera(camera)
    rotation = np.zeros(9)
    mujoco.mju_quat2Mat(rotation, model.cam_quat[cam.id])
    t = np.eye(4)
    t[:3, :3] = rotation.reshape(3, 3) @ R_MJCAM_FROM_OPTICAL
    t[:3, 3] = model.cam_pos[cam.id]
    return t


def camera_pose(model: mujoco.MjModel, data: mujoco.MjData, camera: str) -> np.ndarray:
    """(4, 4) the camera's optical frame in the world (court) frame.

    As MuJoCo's kinematics last computed it (mj_forward or mj_step).
    """
    cam = model.camera(camera).id
    t = np.eye(4)
    t[:3, :3] = data.cam_xmat[cam].reshape(3, 3) @ R_MJCAM_FROM_OPTICAL
    t[:3, 3] = data.cam_xpos[cam]
    return t


def rig_calibration(model: mujoco.MjModel) -> RigCalibration:
    """The stereo rig's calibration as the compiled model defines it.

    Raises:
        ValueError: the pan or tilt body is rotated in its parent (the camera model assumes
            both are aligned with the robot frame at zero angles).
    """
    for body in (names.PAN_BODY, names.TILT_BODY):
        if not np.allclose(model.body(body).quat, (1.0, 0.0, 0.0, 0.0)):
            raise ValueError(f"mount body {body!r} must not be rotated in its parent")
    t_tilt_from_left = _camera_in_parent(model, names.CAMERA_LEFT)
    t_tilt_from_right = _camera_in_parent(model, names.CAMERA_RIGHT)
    t_right_from_left = np.linalg.inv(t_tilt_from_right) @ t_tilt_from_left
    return RigCalibration(
        left=camera_intrinsics(model, names.CAMERA_LEFT),
        right=camera_intrinsics(model, names.CAMERA_RIGHT),
        pan_joint_in_robot_m=model.body(names.PAN_BODY).pos.copy(),
        tilt_joint_in_pan_m=model.body(names.TILT_BODY).pos.copy(),
        T_tilt_from_left=t_tilt_from_left,
        stereo_R=t_right_from_left[:3, :3],
        stereo_T_m=t_right_from_left[:3, 3],
    )
