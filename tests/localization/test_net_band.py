"""The net's white band: found above the horizon, predicted per particle, scored two-sided."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ballbot.geometry import ballbot_robot, itf_doubles_court
from ballbot.hal.calibration import ideal_rig_calibration
from ballbot.hal.rig_frames import Side, T_robot_from_camera
from ballbot.localization.court_model import court_model
from ballbot.localization.localizer import Localizer
from ballbot.localization.mcl import MclParams, MonteCarloLocalization
from ballbot.localization.net_band import (
    BandParams,
    band_centreline,
    band_factor,
    band_segments,
    expected_band,
)
from ballbot.localization.priors import StartPrior
from ballbot.perception.camera import horizon_row

RIG = ideal_rig_calibration(ballbot_robot())
K = RIG.left
TILT = math.radians(12.0)
T_RC = T_robot_from_camera(RIG, 0.0, TILT, Side.LEFT)
BAND = band_centreline()
FACING_NET = np.array([-5.0, -2.0, math.radians(10.0)])  # 5 m from the net, looking at it


def test_the_band_runs_from_the_centre_strap_to_the_posts_half_its_depth_below_the_cord():
    court = itf_doubles_court()
    assert BAND.shape == (2, 2, 3)
    assert np.allclose(BAND[:, 0], [0.0, 0.0, court.net_height_centre_m - 0.03])
    assert sorted(BAND[:, 1, 1]) == pytest.approx([-court.post_y_m, court.post_y_m])
    assert np.allclose(BAND[:, 1, 2], court.net_height_posts_m - 0.03)
    assert not BAND.flags.writeable


def test_the_band_is_expected_above_the_horizon_and_not_behind_the_camera():
    seen = expected_band(FACING_NET[None], BAND, T_RC, K, BandParams())
    assert len(seen.segments) >= 1 and set(seen.particle) == {0}
    assert np.all(seen.segments[:, [1, 3]] < horizon_row(K, TILT))
    away = FACING_NET + np.array([0.0, 0.0, math.pi])
    assert len(expected_band(away[None], BAND, T_RC, K, BandParams()).segments) == 0
    far = np.array([-11.0, -2.0, 0.0])  # 11 m: within range; 13 m: beyond
    assert len(expected_band(far[None], BAND, T_RC, K, BandParams(max_range_m=10.0)).segments) == 0


def test_the_true_place_scores_best_and_a_place_nearer_or_farther_from_the_net_less():
    seen = expected_band(FACING_NET[None], BAND, T_RC, K, BandParams()).segments
    poses = FACING_NET + np.array([[0.0, 0, 0], [0.6, 0, 0], [-0.6, 0, 0], [-12.0, 0, 0]])
    factor = band_factor(poses, BAND, seen, T_RC, K)
    assert factor[0] == pytest.approx(2.0 ** len(seen) + 1.0, rel=0.05)
    assert factor[1] < 0.8 * factor[0] and factor[2] < 0.8 * factor[0]  # two-sided
    assert factor[3] == pytest.approx(2.0)  # expects no band: neither rewarded nor missed


def test_a_band_expected_where_none_is_seen_costs_at_most_the_miss():
    factor = band_factor(FACING_NET[None], BAND, np.zeros((0, 4)), T_RC, K)
    assert 1.0 <= factor[0] < 2.0
    seen = expected_band(FACING_NET[None], BAND, T_RC, K, BandParams()).segments
    outlier = np.array([[10.0, 5.0, 60.0, 5.0]])  # a white thing matching nothing
    both = band_factor(FACING_NET[None], BAND, np.vstack([seen, outlier]), T_RC, K)
    alone = band_factor(FACING_NET[None], BAND, seen, T_RC, K)
    assert both[0] == pytest.approx(alone[0])


def test_band_segments_finds_a_thin_light_stripe_above_the_horizon_only():
    image = np.full((K.height_px, K.width_px, 3), 20, np.uint8)  # a dark fence ...
    horizon = horizon_row(K, TILT)
    image[int(horizon) :] = (60, 110, 60)  # ... and the court below the horizon
    image[30:33, 40:280] = 240  # the band
    image[5:60, 300:303] = 240  # a post's light edge, upright: not the band
    image[150:153, 20:300] = 240  # a court line: below the horizon, not looked at here
    found = band_segments(image, horizon)
    assert len(found) >= 1
    assert np.all(np.abs(found[:, [1, 3]] - 31.0) <= 3.0)
    assert np.all(found[:, [0, 2]].max(axis=1) < 290)


def test_the_unknown_start_looks_for_the_band_and_a_known_start_only_once_lost():
    rng = np.random.default_rng(0)
    unknown = Localizer(StartPrior.UNKNOWN, rng, particles=100)
    assert unknown.filter.params.band == BandParams() and unknown.filter.looks_for_band
    known = Localizer(StartPrior.CORNER, rng).filter
    assert known.params.band == BandParams(while_tracking=False)
    assert not known.looks_for_band  # tracking the corner start: a player's kit is no band
    known.update(np.zeros((0, 4)), T_RC, K, t_s=0.0)
    known._lose(new_answer=False)  # as a kidnap does
    assert known.looks_for_band


def test_the_filter_weighs_particles_by_the_band_seen():
    poses = FACING_NET + np.array([[0.0, 0, 0], [0.8, 0, 0]])
    seen = expected_band(FACING_NET[None], BAND, T_RC, K, BandParams()).segments
    weights = {}
    for band in (None, BandParams()):
        mcl = MonteCarloLocalization(
            poses, court_model(), np.random.default_rng(0), MclParams(band=band, resample_below=0)
        )
        mcl.update(np.zeros((0, 4)), T_RC, K, t_s=0.0, band=seen)
        weights[band is None] = mcl.weights
    assert weights[True][0] == pytest.approx(weights[True][1])  # not looked for: no effect
    assert weights[False][0] > 1.3 * weights[False][1]


def test_a_light_sliver_cut_off_by_the_top_of_the_image_is_not_the_band():
    image = np.full((K.height_px, K.width_px, 3), 20, np.uint8)  # a dark fence ...
    horizon = horizon_row(K, TILT)
    for u in range(K.width_px):
        image[: 4 + u // 40, u] = 230  # ... under a sky seen 4-12 rows deep
    image[int(horizon) :] = (60, 110, 60)
    assert len(band_segments(image, horizon)) == 0
    image[30:33, 40:280] = 240  # the band is still found under it
    assert len(band_segments(image, horizon)) >= 1
