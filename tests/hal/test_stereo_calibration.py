"""Chessboard stereo calibration on ideal pinhole photos (no twin: these run on the robot)."""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np
import pytest

from ballbot.geometry import ballbot_robot
from ballbot.hal.calibration import ideal_rig_calibration
from ballbot.hal.chessboard import Chessboard, board_image
from ballbot.hal.stereo_calibration import (
    POOR_RMS_PX,
    CalibrationFailed,
    TooFewPairs,
    calibrate_stereo,
    find_corners,
    numbered_alike,
    quality_warnings,
)
from tests.hal.chessboard_photos import BASELINE_M, HEIGHT_PX, VIEWS, WIDTH_PX, K, photo_pairs

BOARD = Chessboard(columns=9, rows=6, square_m=0.025)


@pytest.fixture(scope="module")
def pairs():
    return photo_pairs(BOARD)


@pytest.fixture(scope="module")
def calibration(pairs):
    return calibrate_stereo(pairs, BOARD)


def test_the_corners_found_in_the_picture_are_the_boards_object_points_in_order():
    """board_image and object_points agree: corner k at (c + 2) px - 1/2, (r + 2) px - 1/2."""
    px = 20
    picture = board_image(BOARD, px_per_square=px, margin_squares=1)
    assert picture.shape == ((BOARD.rows + 3) * px, (BOARD.columns + 3) * px)
    corners = find_corners(picture, BOARD)
    expected = BOARD.object_points()[:, :2] / BOARD.square_m * px + 2 * px - 0.5
    np.testing.assert_allclose(corners, expected, atol=0.05)


def test_object_points_run_row_by_row_in_metres():
    points = BOARD.object_points()
    assert points.shape == (54, 3) and points.dtype == np.float32
    np.testing.assert_allclose(points[1], (0.025, 0.0, 0.0))
    np.testing.assert_allclose(points[9], (0.0, 0.025, 0.0))
    np.testing.assert_allclose(points[-1], (0.2, 0.125, 0.0))
    np.testing.assert_allclose(BOARD.grid_centre_m(), (0.1, 0.0625, 0.0))


@pytest.mark.parametrize(
    ("columns", "rows", "square_m", "says"),
    [
        (2, 6, 0.025, "inner corners"),
        (9, 51, 0.025, "inner corners"),
        (7, 7, 0.025, "square"),
        (9, 6, 0.0, "mm"),
        (9, 6, float("nan"), "mm"),
    ],
)
def test_a_board_that_cannot_work_is_refused(columns, rows, square_m, says):
    with pytest.raises(ValueError, match=says):
        Chessboard(columns=columns, rows=rows, square_m=square_m)


def test_ideal_pinhole_pairs_give_back_their_cameras_and_baseline(calibration):
    for camera in (calibration.left, calibration.right):
        assert camera.fx_px == pytest.approx(K[0, 0], rel=0.005)
        assert camera.fy_px == pytest.approx(K[1, 1], rel=0.005)
        assert camera.cx_px == pytest.approx(K[0, 2], abs=1.5)
        assert camera.cy_px == pytest.approx(K[1, 2], abs=1.5)
        assert (camera.width_px, camera.height_px) == (WIDTH_PX, HEIGHT_PX)
        assert np.abs(camera.distortion[:2]).max() < 0.15
    assert calibration.baseline_m == pytest.approx(BASELINE_M, rel=0.01)
    assert calibration.stereo_T_m[0] < 0  # the right camera is to the left's right: x_r = x_l - b
    assert np.degrees(np.linalg.norm(cv2.Rodrigues(calibration.stereo_R)[0])) < 0.5
    assert max(calibration.rms_left_px, calibration.rms_right_px) < 0.2
    assert calibration.rms_stereo_px < 0.2
    assert calibration.used == tuple(range(len(VIEWS))) and calibration.skipped == ()
    assert quality_warnings(calibration, design_baseline_m=BASELINE_M) == []


def centres_and_normals(poses: np.ndarray, board: Chessboard) -> tuple[np.ndarray, np.ndarray]:
    """Each pose's grid centre and board normal (up to sign): the same however it was numbered.

    The detector may number a view's corners from either end of the board (a half turn of the
    board frame about its centre), so the poses themselves need not agree.
    """
    centres = poses[:, :3, :3] @ board.grid_centre_m() + poses[:, :3, 3]
    return centres, poses[:, :3, 2]


