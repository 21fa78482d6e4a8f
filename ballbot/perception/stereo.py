"""Where a detected ball is on the court: monocular ground range, stereo triangulation, fusion.

Monocular: a ball lies on the court, so the ray through its centre meets the plane z = R (its
radius) at its centre; accurate near, weak far (a pixel of row error is many centimetres at
grazing angles). Stereo: the 16.2 cm baseline gives disparity f b / Z, 14 px at 3 m, and
triangulation (``cv2.triangulatePoints``) needs no ground assumption. Each estimate carries a
covariance from its pixel noise (first order, by finite differences); two estimates of one
ball fuse by their information.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import cv2
import numpy as np

import ballbot.products as pr
from ballbot.hal.calibration import CameraIntrinsics, RigCalibration
from ballbot.hal.rig_frames import Side, T_court_from_camera
from ballbot.perception.ball_detector import BallDetection
from ballbot.perception.camera import backproject_to_plane, undistort_pixels


class Method(enum.Enum):
    """How a position was found."""

    MONO = "mono"
    STEREO = "stereo"


@dataclass(frozen=True, slots=True, kw_only=True)
class BallPosition:
    """A ball's estimated centre on the court.

    Attributes:
        position_m: (3,) x_m, y_m, z_m, court frame.
        covariance_m2: (2, 2) covariance of (x, y).
        method: how it was found.
        range_m: distance from the (left) camera.
    """

    position_m: np.ndarray
    covariance_m2: np.ndarray
    method: Method
    range_m: float


def _covariance(estimate, pixels: np.ndarray, sigma_px: float) -> np.ndarray:
    """First-order covariance of estimate(pixels)[:2] for independent pixel noise."""
    base = estimate(pixels)[:2]
    jacobian = np.zeros((2, pixels.size))
    flat = pixels.reshape(-1)
    for i in range(flat.size):
        nudged = flat.copy()
        nudged[i] += 0.5
        jacobian[:, i] = (estimate(nudged.reshape(pixels.shape))[:2] - base) / 0.5
    return pr.matmul(jacobian, jacobian.T) * (sigma_px * sigma_px)


def monocular_position(
    detection: BallDetection,
    T_court_from_cam: np.ndarray,
    intrinsics: CameraIntrinsics,
    ball_radius_m: float,
    sigma_px: float = 0.7,
) -> BallPosition | None:
    """The ball on the court under its centre pixel; None if that ray never meets the court."""

    def estimate(pixel: np.ndarray) -> np.ndarray:
        return backproject_to_plane(
            pixel.reshape(1, 2), T_court_from_cam, intrinsics, ball_radius_m
        )[0][0]

    pixel = np.array(detection.centre_px, dtype=float)
    point = estimate(pixel)
    if not np.all(np.isfinite(point)):
        return None
    covariance = _covariance(estimate, pixel, sigma_px)
    if not np.all(np.isfinite(covariance)):
        return None
    return BallPosition(
        position_m=point,
        covariance_m2=covariance,
        method=Method.MONO,
        range_m=pr.norm_rows(point - T_court_from_cam[:3, 3]),
    )


def _projection(T_court_from_cam: np.ndarray) -> np.ndarray:
    """(3, 4) [R | t] from the court frame to the camera's normalized image plane."""
    r = T_court_from_cam[:3, :3].T
    return np.hstack([r, pr.matmul(-r, T_court_from_cam[:3, 3])[:, None]])


def triangulate(
    left_px: np.ndarray,
    right_px: np.ndarray,
    T_court_from_left: np.ndarray,
    T_court_from_right: np.ndarray,
    rig: RigCalibration,
) -> np.ndarray:
    """The court point seen at ``left_px`` and ``right_px`` (each (2,)), by linear triangulation."""
    left = undistort_pixels(left_px, rig.left).reshape(2, 1)
    right = undistort_pixels(right_px, rig.right).reshape(2, 1)
    homogeneous = cv2.triangulatePoints(
        _projection(T_court_from_left), _projection(T_court_from_right), left, right
    )
    return (homogeneous[:3] / homogeneous[3]).reshape(3)


def stereo_position(
    left: BallDetection,
    right: BallDetection,
    pose_court: np.ndarray,
    rig: RigCalibration,
    pan_rad: float,
    tilt_rad: float,
    sigma_px: float = 0.5,
) -> BallPosition | None:
    """Triangulate a ball matched in both images; None for a point behind the rig."""
    t_left = T_court_from_camera(pose_court, rig, pan_rad, tilt_rad, Side.LEFT)
    t_right = T_court_from_camera(pose_court, rig, pan_rad, tilt_rad, Side.RIGHT)

    def estimate(pixels: np.ndarray) -> np.ndarray:
        return triangulate(pixels[0], pixels[1], t_left, t_right, rig)

    pixels = np.array([left.centre_px, right.centre_px], dtype=float)
    point = estimate(pixels)
    in_front = pr.dot_rows(point - t_left[:3, 3], t_left[:3, 2]) > 0.1
    if not (np.all(np.isfinite(point)) and in_front):
        return None
    return BallPosition(
        position_m=point,
        covariance_m2=_covariance(estimate, pixels, sigma_px),
        method=Method.STEREO,
        range_m=pr.norm_rows(point - t_left[:3, 3]),
    )


