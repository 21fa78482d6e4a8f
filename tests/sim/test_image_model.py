"""The camera's image model: a neutral colour stage keeps the render; the photo-matched mutes it."""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np
import pytest

from sim.sensors import PHOTO_MATCHED, ImageModel

YELLOW_BGR = (60, 235, 215)  # optic yellow as the renders light it
COURT_BGR = (95, 120, 60)


def ycrcb(image: np.ndarray) -> np.ndarray:
    return cv2.cvtColor(image, cv2.COLOR_BGR2YCrCb).astype(np.float32)


def test_a_neutral_colour_stage_returns_the_image_unchanged():
    image = np.random.default_rng(3).integers(0, 256, (20, 30, 3), dtype=np.uint8)
    neutral = ImageModel(blur_sigma_px=0.0, noise_std=0.0, saturation=1.0, chroma_blur_sigma_px=0)
    np.testing.assert_array_equal(neutral.apply(image, np.random.default_rng(0)), image)


@pytest.mark.parametrize("saturation", [0.5, 0.8])
def test_saturation_scales_a_flat_colours_chroma_and_keeps_its_luma(saturation):
    image = np.full((16, 16, 3), YELLOW_BGR, dtype=np.uint8)
    model = ImageModel(blur_sigma_px=0.0, noise_std=0.0, saturation=saturation)
    before, after = ycrcb(image)[8, 8], ycrcb(model.colour(image))[8, 8]
    assert after[0] == pytest.approx(before[0], abs=1.5)
    np.testing.assert_allclose(after[1:] - 128, saturation * (before[1:] - 128), atol=1.5)


def test_a_small_balls_colour_is_smeared_wider_than_its_brightness():
    """A 5 px ball: its chroma peak drops by more than a third, its luma peak by under a tenth."""
    image = np.full((40, 40, 3), COURT_BGR, dtype=np.uint8)
    cv2.circle(image, (20, 20), 2, YELLOW_BGR, -1)
    model = ImageModel(blur_sigma_px=0.0, noise_std=0.0, saturation=1.0, chroma_blur_sigma_px=1.6)
    before, after = ycrcb(image), ycrcb(model.colour(image))
    court = before[2, 2]
    chroma_kept = np.abs(after[20, 20, 2] - court[2]) / np.abs(before[20, 20, 2] - court[2])
    luma_kept = (after[20, 20, 0] - court[0]) / (before[20, 20, 0] - court[0])
    assert chroma_kept < 0.67 and luma_kept > 0.9


def test_the_photo_matched_model_halves_a_renders_saturation():
    image = np.full((16, 16, 3), YELLOW_BGR, dtype=np.uint8)
    out = dataclasses.replace(PHOTO_MATCHED, noise_std=0.0).apply(image, np.random.default_rng(0))
    sat_in = cv2.cvtColor(image, cv2.COLOR_BGR2HSV)[8, 8, 1]
    sat_out = cv2.cvtColor(out, cv2.COLOR_BGR2HSV)[8, 8, 1]
    assert 0.35 * sat_in < sat_out < 0.75 * sat_in
