"""The obstacle metrics as functions of a truth log: gaps, windows, no players, and judging."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ballbot.scenario import Criterion, MetricConfig, MetricKind, Op
from sim.contacts import ContactEpisode
from sim.obstacle_metrics import ObstacleLog, footprint_gap_m
from sim.referee import TruthLog, compute_metrics, judge

FOOTPRINT = (-0.06, 0.475, 0.14)


def test_the_gap_is_from_the_footprint_rectangle_to_the_cylinder_surface():
    radius = np.array([0.2])
    cases = [
        # (pose, cylinder axis, gap)
        ((0.0, 0.0, 0.0), (1.0, 0.0), 1.0 - 0.475 - 0.2),  # ahead
        ((0.0, 0.0, 0.0), (-1.0, 0.0), 1.0 - 0.06 - 0.2),  # behind
        ((0.0, 0.0, 0.0), (0.2, -1.0), 1.0 - 0.14 - 0.2),  # beside
        ((0.0, 0.0, 0.0), (1.475, 1.14), math.sqrt(2.0) - 0.2),  # off the front-left corner
        ((1.0, 2.0, math.pi / 2), (1.0, 3.0), 1.0 - 0.475 - 0.2),  # turned: ahead is +y
        ((1.0, 2.0, math.pi / 2), (2.0, 2.2), 1.0 - 0.14 - 0.2),  # ... and its right is +x
        ((0.0, 0.0, 0.0), (0.3, 0.0), 0.0),  # over the car
        ((0.0, 0.0, 0.0), (0.6, 0.0), 0.0),  # overlapping its front
    ]
    for pose, axis, gap in cases:
        got = footprint_gap_m(np.array([pose]), np.array([[axis]]), radius, FOOTPRINT)
        assert got.shape == (1, 1)
        assert got[0, 0] == pytest.approx(gap, abs=1e-12), (pose, axis)


def log_with(player_xy_m: np.ndarray, radius_m, contacts=()) -> TruthLog:
    """A car driving along x at 1 m/s, sampled at 50 Hz, beside players."""
    n = len(player_xy_m)
    t = np.arange(n) / 50.0
    return TruthLog(
        t_s=t,
        pose=np.column_stack([t, np.zeros(n), np.zeros(n)]),
        speed_mps=np.ones(n),
        commanded_speed_mps=np.ones(n),
        encoder_distance_m=t,
        balls_m=np.zeros((n, 0, 3)),
        balls_held=np.zeros((n, 0), bool),
        ball_in_front=np.zeros((n, 0), bool),
        obstacles=ObstacleLog(
            player_xy_m=player_xy_m,
            player_radius_m=np.asarray(radius_m, float),
            contacts=tuple(contacts),
        ),
    )


def metric(kind: MetricKind, from_s=0.0, to_s=9.0) -> MetricConfig:
    return MetricConfig(name=kind.value, kind=kind, from_s=from_s, to_s=to_s)


def test_the_least_gap_is_over_every_player_and_the_windows_samples():
    n = 101  # 2 s: the car goes from x = 0 to 2
    # One player passed 0.7 m aside; one 0.6 m aside and still ahead at the end.
    standing = np.tile([[1.0, 0.7], [3.0, -0.6]], (n, 1, 1))
    log = log_with(standing, [0.25, 0.3])
    gap = metric(MetricKind.MIN_PLAYER_DISTANCE)
    assert compute_metrics((gap,), log)[gap.name] == pytest.approx(0.7 - 0.14 - 0.25)
    # In the last 0.2 s (x from 1.8 to 2) the first is behind; the second, ahead, is nearer.
    late = metric(MetricKind.MIN_PLAYER_DISTANCE, from_s=1.8)
    front_gap = math.hypot(3.0 - 2.0 - 0.475, 0.6 - 0.14) - 0.3
    assert compute_metrics((late,), log)[late.name] == pytest.approx(front_gap, abs=1e-9)


def test_with_no_players_the_least_gap_is_infinite_and_passes_a_lower_bound():
    log = log_with(np.zeros((10, 0, 2)), [])
    value = compute_metrics((metric(MetricKind.MIN_PLAYER_DISTANCE),), log)
    assert value["min_player_distance_m"] == math.inf
    far_enough = Criterion(metric="min_player_distance_m", op=Op.GE, threshold=0.3)
    assert judge((far_enough,), value)[0].passed
    close = Criterion(metric="min_player_distance_m", op=Op.LT, threshold=0.3)
    assert not judge((close,), value)[0].passed
    assert not judge((far_enough,), {"min_player_distance_m": math.nan})[0].passed


def test_contact_episodes_are_counted_in_the_window_they_start_in():
    episodes = [
        ContactEpisode(start_s=0.5, obstacle="player_0", player=True),
        ContactEpisode(start_s=1.0, obstacle="net", player=False),
        ContactEpisode(start_s=1.5, obstacle="player_1", player=True),
    ]
    log = log_with(np.zeros((101, 2, 2)), [0.27, 0.27], episodes)
    values = compute_metrics(
        (
            metric(MetricKind.PLAYER_CONTACTS),
            metric(MetricKind.COLLISIONS),
            MetricConfig(name="late", kind=MetricKind.COLLISIONS, from_s=0.9, to_s=2.0),
        ),
        log,
    )
    assert values == {"player_contacts": 2, "collisions": 3, "late": 2}
    empty = MetricConfig(name="e", kind=MetricKind.COLLISIONS, from_s=0.505, to_s=0.515)
    assert math.isnan(compute_metrics((empty,), log)["e"])  # no samples: nothing was watched