def match_stereo(
    left: list[BallDetection],
    right: list[BallDetection],
    rig: RigCalibration,
    max_row_px: float = 3.0,
    min_range_m: float = 0.3,
    expected_disparity_px: list[float | None] | None = None,
) -> list[tuple[int, int]]:
    """Pairs (i_left, j_right) of the same ball, for the rig's parallel cameras.

    Parallel cameras side by side see a point on the same row, further right in the left
    image: a match shares the row (within ``max_row_px``, plus a radius) and has a positive
    disparity no larger than a ball at ``min_range_m`` would give. Two balls side by side at
    one range share a row, so where the left detection's disparity can be predicted (from its
    monocular range: ``expected_disparity_px``, per left detection, None where unknown) a
    match must also agree with it, within 2 px or half of it. Greedy by row and disparity
    error.
    """
    max_disparity = rig.left.fx_px * rig.baseline_m / min_range_m
    expected = expected_disparity_px or [None] * len(left)
    candidates = []
    for i, a in enumerate(left):
        for j, b in enumerate(right):
            row = abs(a.centre_px[1] - b.centre_px[1])
            disparity = a.centre_px[0] - b.centre_px[0]
            size = abs(a.radius_px - b.radius_px)
            surprise = 0.0 if expected[i] is None else abs(disparity - expected[i])
            if (
                row <= max_row_px + 0.3 * a.radius_px
                and 0.0 < disparity <= max_disparity
                and size <= 1.0 + 0.3 * a.radius_px
                and surprise <= max(2.0, 0.5 * (expected[i] or 0.0))
            ):
                candidates.append((row + size + surprise, i, j))
    pairs, used_left, used_right = [], set(), set()
    for _, i, j in sorted(candidates):
        if i not in used_left and j not in used_right:
            pairs.append((i, j))
            used_left.add(i)
            used_right.add(j)
    return pairs


def fuse(a: BallPosition, b: BallPosition) -> BallPosition:
    """Information-weighted mean of two estimates of one ball (ground plane)."""
    info_a, info_b = pr.inverse_2x2(a.covariance_m2), pr.inverse_2x2(b.covariance_m2)
    covariance = pr.inverse_2x2(info_a + info_b)
    xy = pr.matmul(
        covariance, pr.matmul(info_a, a.position_m[:2]) + pr.matmul(info_b, b.position_m[:2])
    )
    position = np.array([xy[0], xy[1], a.position_m[2]])
    method = Method.STEREO if Method.STEREO in (a.method, b.method) else Method.MONO
    return BallPosition(
        position_m=position,
        covariance_m2=covariance,
        method=method,
        range_m=min(a.range_m, b.range_m),
    )


def locate_balls(
    left: list[BallDetection],
    right: list[BallDetection],
    pose_court: np.ndarray,
    rig: RigCalibration,
    pan_rad: float,
    tilt_rad: float,
    ball_radius_m: float,
) -> list[BallPosition]:
    """Every detected ball's position (left-image detections).

    Stereo fused with the left monocular range when matched in the right image, the left
    monocular range alone otherwise.
    """
    t_left = T_court_from_camera(pose_court, rig, pan_rad, tilt_rad, Side.LEFT)
    monos = [monocular_position(d, t_left, rig.left, ball_radius_m) for d in left]
    expected = [None if m is None else _disparity_px(m.position_m, t_left, rig) for m in monos]
    pairs = dict(match_stereo(left, right, rig, expected_disparity_px=expected))
    positions = []
    for i, (detection, mono) in enumerate(zip(left, monos, strict=True)):
        stereo = (
            stereo_position(detection, right[pairs[i]], pose_court, rig, pan_rad, tilt_rad)
            if i in pairs
            else None
        )
        if mono is not None and stereo is not None:
            positions.append(fuse(stereo, mono))
        elif stereo is not None or mono is not None:
            positions.append(stereo or mono)
    return positions


def _disparity_px(
    point_court: np.ndarray, T_court_from_left: np.ndarray, rig: RigCalibration
) -> float:
    """The disparity a point at this position would show (parallel cameras: f b / depth)."""
    depth = pr.dot_rows(point_court - T_court_from_left[:3, 3], T_court_from_left[:3, 2])
    return rig.left.fx_px * rig.baseline_m / max(depth, 1e-3)
