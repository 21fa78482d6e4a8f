"""Chessboard stereo calibration of the PS Eye pair: images in, a measured rig out.

Zhang's method as OpenCV implements it (Z. Zhang, "A flexible new technique for camera
calibration", IEEE TPAMI 22(11), 2000; Bradski & Kaehler, *Learning OpenCV*, ch. 11-12):
``findChessboardCorners`` and ``cornerSubPix`` in each image (``findChessboardCornersSB``
where they find nothing), ``calibrateCamera`` for each camera alone (pinhole plus k1, k2, p1,
p2; k3 held at 0), then ``stereoCalibrate`` with those intrinsics fixed for the rotation R
and translation T between the cameras (x_right = R x_left + T, T in the board's units:
metres). Only APIs that OpenCV 4.6 (Debian bookworm, the robot's) has.

Pure: arrays in, a ``StereoCalibration`` out; reading the photos and writing the file is the
command's (``ballbot/cli/calibrate.py``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from ballbot.hal.calibration import CameraIntrinsics, RigCalibration
from ballbot.hal.chessboard import Chessboard

MIN_PAIRS = 6  # a floor (8 unknowns a camera, 6 more a view), not a target: take 15-25
# cornerSubPix finds a corner to ~0.1 px; a fit over half a pixel RMS has a cause: blurred or
# unsynchronized photos, a board that bends, a wrong --board. At 5 m the rig's disparity is
# ~8 px, so half a pixel is ~6% of the range there.
POOR_RMS_PX = 0.5
BASELINE_TOLERANCE = 0.2  # a baseline 20% off the design's: most likely a wrong --square-mm
SUBPIX_CRITERIA = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_COUNT, 50, 1e-3)
FIT_CRITERIA = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_COUNT, 100, 1e-10)
CAMERA_FLAGS = cv2.CALIB_FIX_K3  # k3 only trades against k1, k2 for a 75 degree lens
MAX_SUBPIX_HALF_WINDOW_PX = 11  # OpenCV's usual (11, 11) for big squares


class CalibrationFailed(ValueError):
    """The images cannot give a calibration (too few usable pairs, mixed sizes)."""


class TooFewPairs(CalibrationFailed):
    """The board was found in both images of too few pairs."""


@dataclass(frozen=True, slots=True, kw_only=True)
class StereoCalibration:
    """What ``calibrate_stereo`` measured from one set of chessboard pairs.

    Attributes:
        left: the left camera's intrinsics.
        right: the right camera's intrinsics.
        stereo_R: (3, 3) x_right = R x_left + T.
        stereo_T_m: (3,) T, metres.
        rms_left_px: RMS reprojection error of the left camera's own fit.
        rms_right_px: the right camera's.
        rms_stereo_px: the stereo fit's, over both cameras' corners.
        used: indices of the pairs with the board found in both images.
        skipped: indices of the others.
        T_left_from_board: (len(used), 4, 4) each used view's board in the left optical frame,
            as its corners were numbered (from either end of the board: ``find_corners``).
    """

    left: CameraIntrinsics
    right: CameraIntrinsics
    stereo_R: np.ndarray
    stereo_T_m: np.ndarray
    rms_left_px: float
    rms_right_px: float
    rms_stereo_px: float
    used: tuple[int, ...]
    skipped: tuple[int, ...]
    T_left_from_board: np.ndarray

    @property
    def baseline_m(self) -> float:
        """Distance between the optical centres."""
        return float(np.linalg.norm(self.stereo_T_m))

    def rig(self, mount: RigCalibration) -> RigCalibration:
        """The measured cameras on ``mount``'s pan/tilt geometry (which no chessboard sees)."""
        return RigCalibration(
            left=self.left,
            right=self.right,
            pan_joint_in_robot_m=mount.pan_joint_in_robot_m,
            tilt_joint_in_pan_m=mount.tilt_joint_in_pan_m,
            T_tilt_from_left=mount.T_tilt_from_left,
            stereo_R=self.stereo_R,
            stereo_T_m=self.stereo_T_m,
        )


def _grey(image: np.ndarray) -> np.ndarray:
    return cv2.cvtColor(image, cv2.COLOR_BGR2GRAY) if image.ndim == 3 else image


