"""The ground in the disparity image: the plane the calibration predicts, and the v-disparity fit.

A plane seen by a rectified pair has a disparity linear in the pixel: for the ground, with n
the unit "down" vector in the rectified camera frame and h the camera's height above it,

    d(u, v) = (b / h) (n_x (u - cx) + n_y (v - cy) + n_z f).

The mount does not roll, so n_x is ~0 and every row v of the ground has one disparity: the
ground is a straight line in the v-disparity image (the histogram of disparities per row,
Labayrade, Aubert and Tarel 2002), slope (b / h) cos(tilt), and zero at the horizon row
cy - f tan(tilt). A fit of that line therefore measures the camera's tilt and height, which the
calibration and the mount's angles predict: the fit checks them. A point at disparity d where
the ground shows d_g stands h (1 - d_g / d) above the ground.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

import ballbot.transcendental as tm
from ballbot.perception.disparity import Rectified


@dataclass(frozen=True, slots=True)
class GroundPlane:
    """The ground in one rectified camera: d(u, v) = slope_u (u - cx) + slope_v (v - cy) + at_cy.

    Attributes:
        slope_u: disparity per column (roll).
        slope_v: disparity per row.
        at_cy: the disparity at the principal point.
        height_m: the camera's height above the ground.
    """

    slope_u: float
    slope_v: float
    at_cy: float
    height_m: float

    def disparity_px(self, rect: Rectified, u_px: np.ndarray, v_px: np.ndarray) -> np.ndarray:
        """The ground's disparity at these pixels (<= 0 above the horizon)."""
        return (
            self.slope_u * (np.asarray(u_px) - rect.cx_px)
            + self.slope_v * (np.asarray(v_px) - rect.cy_px)
            + self.at_cy
        )

    def tilt_rad(self, rect: Rectified) -> float:
        """The optical axis' angle below the horizontal that this line implies."""
        return tm.arctan2(self.at_cy, self.slope_v * rect.focal_px)

    def horizon_row_px(self, rect: Rectified) -> float:
        """The row where the ground's disparity reaches zero (its horizon)."""
        return rect.cy_px - self.at_cy / self.slope_v if self.slope_v > 0 else -math.inf


def expected_ground(rect: Rectified, T_robot_from_rect: np.ndarray) -> GroundPlane:
    """The ground plane z = 0 of the robot frame, as the rectified camera sees it."""
    rotation, origin = T_robot_from_rect[:3, :3], T_robot_from_rect[:3, 3]
    down = -rotation[2]  # the robot's -z in the rectified frame: row 2 of R_robot_from_rect
    height = float(origin[2])
    if height <= 0.0:
        raise ValueError(f"the camera is {height:.3f} m above the ground: below it cannot see it")
    k = rect.baseline_m / height
    return GroundPlane(
        slope_u=k * float(down[0]),
        slope_v=k * float(down[1]),
        at_cy=k * float(down[2]) * rect.focal_px,
        height_m=height,
    )


@dataclass(frozen=True, slots=True, kw_only=True)
class GroundFit:
    """The v-disparity line fitted to what the images show, and how it compares.

    Attributes:
        plane: the fitted ground (the expected one's roll kept), or None if too little of the
            ground showed a disparity.
        expected: what the calibration and the mount's angles predict.
        rows: how many image rows had ground pixels in the fit.
        tilt_error_rad: fitted minus expected tilt (nan without a fit).
        height_error_m: fitted minus expected camera height (nan without a fit).
        agrees: the fit exists and is within the tolerances of the expected ground.
    """

    plane: GroundPlane | None
    expected: GroundPlane
    rows: int
    tilt_error_rad: float
    height_error_m: float
    agrees: bool

    @property
    def used(self) -> GroundPlane:
        """The ground to measure heights against: the fit where it agrees, else the expected."""
        return self.plane if self.agrees and self.plane is not None else self.expected


