"""Chessboard photos from the twin's stereo rig: the calibration check's renders.

The car (models/car) stands at the origin, mount at zero, and a chessboard
(models/chessboard) on a mocap frame is held at known poses in front of its stereo
cameras; each pose is rendered by both cameras through the twin's own renderer
(``sim.rendering.StereoRenderer``: the MJCF cameras' intrinsics, baseline and 320x240
size). ``ballbot calibrate stereo`` on these images must measure the rig the model defines
(``sim.calibration.rig_calibration``); ``scripts/chessboard_views.py`` writes a set to a
folder to try the command on.

Poses are in the left camera's optical frame (x right, y down, z forward), ``T_left_from_board``
with the board frame of ``ballbot.hal.chessboard`` (origin at the first inner corner, z into
the board).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import mujoco
import numpy as np
from dm_control import mjcf

from ballbot.hal.calibration import CameraIntrinsics, RigCalibration
from ballbot.hal.chessboard import Chessboard, board_image
from ballbot.hal.rig_frames import transform
from sim import names
from sim.calibration import camera_pose, rig_calibration
from sim.rendering import StereoRenderer
from sim.scene import model_path

PX_PER_SQUARE = 32  # texels to a square: sharper than any camera pixel at 0.5 m
MARGIN_SQUARES = 1
IMAGE_MARGIN_PX = 6.0  # every corner this far inside both images, so the whole board shows

# The board face (plane +z up, picture row 0 at +y) in the board frame (y down, z into it):
# a half turn about x, centred on the corners' grid.
R_BOARD_FROM_FACE = np.diag([1.0, -1.0, -1.0])


@dataclass(frozen=True, slots=True, kw_only=True)
class BoardView:
    """One way of holding the board, relative to the rig.

    Attributes:
        depth_m: the grid's centre ahead of the cameras (along the left optical axis).
        right_m: its centre right of the point midway between the cameras.
        down_m: its centre below the cameras' axes.
        tilt_deg: turned about the board's x (its top edge away from the cameras, positive).
        turn_deg: turned about the board's y.
        roll_deg: turned in its own plane.
    """

    depth_m: float
    right_m: float = 0.0
    down_m: float = 0.0
    tilt_deg: float = 0.0
    turn_deg: float = 0.0
    roll_deg: float = 0.0


# Eighteen views as a careful person takes them: near and far, high and low, and the board
# turned 20-40 degrees every way (fronto-parallel views alone leave the focal length free).
VIEWS = (
    BoardView(depth_m=0.45),
    BoardView(depth_m=0.55, roll_deg=12.0),
    BoardView(depth_m=0.65, right_m=0.03, down_m=0.06),
    BoardView(depth_m=0.50, tilt_deg=35.0),
    BoardView(depth_m=0.50, tilt_deg=-35.0),
    BoardView(depth_m=0.50, turn_deg=35.0),
    BoardView(depth_m=0.50, turn_deg=-35.0),
    BoardView(depth_m=0.50, tilt_deg=25.0, turn_deg=25.0, roll_deg=10.0),
    BoardView(depth_m=0.50, tilt_deg=-25.0, turn_deg=-25.0, roll_deg=-10.0),
    BoardView(depth_m=0.50, tilt_deg=25.0, turn_deg=-25.0),
    BoardView(depth_m=0.50, tilt_deg=-25.0, turn_deg=25.0),
    BoardView(depth_m=0.60, down_m=-0.09, tilt_deg=20.0),
    BoardView(depth_m=0.60, down_m=0.09, tilt_deg=-20.0),
    BoardView(depth_m=0.60, right_m=-0.05, turn_deg=30.0),
    BoardView(depth_m=0.60, right_m=0.05, turn_deg=-30.0),
    BoardView(depth_m=0.55, down_m=0.05, tilt_deg=15.0, turn_deg=-20.0, roll_deg=-20.0),
    BoardView(depth_m=0.55, down_m=-0.05, tilt_deg=-15.0, turn_deg=20.0, roll_deg=20.0),
    BoardView(depth_m=0.65, right_m=0.03, tilt_deg=30.0, turn_deg=10.0),
)


def _rotation(view: BoardView) -> np.ndarray:
    rx, ry, rz = (math.radians(a) for a in (view.tilt_deg, view.turn_deg, view.roll_deg))
    return (
        cv2.Rodrigues(np.array([0.0, ry, 0.0]))[0]
        @ cv2.Rodrigues(np.array([rx, 0.0, 0.0]))[0]
        @ cv2.Rodrigues(np.array([0.0, 0.0, rz]))[0]
    )


def T_left_from_board(view: BoardView, board: Chessboard, rig: RigCalibration) -> np.ndarray:
    """(4, 4) the board frame in the left optical frame for a view."""
    midway = -rig.stereo_R.T @ rig.stereo_T_m / 2.0  # halfway to the right camera's centre
    centre = midway + np.array([view.right_m, view.down_m, view.depth_m])
    rotation = _rotation(view)
    return transform(rotation, centre - rotation @ board.grid_centre_m())


def _project(points: np.ndarray, T_cam_from_board: np.ndarray, camera: CameraIntrinsics):
    rvec = cv2.Rodrigues(T_cam_from_board[:3, :3])[0]
    pixels, _ = cv2.projectPoints(
        points.astype(float), rvec, T_cam_from_board[:3, 3], camera.camera_matrix, camera.distortion
    )
    return pixels.reshape(-1, 2)


def board_corners_px(
    T_left_from_board: np.ndarray, board: Chessboard, rig: RigCalibration
) -> tuple[np.ndarray, np.ndarray]:
    """((N, 2), (N, 2)): where the board's inner corners fall in the left and right images."""
    T_right_from_left = transform(rig.stereo_R, rig.stereo_T_m)
    points = board.object_points()
    return (
        _project(points, T_left_from_board, rig.left),
        _project(points, T_right_from_left @ T_left_from_board, rig.right),
    )


