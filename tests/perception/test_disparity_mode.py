"""SGBM's aggregation is a setting: every mode finds the disparity of a shifted textured pair."""

from __future__ import annotations

import numpy as np
import pytest

from ballbot.geometry import ballbot_robot
from ballbot.hal.calibration import ideal_rig_calibration
from ballbot.perception.disparity import MatcherParams, SgbmMode, StereoMatcher

SHIFT_PX = 12


def shifted_pair() -> tuple[np.ndarray, np.ndarray]:
    """A random-texture left image and the right one seeing it SHIFT_PX nearer the left edge."""
    rng = np.random.default_rng(3)
    texture = rng.integers(0, 256, (240, 320 + SHIFT_PX), dtype=np.uint8)
    texture = np.repeat(np.repeat(texture[::2, ::2], 2, axis=0), 2, axis=1)[:240]
    return texture[:, :320].copy(), texture[:, SHIFT_PX : SHIFT_PX + 320].copy()


@pytest.mark.parametrize("mode", list(SgbmMode))
def test_each_mode_finds_the_shift_of_a_textured_pair(mode):
    matcher = StereoMatcher(ideal_rig_calibration(ballbot_robot()), MatcherParams(mode=mode))
    left, right = shifted_pair()
    disparity = matcher.disparity(left, right)
    found = disparity[20:-20, 80:-20]
    assert np.mean(found > 0) > 0.9
    assert np.median(found[found > 0]) == pytest.approx(SHIFT_PX, abs=0.25)


def test_the_mode_defaults_to_one_pass_of_five_paths_and_refuses_what_is_not_a_mode():
    # SGBM_3WAY's disparities differ between OpenCV 4.6 (the robot's) and 5: see SgbmMode.
    assert MatcherParams().mode is SgbmMode.SGBM
    with pytest.raises(ValueError, match="SgbmMode"):
        MatcherParams(mode="3way")
