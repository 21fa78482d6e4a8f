"""The tracker: a one-frame false positive never becomes a target; a real ball soon does."""

from __future__ import annotations

import numpy as np

from ballbot.perception.ball_tracker import BallTracker, TrackerParams
from ballbot.perception.stereo import BallPosition, Method

FRAME_S = 1 / 15


def seen_at(x, y, sigma=0.03):
    return BallPosition(
        position_m=np.array([x, y, 0.0335]),
        covariance_m2=np.eye(2) * sigma**2,
        method=Method.MONO,
        range_m=3.0,
    )


def test_an_isolated_one_frame_false_positive_is_never_confirmed(rng):
    tracker = BallTracker()
    confirmed_ever = set()
    for k in range(60):
        measurements = [seen_at(2.0 + rng.normal(0, 0.02), 1.0 + rng.normal(0, 0.02))]
        if k == 20:
            measurements.append(seen_at(-4.0, 3.0))  # a stone, once
        for track in tracker.update(k * FRAME_S, measurements):
            confirmed_ever.add(tuple(np.round(track.position_m, 0)))
    assert confirmed_ever == {(2.0, 1.0)}
    assert len(tracker.tracks) == 1


def test_a_real_ball_is_confirmed_within_a_few_frames_and_found_stationary(rng):
    tracker = BallTracker()
    confirmed_at = None
    for k in range(40):
        t = k * FRAME_S
        tracker.update(t, [seen_at(1.0 + rng.normal(0, 0.02), -2.0 + rng.normal(0, 0.02))])
        if confirmed_at is None and tracker.confirmed():
            confirmed_at = k
    assert confirmed_at is not None and confirmed_at <= 3  # the third sighting
    (track,) = tracker.confirmed()
    assert np.allclose(track.position_m, [1, -2], atol=0.05)
    assert tracker.stationary(39 * FRAME_S) == [track]


def test_a_rolling_ball_is_followed_and_is_not_stationary(rng):
    tracker = BallTracker()
    for k in range(45):
        t = k * FRAME_S
        tracker.update(t, [seen_at(1.5 * t + rng.normal(0, 0.02), 0.5)])
    (track,) = tracker.confirmed()
    assert np.isclose(track.velocity_mps[0], 1.5, atol=0.2)
    assert tracker.stationary(45 * FRAME_S) == []


def test_a_ball_unseen_for_long_is_dropped():
    tracker = BallTracker(TrackerParams(lost_after_s=0.5))
    for k in range(10):
        tracker.update(k * FRAME_S, [seen_at(0.0, 0.0)])
    assert tracker.confirmed()
    for k in range(10, 30):
        tracker.update(k * FRAME_S, [])
    assert tracker.tracks == []


def test_a_coasting_track_is_no_target_but_keeps_its_id_when_seen_again():
    tracker = BallTracker()
    for k in range(5):
        (first,) = tracker.update(k * FRAME_S, [seen_at(3.0, 1.0)]) or [None]
    assert first is not None
    # Hidden behind a leg for 0.4 s: still tracked, no longer offered as a target.
    for k in range(5, 11):
        targets = tracker.update(k * FRAME_S, [])
    assert targets == [] and tracker.confirmed() == [first]
    (again,) = tracker.update(11 * FRAME_S, [seen_at(3.0, 1.0)])
    assert again.track_id == first.track_id
