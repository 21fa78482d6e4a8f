"""The match metrics as functions of synthetic truth logs: dead balls, deliveries, incursions."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ballbot.scenario import Criterion, MetricConfig, MetricKind, Op
from sim.match_metrics import MatchLog, dead_indices, on_court_lines
from sim.referee import TruthLog, compute_metrics, judge

HZ = 50.0
FOOTPRINT = (-0.06, 0.475, 0.14)
PARKED_BALL = (150.0, 0.0, 0.033)  # where sim/world.py keeps a ball that has not appeared
PARK = (-0.5, -6.4, math.pi / 2)
DELIVER = (-12.5, -1.0, 0.0)


def truth(
    balls_m: np.ndarray,
    *,
    held: np.ndarray | None = None,
    in_front: np.ndarray | None = None,
    pose: np.ndarray | None = None,
    match: MatchLog | None = None,
) -> TruthLog:
    """A log at 50 Hz of (N, B, 3) ball centres; the car parked unless ``pose`` says."""
    n, b = balls_m.shape[:2]
    t = np.arange(n) / HZ
    return TruthLog(
        t_s=t,
        pose=np.tile(PARK, (n, 1)) if pose is None else pose,
        speed_mps=np.zeros(n),
        commanded_speed_mps=np.zeros(n),
        encoder_distance_m=np.zeros(n),
        balls_m=balls_m,
        balls_held=np.zeros((n, b), bool) if held is None else held,
        ball_in_front=np.zeros((n, b), bool) if in_front is None else in_front,
        match=match or MatchLog(),
    )


def rolling(n: int, *, appear: int = 0, stop: int, speed_mps: float = 1.0) -> np.ndarray:
    """(N, 3) a ball parked until sample ``appear``, rolling along x until ``stop``, then still."""
    out = np.tile([-3.0, 2.0, 0.033], (n, 1))
    moving = np.clip(np.arange(n) - appear, 0, stop - appear) / HZ * speed_mps
    out[:, 0] += moving
    out[:appear] = PARKED_BALL
    return out


def metric(kind: MetricKind, from_s: float = 0.0, to_s: float = 100.0) -> MetricConfig:
    return MetricConfig(name=kind.value, kind=kind, from_s=from_s, to_s=to_s)


def value(log: TruthLog, kind: MetricKind, **window) -> float:
    m = metric(kind, **window)
    return compute_metrics((m,), log)[m.name]


def test_a_ball_at_rest_from_the_start_outside_play_is_dead_at_once():
    log = truth(np.tile([[[-3.0, 2.0, 0.033]]], (100, 1, 1)))
    assert list(dead_indices(log)) == [0]
    assert value(log, MetricKind.DEAD_BALLS) == 1.0


def test_a_ball_that_comes_to_rest_during_a_point_is_dead_when_the_point_ends():
    # Appears at 1 s, rolls until 2 s; the point is live from 0.5 s to 3 s.
    ball = rolling(300, appear=50, stop=100)
    log = truth(ball[:, None], match=MatchLog(live_s=((0.5, 3.0),)))
    assert log.t_s[dead_indices(log)[0]] == pytest.approx(3.0)
    assert value(log, MetricKind.DEAD_BALLS, to_s=2.9) == 0.0
    assert value(log, MetricKind.DEAD_BALLS, from_s=3.0) == 1.0
    # With no point on, it is dead as soon as it stops (and stays still 0.5 s): at the first
    # sample that has it where the one before did.
    quiet = truth(ball[:, None])
    assert quiet.t_s[dead_indices(quiet)[0]] == pytest.approx(2.0 + 1.0 / HZ)


def test_a_ball_waiting_to_appear_a_short_rest_or_a_held_ball_is_not_dead():
    waiting = np.tile([[PARKED_BALL]], (100, 1, 1))  # outside the fence: not on the court
    assert list(dead_indices(truth(waiting))) == [-1]
    # At rest 0.4 s between two rolls, then rolling to the end.
    ball = rolling(100, stop=100)
    ball[30:50] = ball[30]
    ball[50:, 0] = ball[30, 0] + np.arange(50) / HZ
    assert list(dead_indices(truth(ball[:, None]))) == [-1]
    still = np.tile([[[-3.0, 2.0, 0.1]]], (100, 1, 1))  # still, in the car's tube
    assert list(dead_indices(truth(still, held=np.ones((100, 1), bool)))) == [-1]


def delivered_log(near_deliver: bool, *, n: int = 400) -> TruthLog:
    """A ball dead at 0, picked up at 2 s, ejected at 6 s with the car at (or off) the pose."""
    ball = np.tile([-3.0, 2.0, 0.033], (n, 1))
    held = np.zeros((n, 1), bool)
    held[100:300] = True
    ball[100:300] = (-3.0, 2.0, 0.1)  # carried (where does not matter: held)
    ball[300:] = (-12.0, -1.0, 0.033)
    in_front = np.zeros((n, 1), bool)
    in_front[300:] = True
    pose = np.tile(PARK, (n, 1))
    pose[250:] = DELIVER if near_deliver else (-9.0, -1.0, 0.0)
    match = MatchLog(park=PARK, deliver=DELIVER)
    return truth(ball[:, None], held=held, in_front=in_front, pose=pose, match=match)


def test_a_dead_ball_ejected_at_the_delivery_pose_is_retrieved_with_its_time():
    log = delivered_log(near_deliver=True)
    assert value(log, MetricKind.BALLS_RETRIEVED) == 1.0
    assert value(log, MetricKind.RETRIEVAL_TIME_MEAN) == pytest.approx(6.0)
    assert value(log, MetricKind.RETRIEVAL_TIME_MAX) == pytest.approx(6.0)
    # Counted in the window it is delivered in.
    assert value(log, MetricKind.BALLS_RETRIEVED, to_s=5.9) == 0.0
    assert math.isnan(value(log, MetricKind.RETRIEVAL_TIME_MEAN, to_s=5.9))


def test_a_ball_ejected_away_from_the_delivery_pose_is_not_retrieved_and_fails_its_criterion():
    log = delivered_log(near_deliver=False)
    assert value(log, MetricKind.BALLS_RETRIEVED) == 0.0
    mean = value(log, MetricKind.RETRIEVAL_TIME_MEAN)
    assert math.isnan(mean)
    quick = Criterion(metric="retrieval_time_mean", op=Op.LE, threshold=30.0)
    assert not judge((quick,), {"retrieval_time_mean": mean})[0].passed


def test_the_footprint_is_on_the_court_when_it_overlaps_its_outer_rectangle():
    hx, hy = 23.77 / 2, 10.97 / 2
    cases = [
        ((0.0, -hy - 0.13, 0.0), True),  # along the sideline, its side 1 cm over the line
        ((0.0, -hy - 0.15, 0.0), False),  # ... 1 cm clear of the line's outer edge
        ((0.0, -hy - 0.15, math.pi), False),
        ((0.0, -hy - 0.47, math.pi / 2), True),  # facing the court, its nose 5 mm over
        ((0.0, -hy - 0.48, math.pi / 2), False),
        ((-hx - 0.45, 0.0, 0.0), True),  # behind the baseline facing it, its nose 2.5 cm over
        ((-hx - 0.45, 0.0, math.pi), False),  # ... facing away: its tail is 6 cm long
        # Off the court's corner, facing it diagonally: the nose reaches 0.336 m each way, so
        # its rectangle's corners are past both lines' extensions, yet clear of the court.
        ((-hx - 0.35, -hy - 0.35, math.pi / 4), False),
        ((-hx - 0.32, -hy - 0.32, math.pi / 4), True),
    ]
    poses = np.array([pose for pose, _ in cases])
    got = on_court_lines(poses, FOOTPRINT)
    assert list(got) == [inside for _, inside in cases]


def test_incursions_count_entries_onto_the_court_while_play_is_live():
    # In and out of the court three times (1 s each way), a point live from 1.5 s to 4.5 s.
    n = 300
    t = np.arange(n) / HZ
    on = (t % 2.0) >= 1.0  # on the court for [1, 2), [3, 4), [5, 6)
    pose = np.column_stack([np.full(n, -5.0), np.where(on, -5.0, -6.5), np.zeros(n)])
    log = truth(np.zeros((n, 0, 3)), pose=pose, match=MatchLog(live_s=((1.5, 4.5),)))
    # Already on it when the point starts (1.5 s) counts, as does the entry at 3 s, not 5 s.
    assert value(log, MetricKind.INCURSIONS_DURING_PLAY) == 2.0
    assert value(log, MetricKind.INCURSIONS_DURING_PLAY, from_s=2.0) == 1.0
    no_play = truth(np.zeros((n, 0, 3)), pose=pose)
    assert value(no_play, MetricKind.INCURSIONS_DURING_PLAY) == 0.0


def test_the_repark_errors_are_the_true_pose_against_the_parking_pose_at_the_windows_end():
    n = 100
    pose = np.tile(PARK, (n, 1))
    pose[-1] = (PARK[0] + 0.3, PARK[1] + 0.4, PARK[2] - math.radians(350.0))  # 10 deg off
    log = truth(np.zeros((n, 0, 3)), pose=pose, match=MatchLog(park=PARK, deliver=DELIVER))
    assert value(log, MetricKind.REPARK_ERROR) == pytest.approx(0.5)
    assert value(log, MetricKind.REPARK_HEADING_ERROR) == pytest.approx(10.0)
    assert value(log, MetricKind.REPARK_ERROR, to_s=1.0) == pytest.approx(0.0)


def test_gave_up_is_the_missions_last_word_in_the_window_and_null_without_a_mission():
    n = 100
    said = np.where(np.arange(n) < 60, 0.0, 2.0)
    log = truth(np.zeros((n, 0, 3)), match=MatchLog(gave_up=said))
    assert value(log, MetricKind.GAVE_UP) == 2.0
    assert value(log, MetricKind.GAVE_UP, to_s=1.0) == 0.0
    silent = truth(np.zeros((n, 0, 3)), match=MatchLog(gave_up=np.full(n, np.nan)))
    assert math.isnan(value(silent, MetricKind.GAVE_UP))
    assert math.isnan(value(truth(np.zeros((n, 0, 3))), MetricKind.GAVE_UP))


def test_pickups_tried_are_the_missions_word_and_balls_picked_up_count_each_ball_once():
    n = 300
    tried = np.repeat([0.0, 1.0, 2.0], 100)
    held = np.zeros((n, 2), bool)
    held[50:120, 0] = True  # taken, ejected ...
    held[150:, 0] = True  # ... taken again: still one ball
    held[250:, 1] = True
    log = truth(np.zeros((n, 2, 3)), held=held, match=MatchLog(attempts=tried))
    assert value(log, MetricKind.PICKUP_ATTEMPTS) == 2.0
    assert value(log, MetricKind.PICKUP_ATTEMPTS, to_s=1.5) == 0.0
    assert value(log, MetricKind.BALLS_PICKED_UP) == 2.0
    assert value(log, MetricKind.BALLS_PICKED_UP, to_s=2.0) == 1.0
    silent = truth(np.zeros((n, 0, 3)), match=MatchLog(attempts=np.full(n, np.nan)))
    assert math.isnan(value(silent, MetricKind.PICKUP_ATTEMPTS))
