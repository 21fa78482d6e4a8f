"""Distances to the nearest zero pixel and blurs that give the same bits on every machine.

``ballbot/distance_map.py`` stands in for OpenCV's chamfer and Euclidean distance transforms and
its float Gaussian blur, whose bits differ between OpenCV 4.6 (the robot's) and 5 (a PC's) or
between x86 and ARM. Each must still be the transform it replaces: checked here against OpenCV
and against brute force; ``scripts/armhf_check.sh`` runs these tests on armv7l too.
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from ballbot.distance_map import (
    chamfer_distance_to_zero_px,
    chamfer_units,
    distance_to_zero_px,
    exact_gaussian_blur,
    gaussian_taps,
)


def random_masks(count: int, seed: int = 19) -> list[np.ndarray]:
    """Blob-like (h, w) uint8 masks, 0 on a 1 px border, of mixed density."""
    rng = np.random.default_rng(seed)
    masks = []
    for k in range(count):
        h, w = rng.integers(3, 36, 2)
        mask = (rng.random((h, w)) < rng.uniform(0.4, 0.99)).astype(np.uint8)
        if k % 2:
            mask = cv2.dilate(mask, np.ones((3, 3), np.uint8))
        masks.append(np.pad(mask, 1))
    return masks


def test_chamfer_lengths_are_steps_and_diagonals_in_fixed_point():
    assert chamfer_units(0, 1) == 62587  # cvRound(0.955f * 2^16)
    assert chamfer_units(-1, 1) == 89738  # cvRound(1.3693f * 2^16)
    assert chamfer_units(3, -5) == 3 * 89738 + 2 * 62587
    assert chamfer_units(0, 0) == 0


@pytest.mark.parametrize("mask", random_masks(60), ids=lambda m: f"{m.shape[0]}x{m.shape[1]}")
def test_chamfer_distance_is_opencvs_3x3_transform(mask):
    """Within 1e-4 px of OpenCV's (float weights in 5, fixed point in 4.6: then to the bit)."""
    ours = chamfer_distance_to_zero_px(mask)
    theirs = cv2.distanceTransform(mask, cv2.DIST_L2, 3).astype(np.float64)
    if cv2.__version__.startswith("4."):
        np.testing.assert_array_equal(ours, theirs)
    else:
        np.testing.assert_allclose(ours, theirs, atol=1e-4, rtol=0)
    assert np.all(np.rint(ours * 2**16) == ours * 2**16)  # whole 2^-16 px
    assert np.all((ours == 0) == (mask == 0))


def test_chamfer_distance_needs_a_zero_pixel():
    with pytest.raises(ValueError, match="zero pixel"):
        chamfer_distance_to_zero_px(np.ones((4, 4), np.uint8))


@pytest.mark.parametrize("mask", random_masks(20, seed=7), ids=lambda m: f"{m.shape}")
def test_euclidean_distance_is_the_brute_force_nearest_zero(mask):
    rows, cols = np.indices(mask.shape)
    zero_rows, zero_cols = np.nonzero(mask == 0)
    d2 = (rows[..., None] - zero_rows) ** 2 + (cols[..., None] - zero_cols) ** 2
    np.testing.assert_array_equal(distance_to_zero_px(mask), np.sqrt(d2.min(axis=-1)))


@pytest.mark.parametrize("sigma_px", [0.8, 1.5, 3.0, 6.0])
def test_gaussian_taps_are_whole_2_to_the_minus_16_and_sum_to_one(sigma_px):
    taps = gaussian_taps(sigma_px)
    assert len(taps) % 2 == 1
    np.testing.assert_array_equal(taps, taps[::-1])
    assert np.all(np.rint(taps * 2**16) == taps * 2**16)
    assert float(np.sum(taps)) == 1.0


@pytest.mark.parametrize("sigma_px", [1.5, 3.0])
def test_exact_blur_is_opencvs_blur_to_a_twentieth_of_a_level(sigma_px):
    """Yellowness levels (-510..765): the taps' rounding to 2^-16 moves a pixel ~0.01."""
    image = np.random.default_rng(3).integers(-510, 766, (60, 80)).astype(np.float32)
    ours = exact_gaussian_blur(image, sigma_px)
    assert ours.dtype == np.float32
    np.testing.assert_allclose(ours, cv2.GaussianBlur(image, (0, 0), sigma_px), atol=0.05)
