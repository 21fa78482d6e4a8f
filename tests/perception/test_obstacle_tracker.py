"""Obstacles followed from frame to frame: confirmed, forgotten, their walk estimated."""

from __future__ import annotations

import numpy as np
import pytest

from ballbot.perception.obstacle_tracker import ObstacleTracker, Sighting, TrackerParams
from ballbot.planning.obstacle_layer import LayerParams

PARAMS = TrackerParams()
CAMERA_M = np.array([0.0, -6.0])  # the robot's camera, looking along +y at the players


def seen(surface_m, width_m: float = 0.4, camera_m=CAMERA_M) -> Sighting:
    return Sighting(
        centre_m=np.asarray(surface_m, float), width_m=width_m, camera_m=np.asarray(camera_m, float)
    )


def test_one_sighting_does_not_confirm_a_track():
    tracker = ObstacleTracker()
    tracker.update(0.0, [seen((0.0, 0.0))])
    assert len(tracker.tracks) == 1
    assert tracker.confirmed() == []


def test_a_second_sighting_within_confirm_s_confirms_it():
    tracker = ObstacleTracker()
    tracker.update(0.0, [seen((0.0, 0.0))])
    tracker.update(PARAMS.confirm_s - 0.05, [seen((0.05, 0.0))])
    assert [t.track_id for t in tracker.confirmed()] == [tracker.tracks[0].track_id]
    assert tracker.confirmed()[0].hits == 2


def test_a_second_sighting_too_late_does_not_confirm():
    tracker = ObstacleTracker()
    tracker.update(0.0, [seen((0.0, 0.0))])
    first = tracker.tracks[0].track_id
    tracker.update(PARAMS.confirm_s + 0.1, [seen((0.0, 0.0))])
    assert tracker.confirmed() == []
    assert first not in [t.track_id for t in tracker.tracks]  # the speckle's track was dropped


def test_an_unseen_track_is_forgotten_after_its_lifetime():
    tracker = ObstacleTracker()
    for t_s in (0.0, 0.1, 0.2):
        tracker.update(t_s, [seen((0.0, 0.0))])
    assert len(tracker.confirmed()) == 1
    for t_s in np.arange(0.3, 0.2 + PARAMS.lifetime_s - 0.01, 0.1):
        tracker.update(float(t_s), [])
        assert len(tracker.confirmed()) == 1, t_s
    tracker.update(0.2 + PARAMS.lifetime_s + 0.05, [])
    assert tracker.tracks == []


def test_a_walkers_velocity_is_estimated_within_a_quarter_metre_per_second_in_a_second():
    """1.2 m/s across the camera's view, seen at 15 Hz with 5 cm of noise on each sighting."""
    rng = np.random.default_rng(11)
    velocity = np.array([1.2, 0.3]) * 1.2 / np.hypot(1.2, 0.3)
    tracker = ObstacleTracker()
    start = np.array([-0.6, 0.0])
    for k in range(16):  # 0 to 1 s
        t_s = k / 15.0
        surface = start + velocity * t_s + rng.normal(0.0, 0.05, 2)
        tracker.update(t_s, [seen(surface, width_m=0.45, camera_m=surface - (0.0, 6.0))])
    (track,) = tracker.confirmed()
    assert np.hypot(*(track.velocity_mps - velocity)) < 0.25
    assert track.speed_mps == pytest.approx(1.2, abs=0.25)
    truth = start + velocity * 1.0 + (0.0, 0.225)  # half the width behind the surface seen
    assert np.hypot(*(track.centre_m - truth)) < 0.1


def test_a_standing_player_mostly_reads_slower_than_the_layers_walking_speed():
    """5 cm of noise at 15 Hz: the estimate wanders (0.25 m/s at times), under 0.3 m/s mostly."""
    rng = np.random.default_rng(12)
    tracker = ObstacleTracker()
    speeds = []
    for k in range(75):  # 5 s; the first second settles
        tracker.update(k / 15.0, [seen(rng.normal(0.0, 0.05, 2))])
        if k >= 15:
            speeds.append(tracker.confirmed()[0].speed_mps)
    assert np.median(speeds) < 0.15
    assert np.percentile(speeds, 95) < LayerParams().moving_mps


def test_two_players_two_metres_apart_keep_their_own_tracks():
    rng = np.random.default_rng(13)
    tracker = ObstacleTracker()
    ids = None
    for k in range(45):  # 3 s, side by side, walking up the court at 1 m/s
        t_s = k / 15.0
        players = [np.array([x, 1.0 * t_s]) for x in (-1.0, 1.0)]
        tracker.update(t_s, [seen(p + rng.normal(0.0, 0.05, 2)) for p in players[::-1]])
        if k >= 1:
            tracks = sorted(tracker.confirmed(), key=lambda t: t.centre_m[0])
            assert len(tracks) == 2, t_s
            ids = ids or [t.track_id for t in tracks]
            assert [t.track_id for t in tracks] == ids, t_s
    assert len(tracker.tracks) == 2
    for track, x in zip(tracks, (-1.0, 1.0), strict=True):
        assert track.centre_m[0] == pytest.approx(x, abs=0.2)
        assert track.velocity_mps == pytest.approx((0.0, 1.0), abs=0.25)