def v_disparity(disparity: np.ndarray, num_disparities: int, valid: np.ndarray) -> np.ndarray:
    """(H, num_disparities) counts of each integer disparity per row, over ``valid`` pixels."""
    height = disparity.shape[0]
    rows = np.broadcast_to(np.arange(height)[:, None], disparity.shape)[valid]
    bins = np.clip(np.rint(disparity[valid]).astype(np.intp), 0, num_disparities - 1)
    counts = np.bincount(rows * num_disparities + bins, minlength=height * num_disparities)
    return counts.reshape(height, num_disparities)


def _weighted_line(v: np.ndarray, d: np.ndarray, w: np.ndarray) -> tuple[float, float] | None:
    """Least-squares d = a v + c with weights; None if degenerate."""
    if w.sum() <= 0 or np.ptp(v) < 1.0:
        return None
    vm, dm = np.average(v, weights=w), np.average(d, weights=w)
    var = np.average((v - vm) ** 2, weights=w)
    if var <= 0:
        return None
    a = float(np.average((v - vm) * (d - dm), weights=w) / var)
    return a, float(dm - a * vm)


def fit_ground(
    rect: Rectified,
    histogram: np.ndarray,
    expected: GroundPlane,
    *,
    min_rows: int = 12,
    min_count: int = 8,
    tilt_tolerance_rad: float = math.radians(3.0),
    height_tolerance_m: float = 0.05,
) -> GroundFit:
    """Fit the ground line to a v-disparity ``histogram``, starting from the expected one.

    Cells within 2 px plus 15% of the expected line are its candidates (obstacles lie off
    it, at larger disparities); a weighted least-squares line through them is fitted, then
    refitted on the cells within 1.5 px of that line. Rows with fewer than ``min_count`` ground
    pixels do not count; fewer than ``min_rows`` such rows is no fit.
    """
    height, bins = histogram.shape
    v = np.arange(height, dtype=float)
    u_centre = np.full(height, rect.cx_px)
    line = expected.disparity_px(rect, u_centre, v)
    d = np.arange(bins, dtype=float)
    gate = 2.0 + 0.15 * np.abs(line)
    weights = histogram * (np.abs(d[None, :] - line[:, None]) <= gate[:, None])
    fitted = None
    rows = 0
    for tolerance in (None, 1.5):
        if tolerance is not None and fitted is not None:
            line = fitted[0] * v + fitted[1]
            weights = histogram * (np.abs(d[None, :] - line[:, None]) <= tolerance)
        support = weights.sum(axis=1) >= min_count
        rows = int(support.sum())
        if rows < min_rows:
            fitted = None
            break
        vv, dd = np.nonzero(weights * support[:, None])
        fitted = _weighted_line(vv.astype(float), dd.astype(float), weights[vv, dd])
        if fitted is None:
            break
    return _judged(rect, expected, fitted, rows, tilt_tolerance_rad, height_tolerance_m)


def _judged(
    rect: Rectified,
    expected: GroundPlane,
    fitted: tuple[float, float] | None,
    rows: int,
    tilt_tolerance_rad: float,
    height_tolerance_m: float,
) -> GroundFit:
    if fitted is None or fitted[0] <= 0.0:
        return GroundFit(
            plane=None,
            expected=expected,
            rows=rows,
            tilt_error_rad=math.nan,
            height_error_m=math.nan,
            agrees=False,
        )
    slope, intercept = fitted
    at_cy = slope * rect.cy_px + intercept
    tilt = tm.arctan2(at_cy, slope * rect.focal_px)
    height = rect.baseline_m * tm.cos(tilt) / slope
    plane = GroundPlane(
        slope_u=expected.slope_u * expected.height_m / height,
        slope_v=slope,
        at_cy=at_cy,
        height_m=height,
    )
    tilt_error = tilt - expected.tilt_rad(rect)
    height_error = height - expected.height_m
    return GroundFit(
        plane=plane,
        expected=expected,
        rows=rows,
        tilt_error_rad=tilt_error,
        height_error_m=height_error,
        agrees=abs(tilt_error) <= tilt_tolerance_rad and abs(height_error) <= height_tolerance_m,
    )
