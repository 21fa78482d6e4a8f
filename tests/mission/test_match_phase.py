"""The match model: live play from fast balls and running players; dead balls; forgetting."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ballbot.geometry import ballbot_robot, itf_doubles_court
from ballbot.mission import tour
from ballbot.mission.match_phase import MatchModel, MatchPhase, PhaseParams, PlayerMotion, Players
from ballbot.mission.mount import SCAN_PANS_DEG
from ballbot.mission.viewpoints import (
    delivered,
    fetchable,
    footprint_on_court,
    in_play,
    nearest_exit,
)
from tests.mission.ball_boy_world import DELIVER, FakeTrack

COURT, ROBOT = itf_doubles_court(), ballbot_robot()
PARAMS = PhaseParams()


def model() -> MatchModel:
    return MatchModel(PARAMS, 0.0, lambda xy: fetchable(COURT, DELIVER, xy))


def still(x: float, y: float) -> FakeTrack:
    return FakeTrack(position_m=np.array([x, y]), speed_mps=0.0)


def players(*centres, speed=(0.0, 0.0)) -> Players:
    c = np.array(centres, dtype=float).reshape(-1, 2)
    return Players(centres_m=c, velocities_mps=np.tile(speed, (len(c), 1)))


def feed(m: MatchModel, t0: float, t1: float, tracks, stationary, who=None, shown=None):
    new, who = [], who or Players.none()
    for t in np.arange(t0, t1, 1 / 15):
        new += m.update(float(t), tracks, stationary, who, shown)
    return new


def test_the_phase_is_unknown_until_quiet_then_dead():
    m = model()
    assert m.phase(0.5) is MatchPhase.UNKNOWN and m.live(0.5)
    assert m.phase(PARAMS.quiet_s + 0.01) is MatchPhase.DEAD


def test_a_fast_ball_or_a_running_player_makes_play_live_for_quiet_s():
    for tracks, who in [
        ([FakeTrack(position_m=np.array([3.0, 1.0]), speed_mps=5.0)], Players.none()),
        ([], players((3.0, 1.0), speed=(0.0, 3.0))),
    ]:
        m = model()
        feed(m, 5.0, 6.0, tracks, [], who)
        assert m.phase(6.0) is MatchPhase.LIVE
        assert m.phase(6.0 + PARAMS.quiet_s) is MatchPhase.DEAD


def test_a_delivered_ball_whose_sightings_jump_is_not_play():
    # Seen from the parking spot 12 m off, a delivered ball's ranging makes its track "move"
    # 2.5 m/s (ball_boy_player: the car, re-parking, took it for a point and stopped short).
    ejected = np.array([DELIVER[0] + 0.5 * math.cos(DELIVER[2]), DELIVER[1]])
    jumpy = [FakeTrack(position_m=ejected, speed_mps=2.5)]
    m = MatchModel(
        PARAMS, 0.0, lambda xy: fetchable(COURT, DELIVER, xy), lambda xy: delivered(DELIVER, xy)
    )
    feed(m, 5.0, 6.0, jumpy, [])
    assert m.phase(6.0) is MatchPhase.DEAD
    elsewhere = [FakeTrack(position_m=ejected + [0.0, 3.0], speed_mps=2.5)]
    feed(m, 6.0, 7.0, elsewhere, [])
    assert m.phase(7.0) is MatchPhase.LIVE  # 3 m from the delivered balls: play


def test_a_walking_player_is_not_live_play():
    m = model()
    feed(m, 3.0, 6.0, [], [], players((3.0, 1.0), speed=(1.2, 0.0)))
    assert m.phase(6.0) is MatchPhase.DEAD


def test_a_ball_at_rest_during_play_is_remembered_and_fetchable_once_play_is_over():
    m = model()
    ball = [still(-3.0, 2.0)]
    new = feed(m, 0.0, 1.9, ball, ball)
    assert len(new) == 1 and np.allclose(new[0].position_m, (-3.0, 2.0))
    assert m.live(1.9)  # known, but play is not known to be over: no fetch yet
    assert feed(m, 1.9, 4.0, ball, ball) == []  # the same ball, not a second
    assert not m.live(4.0)


def test_no_ball_is_dead_with_a_player_standing_over_it():
    m = model()
    ball = [still(-3.0, 2.0)]
    assert feed(m, 2.5, 4.0, ball, ball, players((-3.3, 2.2))) == []  # they may take it
    assert len(feed(m, 4.0, 5.0, ball, ball, players((-6.0, 2.2)))) == 1


def test_balls_in_the_net_past_the_fence_or_delivered_are_not_fetched():
    ejected = (DELIVER[0] + 0.9 * math.cos(DELIVER[2]), DELIVER[1] + 0.9 * math.sin(DELIVER[2]))
    places = np.array([[0.0, 1.0], [-18.2, 0.0], ejected, [-0.5, 1.0]])
    assert fetchable(COURT, DELIVER, places).tolist() == [False, False, False, True]


def test_a_known_ball_whose_place_is_shown_empty_is_forgotten():
    m = model()
    ball = [still(-3.0, 2.0)]
    feed(m, 2.5, 3.0, ball, ball)
    assert len(m.known) == 1
    feed(m, 3.0, 3.0 + PARAMS.forget_s - 0.2, [], [], shown=lambda p: np.ones(len(p), bool))
    assert len(m.known) == 1  # not yet
    feed(m, 4.3, 5.0, [], [], shown=lambda p: np.ones(len(p), bool))
    assert m.known == []


def test_a_ball_given_up_on_is_not_taken_up_again():
    m = model()
    ball = [still(-3.0, 2.0)]
    feed(m, 2.5, 3.0, ball, ball)
    m.give_up(m.known[0])
    assert feed(m, 3.0, 5.0, ball, ball) == []


def test_footprint_on_court_counts_a_nose_over_the_sideline():
    half = COURT.doubles_width_m / 2
    _, front, _ = ROBOT.footprint_m
    outside = np.array([0.0 - 3.0, -half - front - 0.02, math.pi / 2])
    assert not footprint_on_court(COURT, ROBOT, outside)
    assert footprint_on_court(COURT, ROBOT, outside + [0.0, 0.05, 0.0])


def test_the_nearest_exit_is_off_the_court_across_the_nearest_side():
    for pose in ([-3.0, -4.0, 1.0], [10.5, 1.0, 0.0], [-0.3, 4.5, 2.0]):
        exit_pose = nearest_exit(COURT, ROBOT, np.array(pose))
        assert not footprint_on_court(COURT, ROBOT, np.array(exit_pose))
        assert math.hypot(exit_pose[0] - pose[0], exit_pose[1] - pose[1]) < 3.0


def _seen(pose, pans_deg, xy: np.ndarray, range_m: float = tour.VIEW_RANGE_M) -> np.ndarray:
    """(N,) which court points a left camera at ``pose`` sees at any of ``pans_deg``.

    Within ``range_m`` (the detector's reach), inside the image's width, and not through the
    net between its posts (the detector sees nothing behind its mesh).
    """
    w, h = ROBOT.image_width_px, ROBOT.image_height_px
    half_fov = math.atan(math.tan(ROBOT.diagonal_fov_rad / 2) * w / math.hypot(w, h))
    d = xy - np.asarray(pose[:2])
    bearing = np.arctan2(d[:, 1], d[:, 0]) - pose[2]
    off = [
        np.abs(np.remainder(bearing - math.radians(p) + math.pi, math.tau) - math.pi)
        for p in pans_deg
    ]
    across = pose[0] * xy[:, 0] < 0.0
    t = np.where(across, pose[0] / np.where(across, pose[0] - xy[:, 0], 1.0), 0.0)
    behind_net = across & (np.abs(pose[1] + t * (xy[:, 1] - pose[1])) < COURT.post_y_m)
    return (np.min(off, axis=0) <= half_fov) & (np.hypot(*d.T) < range_m) & ~behind_net


@pytest.mark.parametrize("park", [(-1.2, -6.6, math.pi / 2), (1.2, 6.6, -math.pi / 2)])
def test_the_parking_spots_sweep_and_the_tour_see_nearly_all_of_the_fenced_area(park):
    views = tour.plan(COURT, ROBOT, park, SCAN_PANS_DEG)
    across = views[0].pose
    assert across[0] * park[0] < 0 and across[1] * park[1] > 0  # across the net, its side
    assert not any(footprint_on_court(COURT, ROBOT, np.array(v.pose)) for v in views)
    ax, ay = COURT.area_half_extent_m
    assert all(abs(v.pose[0]) < ax - 1.0 and abs(v.pose[1]) < ay - 1.0 for v in views)
    xs, ys = np.arange(-ax + 1.5, ax - 1.5, 0.25), np.arange(-ay + 1.5, ay - 1.5, 0.25)
    area = np.stack(np.meshgrid(xs, ys), -1).reshape(-1, 2)  # where the sweep's balls die
    parked = _seen(park, SCAN_PANS_DEG, area)
    seen = parked | np.any([_seen(v.pose, v.pans_deg, area) for v in views], axis=0)
    assert parked.mean() < 0.35  # the parked car alone sees a third: the tour is needed
    assert seen.mean() >= 0.93  # the old tour, facing the court from near the lines: 0.75
    run_off = (np.abs(area[:, 0]) > COURT.half_length_m) | (
        np.abs(area[:, 1]) > COURT.doubles_width_m / 2
    )
    assert seen[run_off].mean() >= 0.88  # behind the baselines and beside the sidelines too


def test_a_tour_leg_goes_round_the_court_and_the_net_not_through_them():
    straight = math.hypot(12.8, 14.6)
    assert tour.travel_m(COURT, (-6.4, -7.3), (6.4, 7.3)) > straight + 10.0  # round a baseline
    assert tour.travel_m(COURT, (-6.4, -7.3), (6.4, -7.3)) == pytest.approx(12.8)  # past a post
    beside = tour.travel_m(COURT, (-3.5, -6.3), (3.5, -6.3))
    assert 7.0 < beside < 7.5  # out round the post's end


def test_the_tour_finds_a_ball_sooner_than_going_round_the_court():
    """Its order against the plain round (the nearest viewpoint next) on the same time model."""
    park = (-1.2, -6.6, math.pi / 2)
    grid = tour.area(COURT)
    parked = tour.seen(COURT, ROBOT, park, SCAN_PANS_DEG, grid)
    views = tour.plan(COURT, ROBOT, park, SCAN_PANS_DEG)

    def mean_first_sight_s(order) -> float:
        t, here, unseen, total = 0.0, park, ~parked, 0.0
        for v in order:
            t += tour.travel_m(COURT, here, v.pose) / tour.TOUR_MPS + tour.LEG_S
            new = tour.seen(COURT, ROBOT, v.pose, v.pans_deg, grid) & unseen
            total += (t + tour.LOOK_S * len(v.pans_deg) / 2) * new.sum()
            unseen &= ~new
            t += tour.LOOK_S * len(v.pans_deg)
            here = v.pose
        return total / (~parked).sum()

    def nearest_next(todo, here):
        todo = list(todo)
        while todo:
            v = min(todo, key=lambda v: math.hypot(v.pose[0] - here[0], v.pose[1] - here[1]))
            todo.remove(v)
            yield v
            here = v.pose

    round_court = list(nearest_next(views, park))
    assert mean_first_sight_s(views) <= mean_first_sight_s(round_court)
    assert views[0].pose[0] * park[0] < 0.0  # across the net first, where the parked car cannot see


class Obstacle:
    """What the player motion reads of an obstacle track."""

    def __init__(self, track_id: int, centre, width_m: float = 0.5, low: bool = False) -> None:
        self.track_id, self.centre_m, self.width_m = track_id, np.array(centre), width_m
        self.low = low


def test_a_player_runs_when_it_covers_ground_not_when_its_centre_flickers():
    motion, rng = PlayerMotion(), np.random.default_rng(1)
    for k in range(40):
        t = k / 15
        tracks = [
            Obstacle(1, (3.0 + 3.0 * t, 1.0)),  # running at 3 m/s
            Obstacle(2, (-4.0, 2.0) + rng.normal(0.0, 0.15, 2)),  # standing, jittery
            Obstacle(3, (-2.0 + 3.0 * t, -3.0), width_m=1.8),  # a bench-wide blob
            Obstacle(4, (-2.0 + 3.0 * t, 3.0), low=True),  # seen whole, lower than a person
        ]
        who = motion.update(t, tracks, car_m=np.array([1.0, -6.5]), moving=False)
    speeds = np.hypot(*who.velocities_mps.T)
    assert len(speeds) == 2  # the bench-wide one and the low one are no players
    assert speeds[0] == pytest.approx(3.0, abs=0.05) and speeds[1] < 0.5
    moving = motion.update(t + 0.1, tracks[:1], car_m=np.array([1.0, -6.5]), moving=True)
    assert np.all(moving.velocities_mps == 0.0)  # while the car moves, nobody is seen to run


def test_play_is_on_the_court_and_just_round_it_not_at_the_bench_by_the_post():
    assert in_play(COURT, np.array([-12.0, 5.0]))  # a baseliner in the corner
    assert in_play(COURT, np.array([-15.5, 0.0]))  # well behind the baseline
    assert not in_play(COURT, np.array([2.5, -7.6]))  # the bench beside the net post
    assert not in_play(COURT, np.array([0.0, 9.0]))  # at the fence