def subpix_half_window_px(corners: np.ndarray, board: Chessboard) -> int:
    """The half window for cornerSubPix: within a square, so no other corner falls inside.

    Args:
        corners: (N, 2) corners as found, in ``findChessboardCorners``' order.
        board: the board (its row length).
    """
    grid = corners.reshape(board.rows, board.columns, 2)
    along_rows = np.linalg.norm(np.diff(grid, axis=1), axis=2).min()
    along_columns = np.linalg.norm(np.diff(grid, axis=0), axis=2).min()
    spacing = min(along_rows, along_columns)
    return int(np.clip(spacing // 2 - 1, 1, MAX_SUBPIX_HALF_WINDOW_PX))


def find_corners(image: np.ndarray, board: Chessboard) -> np.ndarray | None:
    """The board's inner corners in one image, refined to subpixel; None if not all are found.

    ``findChessboardCorners`` and ``cornerSubPix`` first; where they find no board,
    ``findChessboardCornersSB`` (Duda & Frese, BMVC 2018; in OpenCV since 4.0), which finds
    boards steeply turned or near the image's edge that the first misses in OpenCV 4.6, to a
    similar accuracy.

    Args:
        image: BGR or grey uint8, HxW(x3).
        board: the board looked for.

    Returns:
        (columns * rows, 2) float32 pixel coordinates in ``findChessboardCorners``' order (it
        may start at either end of the board), or None.
    """
    grey = _grey(image)
    flags = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE
    found, corners = cv2.findChessboardCorners(grey, board.pattern_size, flags=flags)
    if found and corners is not None:
        half = subpix_half_window_px(corners.reshape(-1, 2), board)
        corners = cv2.cornerSubPix(grey, corners, (half, half), (-1, -1), SUBPIX_CRITERIA)
        return corners.reshape(-1, 2)
    found, corners = cv2.findChessboardCornersSB(grey, board.pattern_size)
    return corners.reshape(-1, 2) if found and corners is not None else None


def numbered_alike(left: np.ndarray, right: np.ndarray) -> np.ndarray:
    """The right image's corners, reversed if they run the other way round the board.

    A board with as many squares' parity either way looks the same turned by half a turn,
    and ``findChessboardCorners`` may then start in opposite corners in the two images. Seen
    from two cameras 16 cm apart, the first-to-last corner runs the same way in both.

    Args:
        left: (N, 2) the left image's corners.
        right: (N, 2) the right image's.
    """
    if np.dot(left[-1] - left[0], right[-1] - right[0]) < 0.0:
        return right[::-1].copy()
    return right


def _image_size(
    pairs: Sequence[tuple[np.ndarray, np.ndarray]], labels: Sequence[str]
) -> tuple[int, int]:
    """(width, height) shared by every image, or CalibrationFailed naming the first other."""
    if not pairs:
        raise CalibrationFailed("no image pairs to calibrate from")
    height, width = pairs[0][0].shape[:2]
    for label, pair in zip(labels, pairs, strict=True):
        for side, image in zip(("left", "right"), pair, strict=True):
            if image.shape[:2] != (height, width):
                raise CalibrationFailed(
                    f"{label}: the {side} image is {image.shape[1]}x{image.shape[0]}, the "
                    f"first left one {width}x{height}: all images must be the same size"
                )
    return width, height


def _intrinsics(matrix: np.ndarray, distortion: np.ndarray, size: tuple[int, int]):
    return CameraIntrinsics(
        camera_matrix=matrix,
        distortion=distortion.reshape(-1)[:5],
        width_px=size[0],
        height_px=size[1],
    )


def _poses(rvecs: Sequence[np.ndarray], tvecs: Sequence[np.ndarray]) -> np.ndarray:
    poses = np.tile(np.eye(4), (len(rvecs), 1, 1))
    for pose, rvec, tvec in zip(poses, rvecs, tvecs, strict=True):
        pose[:3, :3] = cv2.Rodrigues(np.asarray(rvec, dtype=float))[0]
        pose[:3, 3] = np.asarray(tvec, dtype=float).reshape(3)
    return poses


def corners_in_both(
    pairs: Sequence[tuple[np.ndarray, np.ndarray]], board: Chessboard
) -> tuple[list[tuple[np.ndarray, np.ndarray]], list[int], list[int]]:
    """The board's corners in each pair that shows it in both images, numbered alike.

    Returns:
        ((left, right) corners, each (N, 2), per pair found; indices of those pairs; of the
        others).
    """
    found: list[tuple[np.ndarray, np.ndarray]] = []
    used, skipped = [], []
    for index, (left_image, right_image) in enumerate(pairs):
        left = find_corners(left_image, board)
        right = find_corners(right_image, board) if left is not None else None
        if left is None or right is None:
            skipped.append(index)
            continue
        found.append((left, numbered_alike(left, right)))
        used.append(index)
    return found, used, skipped


def calibrate_stereo(
    pairs: Sequence[tuple[np.ndarray, np.ndarray]],
    board: Chessboard,
    *,
    min_pairs: int = MIN_PAIRS,
    labels: Sequence[str] | None = None,
) -> StereoCalibration:
    """Calibrate both cameras and the rig from photos of a chessboard.

    Args:
        pairs: (left, right) images taken together, BGR or grey uint8, all one size.
        board: the board in the photos.
        min_pairs: fewest pairs with the board found in both images to go on with.
        labels: a name for each pair, for the messages (default ``pair 0``, ``pair 1``...).

    Raises:
        CalibrationFailed: images of different sizes (named), or ``TooFewPairs``: fewer than
            ``min_pairs`` usable pairs (the message says how many were found of how many).
    """
    labels = [f"pair {i}" for i in range(len(pairs))] if labels is None else labels
    size = _image_size(pairs, labels)
    found, used, skipped = corners_in_both(pairs, board)
    if len(found) < min_pairs:
        raise TooFewPairs(
            f"the {board.columns}x{board.rows} board was found in both images of "
            f"{len(found)} of {len(pairs)} pairs; at least {min_pairs} are needed"
        )
    objects = [board.object_points()] * len(found)
    lefts, rights = [f[0] for f in found], [f[1] for f in found]
    rms_l, k_l, d_l, rvecs, tvecs = cv2.calibrateCamera(
        objects, lefts, size, None, None, flags=CAMERA_FLAGS, criteria=FIT_CRITERIA
    )
    rms_r, k_r, d_r, _, _ = cv2.calibrateCamera(
        objects, rights, size, None, None, flags=CAMERA_FLAGS, criteria=FIT_CRITERIA
    )
    rms, _, _, _, _, rotation, translation, _, _ = cv2.stereoCalibrate(
        objects, lefts, rights, k_l, d_l, k_r, d_r, size,
        flags=cv2.CALIB_FIX_INTRINSIC, criteria=FIT_CRITERIA,
    )  # fmt: skip
    return StereoCalibration(
        left=_intrinsics(k_l, d_l, size),
        right=_intrinsics(k_r, d_r, size),
        stereo_R=rotation,
        stereo_T_m=translation.reshape(3),
        rms_left_px=float(rms_l),
        rms_right_px=float(rms_r),
        rms_stereo_px=float(rms),
        used=tuple(used),
        skipped=tuple(skipped),
        T_left_from_board=_poses(rvecs, tvecs),
    )


def quality_warnings(
    calibration: StereoCalibration,
    *,
    design_baseline_m: float | None = None,
    poor_rms_px: float = POOR_RMS_PX,
) -> list[str]:
    """What looks wrong with a calibration, one sentence each (none: it looks sound).

    Args:
        calibration: the result.
        design_baseline_m: the rig's baseline as built, if known: a measured one more than
            ``BASELINE_TOLERANCE`` off it most likely means a wrong square size.
        poor_rms_px: the RMS reprojection error above which a fit is called poor.
    """
    warnings = [
        f"{what} RMS reprojection error {rms:.3f} px is over {poor_rms_px:g} px: corners are "
        "found to ~0.1 px, so look for blurred or moving photos, a board that is not flat, "
        "or left and right photos not taken together"
        for what, rms in (
            ("left camera", calibration.rms_left_px),
            ("right camera", calibration.rms_right_px),
            ("stereo", calibration.rms_stereo_px),
        )
        if rms > poor_rms_px
    ]
    if design_baseline_m is not None:
        off = calibration.baseline_m / design_baseline_m - 1.0
        if abs(off) > BASELINE_TOLERANCE:
            warnings.append(
                f"baseline {calibration.baseline_m * 1000:.1f} mm is {off:+.0%} off the "
                f"design's {design_baseline_m * 1000:.1f} mm: is --square-mm right?"
            )
    return warnings
