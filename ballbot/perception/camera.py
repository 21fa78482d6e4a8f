"""Pinhole camera model of the pan/tilt stereo rig: projection, back-projection, horizons.

The rig's frames (T_court_from_camera and the rest) are the HAL's, in ``ballbot.hal.rig_frames``.
Projection is OpenCV's model (pinhole plus radial and tangential distortion), written in numpy
so it vectorizes over points.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

import ballbot.products as pr
import ballbot.transcendental as tm
from ballbot.hal.calibration import CameraIntrinsics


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
    points_cam = pr.matmul(points - t, r)  # r.T @ (p - t) for each row
    in_front = points_cam[:, 2] > 0.01
    z = np.where(in_front, points_cam[:, 2], np.nan)
    normalized = points_cam[:, :2] / z[:, None]
    if np.any(intrinsics.distortion):
        normalized = distort(normalized, intrinsics.distortion)
    k = intrinsics.camera_matrix
    u = k[0, 0] * normalized[:, 0] + k[0, 1] * normalized[:, 1] + k[0, 2]
    v = k[1, 1] * normalized[:, 1] + k[1, 2]
    return np.stack([u, v], axis=1), in_front


def undistort_pixels(pixels: np.ndarray, intrinsics: CameraIntrinsics) -> np.ndarray:
    """Normalized image coordinates (N, 2) of pixels (N, 2), distortion removed."""
    pixels = np.asarray(pixels, dtype=float).reshape(-1, 2)
    if not np.any(intrinsics.distortion):
        k = intrinsics.camera_matrix
        return np.column_stack(
            [(pixels[:, 0] - k[0, 2]) / k[0, 0], (pixels[:, 1] - k[1, 2]) / k[1, 1]]
        )
    points = cv2.undistortPoints(
        pixels.reshape(-1, 1, 2), intrinsics.camera_matrix, intrinsics.distortion
    )
    return points.reshape(-1, 2)


def pixel_rays_court(
    pixels: np.ndarray, T_court_from_cam: np.ndarray, intrinsics: CameraIntrinsics
) -> np.ndarray:
    """Unit ray directions (N, 3) in the court frame through pixels (N, 2)."""
    normalized = undistort_pixels(pixels, intrinsics)
    rays_cam = np.column_stack([normalized, np.ones(len(normalized))])
    rays = pr.matmul(rays_cam, T_court_from_cam[:3, :3].T)
    return rays / pr.norm_rows(rays, keepdims=True)


def backproject_to_plane(
    pixels: np.ndarray,
    T_court_from_cam: np.ndarray,
    intrinsics: CameraIntrinsics,
    height_m: float = 0.0,
    max_range_m: float = 60.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Where the rays through pixels meet the horizontal plane z = ``height_m``.

    Args:
        pixels: (N, 2) pixel coordinates.
        T_court_from_cam: (4, 4) optical frame in the court frame.
        intrinsics: the camera's intrinsics.
        height_m: the plane's height (0 for the court; a ball's radius for its centre).
        max_range_m: intersections farther than this along the ground count as misses.

    Returns:
        (points, hit): points (N, 3) in the court frame (NaN where missed) and a bool (N,)
        mask of rays that go down to the plane in front of the camera within range.
    """
    rays = pixel_rays_court(pixels, T_court_from_cam, intrinsics)
    origin = T_court_from_cam[:3, 3]
    with np.errstate(divide="ignore", invalid="ignore"):
        s = (height_m - origin[2]) / rays[:, 2]
    points = origin + s[:, None] * rays
    hit = (s > 0) & np.isfinite(s) & (tm.hypot(*(points[:, :2] - origin[:2]).T) <= max_range_m)
    points[~hit] = np.nan
    return points, hit


def ground_depth_row(
    T_robot_from_cam: np.ndarray, intrinsics: CameraIntrinsics, depth_m: float
) -> float:
    """Image row of the ground ``depth_m`` in front of the camera (along its optical axis).

    For a level camera every ground point at that depth lies on this row; rows below it see
    nearer ground. Infinite when the camera cannot see that far down (looking up).
    """
    r, t = T_robot_from_cam[:3, :3], T_robot_from_cam[:3, 3]
    axis, down = r[:, 2], r[:, 1]  # optical axis and image-down direction, robot frame
    height = t[2]
    # Points x_cam = (0, y, depth) on the ground: t_z + y down_z + depth axis_z = 0.
    if abs(down[2]) < 1e-12:
        return math.inf
    y = -(height + depth_m * axis[2]) / down[2]
    k = intrinsics.camera_matrix
    return float(k[1, 1] * y / depth_m + k[1, 2])


def horizon_row(intrinsics: CameraIntrinsics, tilt_rad: float) -> float:
    """Image row of the horizon for a level robot and a camera pitched down by ``tilt_rad``.

    Rays above this row never meet the ground. (Rows increase downwards, so looking down
    raises the horizon in the image.)
    """
    return intrinsics.cy_px - intrinsics.fy_px * float(tm.tan(tilt_rad))


