"""What stands on the court: a player's legs and shoes masked, lines beside them gated out."""

from __future__ import annotations

import cv2
import numpy as np

from ballbot.perception.court_lines import LineDetectorParams, line_mask, lines_in_mask
from ballbot.perception.foreground import covered_fraction, foreground_mask, gate_lines

# Skin as saturated as a suntanned leg (S 118 of 255): skin as pale as sunset-lit paint (S 90)
# is taken for paint by colour, and only the short-vertical gate is left against its edges.
COURT_BGR, LINE_BGR, SKIN_BGR, SHOE_BGR = (
    (77, 107, 61),
    (235, 235, 235),
    (110, 150, 205),
    (245, 245, 245),
)


def court_image(player: bool, seed: int = 0) -> np.ndarray:
    """A 320x240 view of the court: a line across the bottom, one far away, maybe a player."""
    rng = np.random.default_rng(seed)
    image = np.full((240, 320, 3), COURT_BGR, np.uint8)
    image[:60] = (40, 30, 20)  # the fence above the horizon
    cv2.line(image, (0, 200), (319, 150), LINE_BGR, 5)
    cv2.line(image, (0, 95), (319, 90), LINE_BGR, 2)
    if player:
        for x in (150, 172):  # two legs standing on the court, white shoes at their feet
            cv2.rectangle(image, (x, 40), (x + 12, 128), SKIN_BGR, -1)
            cv2.rectangle(image, (x - 4, 128), (x + 18, 136), SHOE_BGR, -1)
    noise = rng.normal(0, 2.0, image.shape)
    return np.clip(image + noise, 0, 255).astype(np.uint8)


def detect(image: np.ndarray):
    params = LineDetectorParams()
    stripes = line_mask(image, params, 62)
    return stripes, lines_in_mask(stripes, params)


def test_a_clean_court_has_nothing_standing_on_it():
    for seed in range(3):
        image = court_image(player=False, seed=seed)
        stripes, _ = detect(image)
        assert not foreground_mask(image, 62, paint=stripes > 0).any()


def test_a_players_legs_and_shoes_are_masked_and_their_lines_gated_out():
    image = court_image(player=True)
    stripes, segments = detect(image)
    mask = foreground_mask(image, 62, paint=stripes > 0)
    legs = np.zeros(mask.shape, bool)
    legs[62:128, 150:184] = True
    assert mask[legs].mean() > 0.9
    assert mask[128:137, 148:188].mean() > 0.8  # the shoes, paint-coloured, join the legs
    assert mask[150:240].mean() < 0.05  # the near court and its line are not
    shoes = covered_fraction(segments, mask) > 0.5
    assert shoes.any(), "the shoes' edges look like a short far line"
    keep = gate_lines(segments, mask)
    assert not keep[shoes].any()
    long = np.hypot(segments[:, 2] - segments[:, 0], segments[:, 3] - segments[:, 1]) > 200
    assert long.any() and keep[long].all()  # the court lines stay


def test_short_near_vertical_segments_are_not_court_lines():
    segments = np.array([[100.0, 100.0, 102.0, 120.0], [100.0, 100.0, 102.0, 180.0]])
    assert gate_lines(segments, None).tolist() == [False, True]