def fits_both_images(T_left_from_board: np.ndarray, board: Chessboard, rig: RigCalibration) -> bool:
    """Whether every inner corner falls ``IMAGE_MARGIN_PX`` inside both images."""
    size = np.array([rig.left.width_px, rig.left.height_px], dtype=float)
    return all(
        bool(np.all((px >= IMAGE_MARGIN_PX) & (px <= size - 1.0 - IMAGE_MARGIN_PX)))
        for px in board_corners_px(T_left_from_board, board, rig)
    )


def compile_chessboard_scene(board: Chessboard) -> mujoco.MjModel:
    """The car at the origin (mount at zero) and ``board`` on a mocap frame, its picture on.

    The twin's render settings (no shadows, no multisampling, the cameras' 320x240) under a
    plain headlight: a board held indoors.
    """
    root = mjcf.RootElement(model="chessboard_scene")
    root.compiler.angle = "radian"
    root.visual.quality.shadowsize = 0
    root.visual.quality.offsamples = 0
    root.visual.headlight.ambient = (0.45, 0.45, 0.45)
    root.visual.headlight.diffuse = (0.55, 0.55, 0.55)
    root.visual.headlight.specular = (0.0, 0.0, 0.0)
    root.statistic.extent = 2.0  # znear 2 cm, zfar 100 m
    root.asset.add(
        "texture", name="sky", type="skybox", builtin="gradient", rgb1=(0.55, 0.55, 0.6),
        rgb2=(0.3, 0.3, 0.32), width=64, height=64,
    )  # fmt: skip
    root.worldbody.attach(mjcf.from_path(model_path(names.CAR)))
    chessboard = mjcf.from_path(model_path(names.CHESSBOARD))
    width_m, height_m = board.picture_size_m(MARGIN_SQUARES)
    chessboard.find("geom", "face").size = (width_m / 2.0, height_m / 2.0, 0.01)
    backing = chessboard.find("geom", "backing")
    backing.size = (width_m / 2.0, height_m / 2.0, backing.size[2])
    picture = board_image(board, px_per_square=PX_PER_SQUARE, margin_squares=MARGIN_SQUARES)
    texture = chessboard.asset.find("texture", "board")
    texture.height, texture.width = picture.shape
    frame = root.worldbody.attach(chessboard)
    frame.mocap = "true"
    model = mujoco.MjModel.from_xml_string(root.to_xml_string(), root.get_assets())
    _write_picture(model, picture)
    return model


def _write_picture(model: mujoco.MjModel, picture: np.ndarray) -> None:
    tex_id = model.texture(names.CHESSBOARD_TEXTURE).id
    rgb = np.repeat(picture[:, :, None], 3, axis=2)
    if (model.tex_height[tex_id], model.tex_width[tex_id], model.tex_nchannel[tex_id]) != rgb.shape:
        raise RuntimeError(f"the board's texture is not the {rgb.shape} of its picture")
    start = int(model.tex_adr[tex_id])
    model.tex_data[start : start + rgb.size] = rgb.reshape(-1)


class ChessboardRig:
    """The twin's stereo rig and a chessboard it holds at any pose in front of it.

    Args:
        board: the board to hold.
    """

    def __init__(self, board: Chessboard) -> None:
        self.board = board
        self._model = compile_chessboard_scene(board)
        self._data = mujoco.MjData(self._model)
        mujoco.mj_forward(self._model, self._data)
        self.rig = rig_calibration(self._model)  # what a calibration should measure
        self._T_world_from_left = camera_pose(self._model, self._data, names.CAMERA_LEFT)
        self._mocap = self._model.body(names.CHESSBOARD_FRAME).mocapid[0]
        self._renderer = StereoRenderer(self._model)

    def render(self, T_left_from_board: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(left, right) BGR uint8 images of the board at ``T_left_from_board``, (4, 4)."""
        T_board_from_face = transform(R_BOARD_FROM_FACE, self.board.grid_centre_m())
        T_world_from_face = self._T_world_from_left @ T_left_from_board @ T_board_from_face
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, T_world_from_face[:3, :3].reshape(-1))
        self._data.mocap_pos[self._mocap] = T_world_from_face[:3, 3]
        self._data.mocap_quat[self._mocap] = quat
        mujoco.mj_forward(self._model, self._data)
        return self._renderer.render_pair(self._data)

    def close(self) -> None:
        """Free the renderer."""
        self._renderer.close()


def render_views(
    board: Chessboard, views: Sequence[BoardView] = VIEWS
) -> tuple[list[tuple[np.ndarray, np.ndarray]], np.ndarray, RigCalibration]:
    """Render each view of ``board`` with the twin's stereo rig.

    Returns:
        The (left, right) image pairs, the (N, 4, 4) poses they show (``T_left_from_board``)
        and the rig's calibration as the model defines it.

    Raises:
        ValueError: a view does not show the whole board in both images (named).
    """
    rig = ChessboardRig(board)
    try:
        poses = np.array([T_left_from_board(view, board, rig.rig) for view in views])
        for view, pose in zip(views, poses, strict=True):
            if not fits_both_images(pose, board, rig.rig):
                raise ValueError(f"{view} does not show the whole board in both images")
        pairs = [rig.render(pose) for pose in poses]
    finally:
        rig.close()
    return pairs, poses, rig.rig
