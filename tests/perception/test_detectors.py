"""Detectors on synthetic images: what they must find and what they must not."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from ballbot.perception.ball_detector import DetectionTrace, PixelSizeModel, detect_balls
from ballbot.perception.color_threshold import detect_ball_by_threshold
from ballbot.perception.court_lines import detect_court_lines, merge_segments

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
