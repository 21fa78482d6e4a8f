"""Dense disparity: known shifts of a random texture come back, featureless areas stay empty."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from ballbot.geometry import ballbot_robot
from ballbot.hal.calibration import CameraIntrinsics, RigCalibration, ideal_rig_calibration
from ballbot.hal.rig_frames import rotation_y
from ballbot.perception.disparity import INVALID, MatcherParams, StereoMatcher

RIG = ideal_rig_calibration(ballbot_robot())
WIDTH, HEIGHT = RIG.left.width_px, RIG.left.height_px


def texture(rng: np.random.Generator, width: int, height: int = HEIGHT) -> np.ndarray:
    """Random grey texture with a grain of about a pixel, stretched to the full 0-255 range."""
    noise = cv2.GaussianBlur(rng.uniform(0.0, 255.0, (height, width)).astype(np.float32), (0, 0), 1)
    return cv2.normalize(noise, None, 0, 255, cv2.NORM_MINMAX).astype(np.uint8)


def shifted_pair(scene: np.ndarray, shift_px: int) -> tuple[np.ndarray, np.ndarray]:
    """The left image and the right one, in which every point shows ``shift_px`` further left."""
    return scene[:, :WIDTH], scene[:, shift_px : shift_px + WIDTH]


def test_a_uniform_shift_is_measured_to_a_quarter_pixel_nearly_everywhere():
    left, right = shifted_pair(texture(np.random.default_rng(1), WIDTH + 64), 12)
    disparity = StereoMatcher(RIG).disparity(left, right)
    assert disparity.shape == (HEIGHT, WIDTH)
    assert disparity.dtype == np.float32
    seen = disparity[:, 12:]  # left of column 12 the match lies off the right image
    valid = seen != INVALID
    assert valid.mean() > 0.9
    assert np.median(seen[valid]) == pytest.approx(12.0, abs=0.25)
    assert np.mean(np.abs(seen[valid] - 12.0) < 1.0) > 0.95


def test_two_regions_at_different_shifts_each_keep_their_own_disparity():
    rng = np.random.default_rng(2)
    top, bottom = (
        shifted_pair(texture(rng, WIDTH + 64, 120), 8),
        shifted_pair(texture(rng, WIDTH + 64, 120), 20),
    )
    left, right = (np.vstack([a, b]) for a, b in zip(top, bottom, strict=True))
    disparity = StereoMatcher(RIG).disparity(left, right)
    # Rows near the step see both regions in their blocks and smoothing paths; leave 10 out.
    for rows, truth in ((slice(0, 110), 8.0), (slice(130, HEIGHT), 20.0)):
        region = disparity[rows, 20:]
        valid = region != INVALID
        assert valid.mean() > 0.85, truth
        assert np.median(region[valid]) == pytest.approx(truth, abs=0.25)


def test_sub_pixel_shifts_are_measured_within_four_tenths_of_a_pixel():
    """SGBM's sub-pixel step pixel-locks: a fractional shift comes back up to 0.375 px off.

    Measured here (one pass of 5 paths, P1 16): 12.125 px reads 12.0, 12.375 reads 12.13,
    12.625 reads 13.0 (with P1 8, or the 3-way mode of before issue 19, 12.94: 0.31 px at
    worst). The estimate still grows with the shift, so nearer is never read as farther.
    """
    rng = np.random.default_rng(6)
    scene = cv2.GaussianBlur(
        rng.uniform(0.0, 255.0, (HEIGHT, WIDTH + 64)).astype(np.float32), (0, 0), 1
    )
    scene = cv2.normalize(scene, None, 0, 255, cv2.NORM_MINMAX)
    left = scene[:, :WIDTH].astype(np.uint8)
    v, u = np.mgrid[0:HEIGHT, 0:WIDTH].astype(np.float32)
    matcher = StereoMatcher(RIG)
    shifts = np.arange(12.0, 13.01, 0.125)
    measured = []
    for shift in shifts:
        right = cv2.remap(scene, u + np.float32(shift), v, cv2.INTER_CUBIC).astype(np.uint8)
        disparity = matcher.disparity(left, right)[:, 16:]
        valid = disparity != INVALID
        assert valid.mean() > 0.9, shift
        measured.append(float(np.median(disparity[valid])))
    assert np.abs(np.array(measured) - shifts).max() < 0.4
    assert (np.diff(measured) >= 0.0).all()


def test_padding_on_the_left_lets_the_leftmost_columns_match():
    left, right = shifted_pair(texture(np.random.default_rng(3), WIDTH + 64), 4)
    padded = StereoMatcher(RIG).disparity(left, right)
    unpadded = StereoMatcher(RIG, MatcherParams(pad_left=False)).disparity(left, right)
    # Columns 8..63: the match (4 px to the left) is in the right image, but SGBM searches the
    # full 64 only from column 64 on.
    strip = (slice(None), slice(8, 64))
    valid = padded[strip] != INVALID
    assert valid.mean() > 0.9
    assert np.median(padded[strip][valid]) == pytest.approx(4.0, abs=0.25)
    assert (unpadded[strip] != INVALID).mean() < 0.02
    # Past the strip both agree.
    assert np.median(unpadded[:, 64:][unpadded[:, 64:] != INVALID]) == pytest.approx(4.0, abs=0.25)


def flat_patch_pair(noise_std: float) -> tuple[np.ndarray, np.ndarray]:
    """A textured wall 12 px away with a flat grey patch on it, each image with its own noise."""
    scene = texture(np.random.default_rng(4), WIDTH + 64)
    scene[80:160, 100:200] = 128
    rng = np.random.default_rng(7)
    return tuple(
        np.clip(image + rng.normal(0.0, noise_std, image.shape), 0, 255).astype(np.uint8)
        for image in shifted_pair(scene, 12)
    )


# Inside the patch, beyond the reach of the block (2 px), the Sobel (1) and the blur (3).
PATCH_INSIDE = (slice(88, 152), slice(108, 192))


@pytest.mark.parametrize("noise_std", [0.0, 2.0])
def test_a_featureless_area_gets_no_disparity(noise_std):
    """Without the texture mask, SGBM fills a flat patch from its surroundings (or the noise)."""
    left, right = flat_patch_pair(noise_std)
    disparity = StereoMatcher(RIG).disparity(left, right)
    unmasked = StereoMatcher(RIG, MatcherParams(min_texture=0.0)).disparity(left, right)
    assert (disparity[PATCH_INSIDE] != INVALID).mean() <= (0.0 if noise_std == 0 else 0.05)
    assert (unmasked[PATCH_INSIDE] != INVALID).mean() > 0.9
    around = disparity[:, 12:].copy()
    around[72:168, 92:208] = np.nan
    around = around[np.isfinite(around)]
    assert (around != INVALID).mean() > 0.9


@pytest.mark.parametrize(
    ("params", "named"),
    [
        ({"num_disparities": 40}, "40"),
        ({"num_disparities": 0}, "0"),
        ({"num_disparities": -16}, "-16"),
        ({"block_size": 4}, "4"),
        ({"block_size": -3}, "-3"),
    ],
)
def test_bad_matcher_settings_are_refused_by_value(params, named):
    with pytest.raises(ValueError, match=rf"got {named}$"):
        MatcherParams(**params)


@pytest.mark.parametrize(
    ("left_shape", "right_shape", "said"),
    [
        ((240, 300), (240, 320), "left image is 300x240"),
        ((240, 320), (200, 320), "right image is 320x200"),
        ((240, 320, 3), (480, 640, 3), "right image is 640x480"),
    ],
)
def test_images_of_another_size_are_refused_naming_both_sizes(left_shape, right_shape, said):
    matcher = StereoMatcher(RIG)
    with pytest.raises(ValueError, match=said) as error:
        matcher.disparity(np.zeros(left_shape, np.uint8), np.zeros(right_shape, np.uint8))
    assert "320x240" in str(error.value)


def test_cameras_of_different_sizes_are_refused():
    big = CameraIntrinsics(
        camera_matrix=np.array([[521.0, 0.0, 319.5], [0.0, 521.0, 239.5], [0.0, 0.0, 1.0]]),
        distortion=np.zeros(5),
        width_px=640,
        height_px=480,
    )
    rig = RigCalibration(
        left=RIG.left,
        right=big,
        pan_joint_in_robot_m=RIG.pan_joint_in_robot_m,
        tilt_joint_in_pan_m=RIG.tilt_joint_in_pan_m,
        T_tilt_from_left=RIG.T_tilt_from_left,
        stereo_R=RIG.stereo_R,
        stereo_T_m=RIG.stereo_T_m,
    )
    with pytest.raises(ValueError, match="320x240 and 640x480"):
        StereoMatcher(rig)


def real_rig(toe_in_deg: float, k1: float) -> RigCalibration:
    """The ideal rig with the right camera turned about its y axis and both lenses distorted."""
    distorted = CameraIntrinsics(
        camera_matrix=RIG.left.camera_matrix,
        distortion=np.array([k1, 0.0, 0.0, 0.0, 0.0]),
        width_px=WIDTH,
        height_px=HEIGHT,
    )
    return RigCalibration(
        left=distorted,
        right=distorted,
        pan_joint_in_robot_m=RIG.pan_joint_in_robot_m,
        tilt_joint_in_pan_m=RIG.tilt_joint_in_pan_m,
        T_tilt_from_left=RIG.T_tilt_from_left,
        stereo_R=rotation_y(math.radians(toe_in_deg)),
        stereo_T_m=RIG.stereo_T_m,
    )


def wall_pair(rig: RigCalibration, depth_m: float, rng: np.random.Generator):
    """Both cameras' images of a textured wall ``depth_m`` ahead of the left camera, square on.

    Each image pixel is undistorted, carried to the left camera through the wall's homography
    K (R + T n^T / Z) K^-1 (n the wall's normal, the left optical axis), and looks up the
    texture there.
    """
    k = rig.left.camera_matrix
    margin = 80
    canvas = texture(rng, WIDTH + 2 * margin, HEIGHT + 2 * margin)
    wall_normal = np.array([[0.0, 0.0, 1.0]])
    right_from_left = k @ (rig.stereo_R + rig.stereo_T_m[:, None] @ wall_normal / depth_m)
    right_from_left = right_from_left @ np.linalg.inv(k)
    v, u = np.mgrid[0:HEIGHT, 0:WIDTH].astype(np.float64)
    pixels = np.stack([u.ravel(), v.ravel()], axis=-1).reshape(-1, 1, 2)
    images = []
    for camera, left_from_image in ((rig.left, np.eye(3)), (rig.right, right_from_left)):
        ideal = cv2.undistortPoints(pixels, k, camera.distortion, P=k).reshape(-1, 2)
        on_left = cv2.perspectiveTransform(
            ideal.reshape(-1, 1, 2), np.linalg.inv(left_from_image)
        ).reshape(HEIGHT, WIDTH, 2)
        maps = (on_left + margin).astype(np.float32)
        images.append(cv2.remap(canvas, maps[..., 0], maps[..., 1], cv2.INTER_LINEAR))
    return images


def wall_disparity(matcher: StereoMatcher, depth_m: float) -> np.ndarray:
    """(H, W) the disparity the wall shows in the rectified left image."""
    rect = matcher.rectified
    v, u = np.mgrid[0 : rect.height_px, 0 : rect.width_px]
    rays_left = rect.rays(u, v) @ rect.R_rect_from_left  # rows: R^T r for each ray r
    # The ray s r (rectified, z = 1) meets the wall where s (R^T r)_z = Z: depth s.
    return rect.disparity_px(depth_m / rays_left[..., 2])


@pytest.mark.parametrize(("toe_in_deg", "k1"), [(1.0, 0.0), (1.0, -0.05), (-0.5, 0.03)])
def test_a_turned_and_distorted_pair_is_rectified_before_matching(toe_in_deg, k1):
    rig, depth_m = real_rig(toe_in_deg, k1), 2.0
    left, right = wall_pair(rig, depth_m, np.random.default_rng(5))
    matcher = StereoMatcher(rig)
    disparity = matcher.disparity(left, right)
    truth = wall_disparity(matcher, depth_m)
    inner = (slice(20, HEIGHT - 20), slice(40, WIDTH - 20))
    valid = disparity[inner] != INVALID
    assert valid.mean() > 0.8
    error = disparity[inner][valid] - truth[inner][valid]
    # The wall's disparity is fractional (and, turned in the rectified frame, varies across the
    # image): the pixel-locking above bounds the error, not a quarter pixel.
    assert np.median(np.abs(error)) < 1 / 3
    assert abs(np.median(error)) < 1 / 3
    # Taken as the ideal rig, the toe-in alone shifts the match by f tan(angle) (0.5 deg: 2 px).
    naive = StereoMatcher(RIG).disparity(left, right)[inner]
    ideal_error = naive[naive != INVALID] - RIG.left.fx_px * RIG.baseline_m / depth_m
    assert abs(np.median(ideal_error)) > 1.5
