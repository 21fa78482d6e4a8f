"""Detectors on synthetic images: what they must find and what they must not."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from ballbot.perception.ball_detector import BallDetectorParams, DetectionTrace, detect_balls
from ballbot.perception.ball_size import PixelSizeModel
from ballbot.perception.color_threshold import detect_ball_by_threshold
from ballbot.perception.court_lines import detect_court_lines, merge_segments
from ballbot.perception.frame_detector import letterbox_rows

COURT_BGR = (77, 107, 61)
BALL_BGR = (80, 250, 225)


def court(height=240, width=320):
    image = np.zeros((height, width, 3), np.uint8)
    image[:] = COURT_BGR
    return image


def test_a_round_yellow_ball_is_found_with_its_centre_and_size():
    image = court()
    cv2.circle(image, (100, 150), 8, BALL_BGR, -1)
    trace = DetectionTrace()
    found = detect_balls(image, PixelSizeModel(1.0, 30.0), trace=trace)
    assert len(found) == 1
    assert found[0].centre_px == pytest.approx((100, 150), abs=0.6)
    assert found[0].radius_px == pytest.approx(8.3, abs=1.0)
    assert trace.candidates.sum() > 150 and trace.components


def test_shapes_and_colours_that_are_not_balls_are_rejected():
    image = court()
    cv2.rectangle(image, (20, 100), (80, 112), BALL_BGR, -1)  # a yellow bar: not round
    cv2.circle(image, (200, 150), 8, (150, 190, 215), -1)  # skin-coloured disc
    cv2.circle(image, (260, 80), 8, (220, 220, 220), -1)  # a white disc (a shoe's toe)
    assert detect_balls(image, PixelSizeModel(1.0, 30.0)) == []


def test_a_ball_too_big_for_its_row_is_dropped():
    image = court()
    cv2.circle(image, (160, 120), 10, BALL_BGR, -1)
    assert detect_balls(image, PixelSizeModel(1.0, 4.0)) == []


def test_single_ball_mode_keeps_the_largest():
    image = court()
    cv2.circle(image, (60, 150), 5, BALL_BGR, -1)
    cv2.circle(image, (200, 150), 9, BALL_BGR, -1)
    assert len(detect_balls(image, PixelSizeModel(1.0, 30.0), multi=True)) == 2
    (only,) = detect_balls(image, PixelSizeModel(1.0, 30.0), multi=False)
    assert only.centre_px == pytest.approx((200, 150), abs=0.6)


def test_the_threshold_baseline_finds_a_near_ball_but_not_a_far_one():
    near, far = court(), court()
    cv2.circle(near, (100, 150), 9, BALL_BGR, -1)
    cv2.circle(far, (100, 150), 2, BALL_BGR, -1)
    assert len(detect_ball_by_threshold(near)) == 1
    assert detect_ball_by_threshold(far) == []


def test_painted_lines_are_found_once_each_and_nothing_else():
    image = court()
    cv2.line(image, (0, 200), (319, 150), (235, 235, 235), 5)
    cv2.line(image, (160, 239), (200, 60), (235, 235, 235), 3)
    image[:40] = (30, 40, 30)  # a dark fence: its edge with the court is no line
    segments = detect_court_lines(image, horizon_row=40)
    assert len(segments) == 2
    angles = sorted(np.degrees(np.arctan2(s[3] - s[1], s[2] - s[0])) % 180 for s in segments)
    assert angles == pytest.approx(
        [180 - np.degrees(np.arctan2(179, 40)), 180 - np.degrees(np.arctan2(50, 319))], abs=2
    )


def test_near_collinear_duplicates_merge_into_their_extent():
    merged = merge_segments(
        np.array([[0, 0, 50, 0], [40, 1, 100, 1], [0, 50, 100, 50.0]]), angle_deg=5, distance_px=4
    )
    assert len(merged) == 2
    spans = sorted(abs(m[2] - m[0]) for m in merged)
    assert spans == pytest.approx([100, 100])


# A ball 5 m off at sunset, as the twin renders it (BGR; the 3 x 4 ball and a ring of court).
DUSK_BALL = np.array(
    [
        [[25, 42, 33], [28, 39, 34], [29, 44, 35], [31, 39, 33], [29, 38, 32]],
        [[29, 41, 35], [30, 49, 46], [24, 66, 57], [27, 53, 44], [33, 43, 35]],
        [[25, 44, 41], [28, 64, 66], [25, 75, 78], [24, 65, 65], [24, 47, 38]],
        [[22, 46, 36], [26, 63, 66], [22, 71, 78], [23, 64, 64], [23, 43, 37]],
        [[28, 40, 30], [28, 50, 36], [21, 59, 58], [25, 49, 45], [23, 36, 26]],
        [[25, 39, 27], [22, 40, 29], [26, 41, 31], [26, 38, 31], [22, 34, 27]],
    ],
    np.uint8,
)


def test_a_far_ball_in_the_dusk_is_not_averaged_into_the_court():
    # It differs from the dark court by less than the daylight mean-shift window; the window
    # shrinks with the exposure.
    rng = np.random.default_rng(5)
    image = np.clip(rng.normal((26, 41, 32), 2.0, (240, 320, 3)), 0, 255).astype(np.uint8)
    image[99:105, 149:154] = DUSK_BALL
    found = detect_balls(image, PixelSizeModel(0.5, 4.3))
    assert [d.centre_px for d in found] == [pytest.approx((151, 101.5), abs=0.8)]
    # With the daylight window the ball's blob is averaged into the court and comes out too
    # dark for a ball; only the floor kept for a blob that is much redder than its court
    # (min_value_contrasted) still lets it through, so that floor is held at daylight's here;
    # and the spot stage (ball_spots.py), which finds it without the mean shift, is off.
    daylight_window = BallDetectorParams(
        meanshift_min_scale=1.0, meanshift_reference_level=1.0, min_value_contrasted=60, spots=None
    )
    assert detect_balls(image, PixelSizeModel(0.5, 4.3), daylight_window) == []


def test_a_dim_ball_much_redder_than_its_court_is_a_ball_below_the_daylight_value_floor():
    # A far ball on a sunset render (8 m, 3 x 3 px): value ~58, under the daylight floor of
    # 60 once its blob is averaged, but its R - B stands ~30 above the court's (~0).
    rng = np.random.default_rng(7)
    image = np.clip(rng.normal((26, 38, 27), 2.0, (240, 320, 3)), 0, 255).astype(np.uint8)
    image[99:102, 149:152] = (24, 56, 58)
    params = BallDetectorParams()
    assert params.min_value_contrasted < 58 < params.min_value + 1
    found = detect_balls(image, PixelSizeModel(0.5, 4.3), params)
    assert [d.centre_px for d in found] == [pytest.approx((150, 100), abs=0.8)]
    # (the spot stage, which has no value floor, off)
    floor_at_daylight = BallDetectorParams(min_value_contrasted=params.min_value, spots=None)
    assert detect_balls(image, PixelSizeModel(0.5, 4.3), floor_at_daylight) == []


def test_a_tiny_vivid_blob_is_a_ball_but_a_pale_fringe_is_not():
    image = court()
    image[60:62, 100:102] = BALL_BGR  # a ball 10 m off: 2 x 2 px of optic yellow
    cv2.rectangle(image, (200, 40), (209, 90), (120, 150, 190), -1)  # a leg ...
    image[50:56, 210] = (40, 110, 130)  # ... and the orange fringe where it blurs into green
    image[70:72, 250:252] = (76, 95, 99)  # a pale speck (sensor noise on a line's edge)
    found = detect_balls(image, PixelSizeModel(0.5, 3.0))
    assert [d.centre_px for d in found] == [pytest.approx((100.5, 60.5), abs=0.6)]


def test_salt_and_pepper_noise_is_not_strung_into_lines():
    # A worn, grainy court of low saturation (a phone photo's), then 3% salt and pepper.
    rng = np.random.default_rng(3)
    image = np.clip(rng.normal((120, 140, 118), 6.0, (240, 320, 3)), 0, 255).astype(np.uint8)
    cv2.line(image, (0, 200), (319, 150), (235, 235, 235), 5)
    cv2.line(image, (160, 239), (200, 60), (235, 235, 235), 3)
    noise = rng.random(image.shape[:2])
    image[noise < 0.015] = 0
    image[noise > 0.985] = 255
    segments = detect_court_lines(image)
    assert len(segments) == 2


def test_letterbox_bars_are_found_through_noise_and_only_when_there():
    rng = np.random.default_rng(4)
    image = court(480, 640)
    image[:60] = image[420:] = 18  # bars lifted by an exposure boost
    noise = rng.random(image.shape[:2]) < 0.02
    image[noise] = 255
    rows = letterbox_rows(image)[:, 0]
    assert rows[:62].all() and rows[418:].all() and not rows[62:418].any()
    assert not letterbox_rows(court(480, 640)).any()