def horizon_row_for_pose(T_court_from_cam: np.ndarray, intrinsics: CameraIntrinsics) -> float:
    """Horizon row at the image's centre column for any camera pose (roll allowed)."""
    k = intrinsics.camera_matrix
    r = T_court_from_cam[:3, :3]
    # Ray (x, y, 1) in the camera has court z = r[2] . (x, y, 1); solve for y at x = 0.
    if abs(r[2, 1]) < 1e-12:
        return -np.inf if r[2, 2] < 0 else np.inf
    y = -r[2, 2] / r[2, 1]
    return float(k[1, 1] * y + k[1, 2])


def _clip_segment_to_near_plane(
    a_cam: np.ndarray, b_cam: np.ndarray, near_m: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Clip camera-frame segments (N, 3) to z >= near; returns (a, b, keep)."""
    za, zb = a_cam[:, 2], b_cam[:, 2]
    keep = (za >= near_m) | (zb >= near_m)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (near_m - za) / (zb - za)
    cut = (za < near_m) & keep
    a = a_cam.copy()
    a[cut] = a_cam[cut] + t[cut, None] * (b_cam[cut] - a_cam[cut])
    cut_b = (zb < near_m) & keep
    b = b_cam.copy()
    b[cut_b] = a_cam[cut_b] + t[cut_b, None] * (b_cam[cut_b] - a_cam[cut_b])
    return a, b, keep


def _clip_to_box(
    p: np.ndarray, q: np.ndarray, width: int, height: int, top: float = 0.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Liang-Barsky clipping of pixel segments (N, 2) to [0, W-1] x [top, H-1]."""
    d = q - p
    t0, t1 = np.zeros(len(p)), np.ones(len(p))
    keep = np.ones(len(p), dtype=bool)
    for axis, low, high in ((0, 0.0, width - 1.0), (1, top, height - 1.0)):
        for edge_p, edge_q in ((-d[:, axis], p[:, axis] - low), (d[:, axis], high - p[:, axis])):
            parallel = edge_p == 0
            keep &= ~(parallel & (edge_q < 0))
            with np.errstate(divide="ignore", invalid="ignore"):
                r = np.where(parallel, 0.0, edge_q / np.where(parallel, 1.0, edge_p))
            t0 = np.where(~parallel & (edge_p < 0), np.maximum(t0, r), t0)
            t1 = np.where(~parallel & (edge_p > 0), np.minimum(t1, r), t1)
    keep &= t0 <= t1
    return p + t0[:, None] * d, p + t1[:, None] * d, keep


def project_segments(
    segments_court: np.ndarray,
    T_court_from_cam: np.ndarray,
    intrinsics: CameraIntrinsics,
    near_m: float = 0.05,
) -> tuple[np.ndarray, np.ndarray]:
    """Project court-frame segments into the image, clipped to the near plane and the image.

    Exact for a distortion-free camera. With lens distortion a straight segment images as a
    curve; it is then approximated by the straight line between its projected, clipped ends.

    Args:
        segments_court: (N, 2, 3) end points, metres, court frame.
        T_court_from_cam: (4, 4) optical frame in the court frame.
        intrinsics: the camera's intrinsics.
        near_m: near plane distance.

    Returns:
        (pixels, visible): (N, 2, 2) clipped end points (u, v) and a bool (N,) mask of the
        segments with a visible part.
    """
    segments = np.asarray(segments_court, dtype=float).reshape(-1, 2, 3)
    r, t = T_court_from_cam[:3, :3], T_court_from_cam[:3, 3]
    return project_camera_segments(
        pr.matmul(segments[:, 0] - t, r), pr.matmul(segments[:, 1] - t, r), intrinsics, near_m
    )


def project_camera_segments(
    a_cam: np.ndarray,
    b_cam: np.ndarray,
    intrinsics: CameraIntrinsics,
    near_m: float = 0.05,
    top_px: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """``project_segments`` for segments already in the optical frame: ends (N, 3) and (N, 3).

    What a batch of poses shares (one camera, many particles) is done once this way. Segments
    are clipped to the image rows from ``top_px`` down (a detector's search region).
    """
    a_cam, b_cam, in_front = _clip_segment_to_near_plane(a_cam, b_cam, near_m)
    camera_frame = np.eye(4)
    pixels = np.full((len(a_cam), 2, 2), np.nan)
    if in_front.any():
        ends = np.vstack([a_cam[in_front], b_cam[in_front]])
        px, _ = project_points(ends, camera_frame, intrinsics)
        n = int(in_front.sum())
        p, q = px[:n], px[n:]
        p, q, inside = _clip_to_box(p, q, intrinsics.width_px, intrinsics.height_px, top_px)
        idx = np.nonzero(in_front)[0]
        pixels[idx, 0], pixels[idx, 1] = p, q
        in_front[idx[~inside]] = False
    pixels[~in_front] = np.nan
    return pixels, in_front