def test_the_board_poses_measured_are_the_poses_photographed(calibration):
    from tests.hal.chessboard_photos import T_left_from_board

    truth = np.array([T_left_from_board(v, BOARD, BASELINE_M) for v in VIEWS])
    (centres, normals), (true_centres, true_normals) = (
        centres_and_normals(p, BOARD) for p in (calibration.T_left_from_board, truth)
    )
    assert np.linalg.norm(centres - true_centres, axis=1).max() < 0.003  # metres
    assert np.abs(np.sum(normals * true_normals, axis=1)).min() > np.cos(np.radians(1.0))


def test_pairs_without_the_board_in_both_images_are_skipped_and_counted(pairs):
    blank = np.full_like(pairs[0][0], 110)
    mixed = [pairs[0], (blank, blank), *pairs[1:4], (pairs[4][0], blank), *pairs[5:]]
    result = calibrate_stereo(mixed, BOARD)
    assert result.skipped == (1, 5)
    assert len(result.used) == len(VIEWS) - 1
    assert result.T_left_from_board.shape == (len(VIEWS) - 1, 4, 4)


def test_too_few_usable_pairs_say_how_many_were_found(pairs):
    blank = np.full_like(pairs[0][0], 110)
    with pytest.raises(TooFewPairs, match=r"9x6 board was found in both images of 3 of 8 pairs"):
        calibrate_stereo([*pairs[:3], *[(blank, blank)] * 5], BOARD)
    with pytest.raises(TooFewPairs, match="of 10 pairs; at least 6"):
        calibrate_stereo(pairs, Chessboard(columns=8, rows=5, square_m=0.025))


def test_images_of_another_size_are_refused_by_name(pairs):
    small = cv2.resize(pairs[2][1], (160, 120))
    labels = [f"{i:06d}.png" for i in range(len(pairs))]
    bad = [*pairs[:2], (pairs[2][0], small), *pairs[3:]]
    with pytest.raises(CalibrationFailed, match=r"000002.png: the right image is 160x120"):
        calibrate_stereo(bad, BOARD, labels=labels)
    with pytest.raises(CalibrationFailed, match="no image pairs"):
        calibrate_stereo([], BOARD)


def test_a_half_turned_numbering_in_the_right_image_is_put_back():
    left = np.array([[10.0, 10.0], [20.0, 10.0], [10.0, 20.0], [20.0, 20.0]])
    right = left - (5.0, 0.0)
    np.testing.assert_array_equal(numbered_alike(left, right[::-1]), right)
    np.testing.assert_array_equal(numbered_alike(left, right), right)


def test_a_pair_not_taken_together_is_warned_of_as_a_poor_stereo_fit():
    result = calibrate_stereo(photo_pairs(BOARD, right_turn_deg=4.0), BOARD)
    assert result.rms_left_px < POOR_RMS_PX and result.rms_right_px < POOR_RMS_PX
    assert result.rms_stereo_px > POOR_RMS_PX
    (warning,) = quality_warnings(result, design_baseline_m=BASELINE_M)
    assert warning.startswith("stereo RMS reprojection error") and "over 0.5 px" in warning


def test_a_wrong_square_size_is_warned_of_by_the_baseline(calibration):
    scaled = dataclasses.replace(calibration, stereo_T_m=calibration.stereo_T_m * 1.3)
    (warning,) = quality_warnings(scaled, design_baseline_m=BASELINE_M)
    assert "+30% off the design's 162.0 mm" in warning and "--square-mm" in warning


def test_the_rig_takes_the_measured_cameras_and_the_mounts_geometry(calibration):
    mount = ideal_rig_calibration(ballbot_robot())
    rig = calibration.rig(mount)
    assert rig.left is calibration.left and rig.right is calibration.right
    np.testing.assert_array_equal(rig.stereo_T_m, calibration.stereo_T_m)
    np.testing.assert_array_equal(rig.T_tilt_from_left, mount.T_tilt_from_left)
    np.testing.assert_array_equal(rig.pan_joint_in_robot_m, mount.pan_joint_in_robot_m)
    assert rig.baseline_m == pytest.approx(calibration.baseline_m)
