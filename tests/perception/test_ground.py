"""The ground in the disparity image: the plane the mount predicts, and the v-disparity fit."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ballbot.geometry import ballbot_robot
from ballbot.hal.calibration import ideal_rig_calibration
from ballbot.hal.rig_frames import Side, T_robot_from_camera
from ballbot.perception.disparity import StereoMatcher
from ballbot.perception.ground import expected_ground, fit_ground, v_disparity

RIG = ideal_rig_calibration(ballbot_robot())
RECT = StereoMatcher(RIG).rectified  # the ideal rig's rectified camera is its left camera
BINS = 64
CAMERA_HEIGHT_M = 0.30


def camera(tilt_deg: float, pan_deg: float = 0.0, height_m: float = CAMERA_HEIGHT_M):
    """The left camera in the robot frame, raised or lowered to ``height_m``."""
    t = T_robot_from_camera(RIG, math.radians(pan_deg), math.radians(tilt_deg), Side.LEFT)
    t = t.copy()
    t[2, 3] = height_m
    return t


@pytest.mark.parametrize("tilt_deg", [0.0, 12.0, 25.0])
def test_the_expected_ground_has_the_mounts_tilt_and_the_cameras_height(tilt_deg):
    tilt = math.radians(tilt_deg)
    t_robot = T_robot_from_camera(RIG, 0.0, tilt, Side.LEFT)
    assert t_robot[2, 3] == pytest.approx(CAMERA_HEIGHT_M, abs=1e-12)  # on the tilt axis
    plane = expected_ground(RECT, t_robot)
    assert plane.tilt_rad(RECT) == pytest.approx(tilt, abs=1e-9)
    assert plane.height_m == pytest.approx(CAMERA_HEIGHT_M, abs=1e-12)
    horizon = RECT.cy_px - RECT.focal_px * math.tan(tilt)
    assert plane.horizon_row_px(RECT) == pytest.approx(horizon, abs=1e-9)
    assert plane.slope_u == pytest.approx(0.0, abs=1e-12)  # the mount does not roll


@pytest.mark.parametrize(("tilt_deg", "pan_deg"), [(12.0, 0.0), (25.0, 40.0), (3.0, -60.0)])
def test_the_expected_ground_disparity_is_f_b_over_the_depth_of_the_ground_seen(tilt_deg, pan_deg):
    """Rays cast from the camera to the court z = 0: their depth gives the disparity there."""
    t_robot = camera(tilt_deg, pan_deg)
    plane = expected_ground(RECT, t_robot)
    u, v = np.meshgrid(np.arange(0, 320, 29.0), np.arange(130, 240, 11.0))
    rays_robot = RECT.rays(u.ravel(), v.ravel()) @ t_robot[:3, :3].T
    depth_m = -t_robot[2, 3] / rays_robot[:, 2]  # the ray (z = 1 in the camera) to z = 0
    truth = RECT.focal_px * RECT.baseline_m / depth_m
    np.testing.assert_allclose(plane.disparity_px(RECT, u.ravel(), v.ravel()), truth, rtol=1e-9)


def ground_image(
    tilt_deg: float, height_m: float, rng: np.random.Generator, noise_px: float = 0.3
) -> np.ndarray:
    """(H, W) disparity of a flat court seen at this tilt and height, with a person on it.

    Pixels beyond the search range or above the horizon have none; a person-sized box stands
    2 m ahead (its pixels at its own, larger disparity), and 2% of the pixels are mismatches.
    """
    truth = expected_ground(RECT, camera(tilt_deg, height_m=height_m))
    v, u = np.mgrid[0 : RECT.height_px, 0 : RECT.width_px]
    d = truth.disparity_px(RECT, u, v) + rng.normal(0.0, noise_px, u.shape)
    d[(d <= 0.5) | (d >= BINS - 1)] = 0.0
    person = RECT.disparity_px(2.0)
    foot = int(np.argmin(np.abs(truth.disparity_px(RECT, RECT.cx_px, np.arange(240.0)) - person)))
    d[max(0, foot - 120) : foot, 140:175] = person + rng.normal(0.0, noise_px, (min(foot, 120), 35))
    wrong = rng.random(u.shape) < 0.02
    d[wrong] = rng.uniform(1.0, BINS - 1.0, wrong.sum())
    return d.astype(np.float32)


def fitted(tilt_deg: float, height_m: float, expected_tilt_deg: float, seed: int = 0):
    d = ground_image(tilt_deg, height_m, np.random.default_rng(seed))
    expected = expected_ground(RECT, camera(expected_tilt_deg))
    return fit_ground(RECT, v_disparity(d, BINS, d > 0.0), expected)


@pytest.mark.parametrize(("tilt_deg", "height_m"), [(12.0, 0.30), (13.0, 0.31), (24.0, 0.29)])
def test_the_fit_recovers_the_cameras_tilt_and_height(tilt_deg, height_m):
    fit = fitted(tilt_deg, height_m, expected_tilt_deg=tilt_deg)
    assert fit.plane is not None
    assert fit.rows > 60
    assert math.degrees(fit.plane.tilt_rad(RECT)) == pytest.approx(tilt_deg, abs=0.2)
    assert fit.plane.height_m == pytest.approx(height_m, abs=0.01)
    assert fit.height_error_m == pytest.approx(height_m - CAMERA_HEIGHT_M, abs=0.01)
    assert fit.agrees
    assert fit.used is fit.plane


def test_the_fit_does_not_follow_the_noise_of_one_seed():
    tilts = [math.degrees(fitted(12.0, 0.3, 12.0, seed).plane.tilt_rad(RECT)) for seed in range(5)]
    assert np.ptp(tilts) < 0.2


def test_a_tilt_two_degrees_off_is_measured_and_still_agrees():
    fit = fitted(14.0, CAMERA_HEIGHT_M, expected_tilt_deg=12.0)
    assert fit.plane is not None
    assert math.degrees(fit.tilt_error_rad) == pytest.approx(2.0, abs=0.3)
    assert fit.height_error_m == pytest.approx(0.0, abs=0.01)
    assert fit.agrees
    assert fit.used is fit.plane


@pytest.mark.parametrize("true_tilt_deg", [18.0, 6.0])
def test_a_tilt_six_degrees_off_disagrees_and_the_expected_ground_is_used(true_tilt_deg):
    fit = fitted(true_tilt_deg, CAMERA_HEIGHT_M, expected_tilt_deg=12.0)
    assert not fit.agrees
    assert fit.used is fit.expected
    if fit.plane is not None:
        assert abs(math.degrees(fit.tilt_error_rad)) > 3.0 or abs(fit.height_error_m) > 0.05


def test_a_camera_lowered_by_ten_centimetres_disagrees():
    fit = fitted(12.0, 0.20, expected_tilt_deg=12.0)
    assert not fit.agrees
    assert fit.used is fit.expected


def test_an_empty_histogram_gives_no_plane():
    expected = expected_ground(RECT, camera(12.0))
    fit = fit_ground(RECT, np.zeros((RECT.height_px, BINS), np.int64), expected)
    assert fit.plane is None
    assert not fit.agrees
    assert fit.used is expected
    assert fit.rows == 0
    assert math.isnan(fit.tilt_error_rad) and math.isnan(fit.height_error_m)


def test_the_v_disparity_counts_each_rows_pixels_by_rounded_disparity():
    d = np.array([[1.2, 1.4, 2.6, 0.0], [63.9, 5.5, 5.49, 70.0]], np.float32)
    hist = v_disparity(d, BINS, d > 0.0)
    assert hist.shape == (2, BINS)
    assert hist[0, 1] == 2 and hist[0, 3] == 1 and hist[0].sum() == 3
    assert hist[1, 63] == 2  # 70 is clipped to the last bin
    assert hist[1, 5] == 1 and hist[1, 6] == 1
