"""Small balls as yellowness spots, balls that overlap, and merged detections giving way."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from ballbot.perception.ball_detection import BallDetection, suppress_duplicates
from ballbot.perception.ball_detector import BallDetectorParams, detect_balls
from ballbot.perception.ball_size import PixelSizeModel
from ballbot.perception.ball_spots import (
    SpotParams,
    coarse_dog,
    spot_blob,
    spot_extent,
    spot_peaks,
    yellowness,
    yellowness_dog,
)

COURT_BGR = (120, 150, 125)  # a hazy photo's grey-green court
PALE_BALL_BGR = (135, 185, 170)  # a far ball in it: R - B 35, hue ~48, saturation ~70


def court(height=240, width=320):
    image = np.zeros((height, width, 3), np.uint8)
    image[:] = COURT_BGR
    return image


def spots(image, params=None):
    params = params or SpotParams()
    yellow = yellowness(image)
    dog = yellowness_dog(yellow, params)
    allowed = np.ones(image.shape[:2], bool)
    return dog, spot_peaks(dog, coarse_dog(yellow, params), params, allowed)


def test_a_small_pale_ball_is_a_spot_as_wide_as_it_and_a_white_line_is_none():
    image = court()
    cv2.line(image, (0, 120), (319, 110), (215, 220, 215), 2)
    cv2.circle(image, (200, 170), 3, PALE_BALL_BGR, -1)
    dog, peaks = spots(image)
    assert len(peaks) == 1
    assert peaks[0] == pytest.approx((200, 170), abs=1)
    (x0, y0), blob = spot_blob(dog, peaks[0], SpotParams())
    rows, cols = np.nonzero(blob)
    assert 4 <= np.ptp(cols) + 1 <= 8 and 4 <= np.ptp(rows) + 1 <= 8
    assert (x0 + cols.mean(), y0 + rows.mean()) == pytest.approx((200, 170), abs=0.6)


def test_a_spot_grows_from_its_lit_core_to_the_whole_ball():
    image = court()
    cv2.circle(image, (200, 170), 6, PALE_BALL_BGR, -1)
    cv2.circle(image, (200, 168), 3, (150, 215, 205), -1)  # the lit top, yellower
    dog, peaks = spots(image)
    core = spot_blob(dog, peaks[0], SpotParams())
    (x0, y0), blob = spot_extent(yellowness(image), peaks[0], core, SpotParams())
    rows, cols = np.nonzero(blob)
    assert blob.sum() > core[1].sum()
    assert 11 <= np.ptp(cols) + 1 <= 14 and 11 <= np.ptp(rows) + 1 <= 14
    assert (x0 + cols.mean(), y0 + rows.mean()) == pytest.approx((200, 170), abs=0.6)


def test_a_spot_on_something_larger_does_not_grow_into_it():
    image = court()
    image[182:189, :] = PALE_BALL_BGR  # a yellowish stripe longer than the window
    cv2.circle(image, (200, 185), 3, (150, 215, 205), -1)
    dog, peaks = spots(image)
    core = spot_blob(dog, peaks[0], SpotParams())
    assert spot_extent(yellowness(image), peaks[0], core, SpotParams()) is None


def test_the_middle_of_a_large_ball_is_no_spot():
    image = court()
    cv2.circle(image, (160, 150), 12, (60, 230, 210), -1)
    dog, peaks = spots(image)
    assert all(spot_blob(dog, peak, SpotParams()) is None for peak in peaks)


def test_a_detection_holding_two_apart_gives_way_to_them_and_one_inside_another_does_not():
    def ball(u, v, r, score, box=None):
        box = box or (round(u - r), round(v - r), round(2 * r), round(2 * r))
        return BallDetection(
            centre_px=(u, v), radius_px=r, score=score, box_xywh=box, area_px=1, rho=1.0, delta=0.0
        )

    merged = ball(20, 10, 7, 0.99, box=(8, 4, 24, 12))
    left, right = ball(14, 10, 4, 0.8), ball(26, 10, 4, 0.8)
    assert sorted(d.centre_px for d in suppress_duplicates([merged, left, right])) == [
        (14, 10),
        (26, 10),
    ]
    assert suppress_duplicates([merged, left]) == [merged]


def test_two_balls_overlapping_in_the_image_are_found_both():
    image = court()
    image[:] = (77, 107, 61)
    cv2.circle(image, (100, 150), 9, (80, 250, 225), -1)
    cv2.circle(image, (112, 156), 9, (80, 235, 215), -1)
    found = detect_balls(image, PixelSizeModel(1.5, 38.0), BallDetectorParams(check=None))
    centres = sorted(d.centre_px for d in found if d.radius_px > 5)
    assert len(centres) == 2
    assert centres[0] == pytest.approx((100, 150), abs=2.0)
    assert centres[1] == pytest.approx((112, 156), abs=2.0)
