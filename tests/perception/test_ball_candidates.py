"""The detector's fixes for real courts: colour against the court, crops, touching balls, lines."""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np
import pytest

from ballbot.perception.ball_candidates import (
    CandidateParams,
    candidate_regions,
    contrast_map,
    despeckled,
)
from ballbot.perception.ball_detector import BallDetectorParams, DetectionTrace, detect_balls
from ballbot.perception.ball_size import PixelSizeModel
from ballbot.perception.blob_split import inscribed_part, split_blob

COURT_BGR = (77, 107, 61)
BALL_BGR = (80, 250, 225)
ANY_SIZE = PixelSizeModel(1.5, 38.0)


def court(colour=COURT_BGR, height=240, width=320):
    image = np.zeros((height, width, 3), np.uint8)
    image[:] = colour
    return image


def test_two_touching_balls_give_two_detections():
    image = court()
    cv2.circle(image, (100, 150), 8, BALL_BGR, -1)
    cv2.circle(image, (116, 150), 8, BALL_BGR, -1)
    found = detect_balls(image, ANY_SIZE)
    centres = sorted(d.centre_px for d in found)
    assert len(centres) == 2
    assert centres[0] == pytest.approx((100, 150), abs=1.5)
    assert centres[1] == pytest.approx((116, 150), abs=1.5)


def test_a_merged_blob_of_two_balls_splits_in_two_and_a_single_ball_does_not():
    two = np.zeros((40, 60), np.uint8)
    cv2.circle(two, (20, 20), 9, 1, -1)
    cv2.circle(two, (37, 20), 9, 1, -1)
    parts = split_blob(two.astype(bool))
    assert len(parts) == 2
    assert sum(int(p.sum()) for p in parts) == int(two.sum())
    assert not (parts[0] & parts[1]).any()
    one = np.zeros((40, 60), np.uint8)
    cv2.ellipse(one, (30, 20), (12, 8), 0, 0, 360, 1, -1)  # a ball seen a little oblique
    assert len(split_blob(one.astype(bool))) == 1


def test_a_ball_on_a_court_line_is_found():
    image = court()
    cv2.line(image, (0, 150), (319, 150), (235, 235, 235), 5)
    cv2.circle(image, (160, 147), 7, BALL_BGR, -1)
    found = detect_balls(image, ANY_SIZE)
    assert [d.centre_px for d in found] == [pytest.approx((160, 147), abs=1.5)]


def test_a_pale_ball_is_found_by_its_contrast_with_the_court_around_it():
    # A far ball in haze: R - B only 15 (the absolute gate asks 20), but the court's is -10.
    image = court((140, 165, 130))
    cv2.circle(image, (200, 120), 4, (125, 170, 142), -1)
    params = BallDetectorParams()
    assert int(image[120, 200, 2]) - int(image[120, 200, 0]) < params.candidates.red_minus_blue
    contrast = contrast_map(image, params.candidates)
    assert contrast[120, 200] >= params.candidates.relative_red_minus_blue
    # The classical stages (the learned check is fitted to real photos' texture, which this
    # flat synthetic court lacks: it is judged on the photos, by cross-validation).
    unchecked = BallDetectorParams(check=None)
    found = detect_balls(image, ANY_SIZE, unchecked)
    assert [d.centre_px for d in found] == [pytest.approx((200, 120), abs=1.0)]
    absolute_only = dataclasses.replace(
        unchecked,
        candidates=dataclasses.replace(params.candidates, relative_red_minus_blue=255),
        min_pale_contrast=255.0,
        spots=None,  # the spot stage (ball_spots.py) finds it by its yellowness instead
    )
    assert detect_balls(image, ANY_SIZE, absolute_only) == []


def test_the_crop_scales_with_the_candidate_and_a_big_half_shaded_ball_is_found_whole():
    # Only the lit top of a 42 px ball is a candidate (the shaded half is too dark for it);
    # a crop a fixed 5 px wider would cut the ball and reject it as leaking out.
    image = court()
    cv2.circle(image, (160, 120), 21, (15, 50, 45), -1)  # shaded: R 45, too dark a red
    cv2.ellipse(image, (160, 120), (21, 21), 0, 180, 360, BALL_BGR, -1)  # the lit top half
    trace = DetectionTrace()
    found = detect_balls(image, ANY_SIZE, BallDetectorParams(check=None), trace=trace)
    box, _ = trace.crops[0]
    candidate_rows = np.nonzero(trace.candidates.any(axis=1))[0]
    height = candidate_rows.max() - candidate_rows.min() + 1
    assert box[3] >= 2.0 * height
    assert len(found) == 1
    assert found[0].radius_px == pytest.approx(21, abs=2.0)
    fixed = BallDetectorParams(check=None, crop_margin_frac=0.0)
    assert detect_balls(image, ANY_SIZE, fixed) == []


def test_salt_noise_is_removed_and_a_clean_image_is_left_alone():
    rng = np.random.default_rng(9)
    image = court()
    cv2.circle(image, (100, 100), 2, BALL_BGR, -1)
    assert despeckled(image, CandidateParams().impulse_fraction) is image
    noisy = image.copy()
    salt = rng.random(image.shape[:2]) < 0.02
    noisy[salt] = 255
    cleaned = despeckled(noisy, CandidateParams().impulse_fraction)
    assert (cleaned[salt] == COURT_BGR).all(axis=1).mean() > 0.95
    assert (cleaned[100, 100] == BALL_BGR).all()  # the 5 px ball keeps its colour


def test_a_ball_grown_into_the_tape_beside_it_is_cut_out_but_a_yellow_bar_is_no_ball():
    blob = np.zeros((30, 50), np.uint8)
    cv2.circle(blob, (15, 15), 6, 1, -1)
    cv2.rectangle(blob, (21, 13), (45, 16), 1, -1)  # a thin wing: the net's tape
    part = inscribed_part(blob.astype(bool))
    rows, cols = np.nonzero(part)
    assert (cols.min(), cols.max(), rows.min(), rows.max()) == pytest.approx((9, 21, 9, 21), abs=1)
    bar = np.zeros((30, 70), np.uint8)
    cv2.rectangle(bar, (5, 9), (64, 20), 1, -1)  # as thick as a ball all along
    assert inscribed_part(bar.astype(bool)) is None


def test_a_ball_joined_to_a_glow_of_court_is_examined_by_its_absolute_pixels():
    mask = np.zeros((60, 80), bool)
    mask[20:24, 10:60] = True  # the relative test joins a 3 px ball to 50 px of glow
    absolute = np.zeros_like(mask)
    absolute[20:23, 30:33] = True  # only the ball passes the absolute test
    regions = candidate_regions(mask, absolute, lambda row: (0.5, 4.0), most=24)
    assert [box for box, _ in regions] == [(30, 20, 3, 3)]
