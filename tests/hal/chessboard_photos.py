"""Chessboard photos without the twin: the board's picture warped into an ideal pinhole pair.

For the robot-side tests of the calibration (they run where MuJoCo does not): each photo is
the homography of the plane z = 0 (``ballbot.hal.chessboard`` board frame) into a camera,
drawn at 4x and area-averaged down so the edges are antialiased as a lens and sensor would.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from ballbot.hal.chessboard import Chessboard, board_image

WIDTH_PX, HEIGHT_PX = 320, 240
FOCAL_PX = 262.0
BASELINE_M = 0.162
K = np.array([[FOCAL_PX, 0.0, 161.0], [0.0, FOCAL_PX, 118.0], [0.0, 0.0, 1.0]])
SUPERSAMPLE = 4
PX_PER_SQUARE = 40
BACKGROUND = 110

# (depth_m, right_m, down_m, tilt_deg, turn_deg, roll_deg): the grid's centre in the left
# optical frame, offset from midway between the cameras, and the board's turns.
VIEWS = (
    (0.45, 0.0, 0.0, 0.0, 0.0, 0.0),
    (0.50, 0.0, 0.0, 35.0, 0.0, 0.0),
    (0.50, 0.0, 0.0, -35.0, 0.0, 5.0),
    (0.50, 0.0, 0.0, 0.0, 35.0, 0.0),
    (0.50, 0.0, 0.0, 0.0, -35.0, -5.0),
    (0.50, 0.0, 0.03, 25.0, 25.0, 10.0),
    (0.50, 0.0, -0.03, -25.0, -25.0, -10.0),
    (0.55, 0.02, 0.05, 20.0, -20.0, 15.0),
    (0.55, -0.02, -0.05, -20.0, 20.0, -15.0),
    (0.60, 0.0, 0.0, 10.0, 10.0, 30.0),
)


def T_right_from_left(baseline_m: float = BASELINE_M) -> np.ndarray:
    """(4, 4) the right optical frame from the left: ``baseline_m`` to the right, parallel."""
    t = np.eye(4)
    t[0, 3] = -baseline_m
    return t


def T_left_from_board(view: tuple[float, ...], board: Chessboard, baseline_m: float) -> np.ndarray:
    """(4, 4) the board in the left optical frame for one row of ``VIEWS``."""
    depth, right, down, *angles_deg = view
    rx, ry, rz = (math.radians(a) for a in angles_deg)
    rotation = (
        cv2.Rodrigues(np.array([0.0, ry, 0.0]))[0]
        @ cv2.Rodrigues(np.array([rx, 0.0, 0.0]))[0]
        @ cv2.Rodrigues(np.array([0.0, 0.0, rz]))[0]
    )
    centre = np.array([baseline_m / 2.0 + right, down, depth])
    pose = np.eye(4)
    pose[:3, :3] = rotation
    pose[:3, 3] = centre - rotation @ board.grid_centre_m()
    return pose


def photo(board: Chessboard, T_cam_from_board: np.ndarray, k: np.ndarray = K) -> np.ndarray:
    """A grey uint8 320x240 photo of the board by a distortion-free camera ``k``."""
    picture = board_image(board, px_per_square=PX_PER_SQUARE, margin_squares=1)
    s = board.square_m / PX_PER_SQUARE
    origin = (0.5 - 2 * PX_PER_SQUARE) * s  # picture pixel centres, the first corner at 0
    metres_from_picture = np.array([[s, 0.0, origin], [0.0, s, origin], [0.0, 0.0, 1.0]])
    # Pixel u of the photo spans 4u .. 4u + 3 of the large drawing: centres at 4u + 1.5.
    k_large = np.diag([SUPERSAMPLE, SUPERSAMPLE, 1.0]) @ k
    k_large[:2, 2] += (SUPERSAMPLE - 1) / 2.0
    plane = T_cam_from_board[:3, [0, 1, 3]]
    homography = k_large @ plane @ metres_from_picture
    large = cv2.warpPerspective(
        picture,
        homography,
        (WIDTH_PX * SUPERSAMPLE, HEIGHT_PX * SUPERSAMPLE),
        flags=cv2.INTER_LINEAR,
        borderMode=cv2.BORDER_CONSTANT,
        borderValue=BACKGROUND,
    )
    return cv2.resize(large, (WIDTH_PX, HEIGHT_PX), interpolation=cv2.INTER_AREA)


def photo_pairs(
    board: Chessboard, *, baseline_m: float = BASELINE_M, right_turn_deg: float = 0.0
) -> list[tuple[np.ndarray, np.ndarray]]:
    """A (left, right) pair for each of ``VIEWS``.

    Args:
        board: the board photographed.
        baseline_m: the pair's baseline.
        right_turn_deg: the board turned this much about its vertical between the left and
            the right photo (a pair not taken together).
    """
    right_from_left = T_right_from_left(baseline_m)
    turn = np.eye(4)
    turn[:3, :3] = cv2.Rodrigues(np.array([0.0, math.radians(right_turn_deg), 0.0]))[0]
    pairs = []
    for view in VIEWS:
        pose = T_left_from_board(view, board, baseline_m)
        pairs.append((photo(board, pose), photo(board, right_from_left @ pose @ turn)))
    return pairs