@pytest.mark.parametrize(
    ("surface", "camera", "width", "centre"),
    [
        ((3.0, 0.0), (0.0, 0.0), 0.5, (3.25, 0.0)),  # straight ahead
        ((0.0, 4.0), (0.0, 1.0), 0.6, (0.0, 4.3)),  # along +y
        ((3.0, 4.0), (0.0, 0.0), 1.0, (3.3, 4.4)),  # on a 3-4-5 diagonal
        ((3.0, 0.0), (0.0, 0.0), 0.1, (3.15, 0.0)),  # a thin blob counts min_width_m (0.3)
    ],
)
def test_the_centre_is_half_a_width_behind_the_surface_seen(surface, camera, width, centre):
    tracker = ObstacleTracker()
    tracker.update(0.0, [seen(surface, width_m=width, camera_m=camera)])
    np.testing.assert_allclose(tracker.tracks[0].centre_m, centre, atol=1e-12)
    assert tracker.tracks[0].width_m == pytest.approx(max(width, PARAMS.min_width_m))


def test_the_width_is_the_widest_seen_lately():
    tracker = ObstacleTracker()
    for k, width in enumerate([0.6, 0.4, 0.4, 0.4]):
        tracker.update(0.2 * k, [seen((0.0, 0.0), width_m=width)])
    assert tracker.tracks[0].width_m == pytest.approx(0.6)
    for k in range(4, 12):
        tracker.update(0.2 * k, [seen((0.0, 0.0), width_m=0.4)])
    assert tracker.tracks[0].width_m == pytest.approx(0.4)  # the wide one is over a second old


def _out_of_view(places):
    return np.zeros(len(places), bool)


def _followed(path_m, t_end_s: float) -> ObstacleTracker:
    """A tracker that saw ``path_m(t)`` at 15 Hz until ``t_end_s``."""
    tracker = ObstacleTracker()
    for t_s in np.arange(0.0, t_end_s, 1 / 15):
        tracker.update(float(t_s), [seen(path_m(float(t_s)))])
    return tracker


def test_a_bench_out_of_view_is_kept_for_its_standing_memory():
    """Seen standing 2.5 s (5 cm of wobble), then the car turns away: kept, not planned through."""
    t_end = 2.5
    tracker = _followed(lambda t: (0.05 * np.sin(3.0 * t), 0.0), t_end)
    for t_s in np.arange(t_end, t_end + PARAMS.standing_memory_s - 0.1, 0.5):
        tracker.update(float(t_s), [], _out_of_view)
    assert len(tracker.confirmed()) == 1
    assert PARAMS.standing_memory_s > 2 * PARAMS.memory_s
    tracker.update(t_end + PARAMS.standing_memory_s + 0.1, [], _out_of_view)
    assert tracker.tracks == []


def test_a_walker_out_of_view_is_forgotten_after_memory_s():
    """Walking 1 m/s: out of view it is kept only ``memory_s`` (it may be anywhere by then)."""
    t_end = 2.5
    tracker = _followed(lambda t: (1.0 * t, 0.0), t_end)
    tracker.update(t_end + PARAMS.memory_s - 0.2, [], _out_of_view)
    assert len(tracker.confirmed()) == 1
    tracker.update(t_end + PARAMS.memory_s + 0.2, [], _out_of_view)
    assert tracker.tracks == []


def test_a_bench_in_view_and_not_seen_goes_after_its_lifetime():
    """Standing is no reason to keep what a frame shows is not there."""
    t_end = 2.5
    tracker = _followed(lambda t: (0.0, 0.0), t_end)
    for t_s in np.arange(t_end, t_end + PARAMS.lifetime_s + 0.2, 1 / 15):
        tracker.update(float(t_s), [])  # in view (no in_view: all shown), unseen
    assert tracker.tracks == []


def _heights(*lows) -> ObstacleTracker:
    """A standing track, each frame's sighting of it with ``low`` in turn."""
    tracker = ObstacleTracker()
    for k, low in enumerate(lows):
        sighting = Sighting(centre_m=np.array([0.0, 0.0]), width_m=0.4, camera_m=CAMERA_M, low=low)
        tracker.update(k / 15, [sighting])
    return tracker


def test_a_track_seen_whole_and_low_is_low_and_one_never_seen_whole_is_not():
    assert _heights(None, None, True, None).tracks[0].low  # a bench, seen whole once
    assert not _heights(None, None, None, None).tracks[0].low  # the view cut it each time
    assert _heights(True).tracks[0].low


def test_a_track_once_seen_tall_is_never_low():
    """A player seen whole from near reads low only where the view cut them: tall wins."""
    assert not _heights(True, False, True).tracks[0].low
    assert not _heights(False, True, True).tracks[0].low
