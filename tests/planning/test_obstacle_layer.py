"""The cost map's layer of tracked obstacles: drawn, redrawn, removed, and how long to wait."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest

from ballbot.control.clearance import footprint_free
from ballbot.geometry import ballbot_robot
from ballbot.planning.costmap import CostMap
from ballbot.planning.obstacle_layer import PREFIX, LayerParams, ObstacleLayer, footprint_distance_m

ROBOT = ballbot_robot()
PARAMS = LayerParams()
REAR_M, FRONT_M, HALF_M = -0.06, 0.475, 0.14  # the footprint the hand-computed values use


@dataclass
class Track:
    """A stand-in for the tracker's tracks: what the layer reads."""

    track_id: int
    centre_m: np.ndarray
    velocity_mps: np.ndarray
    width_m: float

    @property
    def speed_mps(self) -> float:
        return float(np.hypot(*self.velocity_mps))


def track(centre, velocity=(0.0, 0.0), width_m=0.5, track_id=1) -> Track:
    return Track(track_id, np.asarray(centre, float), np.asarray(velocity, float), width_m)


@pytest.fixture
def layer() -> ObstacleLayer:
    """A layer over an empty court's cost map."""
    return ObstacleLayer(CostMap())


def ring(centre, radius_m: float, points: int = 16) -> np.ndarray:
    a = np.linspace(0.0, 2.0 * math.pi, points, endpoint=False)
    return np.asarray(centre) + radius_m * np.column_stack([np.cos(a), np.sin(a)])


def test_a_standing_track_is_a_disc_of_half_its_width_plus_the_safety(layer):
    centre = np.array([5.0, 3.0])
    assert layer.sync([track(centre, width_m=0.5)])
    radius = 0.25 + PARAMS.safety_m
    assert layer.radius_m(track(centre, width_m=0.5)) == pytest.approx(radius)
    reach = radius + layer.costmap.margin_m
    cell = layer.costmap.resolution_m
    assert layer.costmap.occupied_at(ring(centre, reach - 1.5 * cell)).all()
    assert not layer.costmap.occupied_at(ring(centre, reach + 1.5 * cell)).any()
    assert PREFIX + "1" in layer.costmap.obstacles


def test_a_walking_track_covers_where_it_will_be_predict_s_ahead(layer):
    centre, velocity = np.array([-5.0, 2.0]), np.array([0.0, -1.0])
    walker = track(centre, velocity, width_m=0.4)
    layer.sync([walker])
    radius, margin, cell = 0.2 + PARAMS.safety_m, layer.costmap.margin_m, layer.costmap.resolution_m
    ahead = centre + velocity * PARAMS.predict_s
    heading = velocity / np.hypot(*velocity)
    across = np.array([-heading[1], heading[0]])
    occupied = layer.costmap.occupied_at
    assert occupied(ahead)
    assert occupied(ahead + heading * radius)  # the stadium's front tip, beyond a disc's reach
    assert np.hypot(*(ahead + heading * radius - centre)) > radius + margin + 2 * cell
    for along in np.linspace(-PARAMS.behind_s, PARAMS.predict_s, 7):
        side = centre + velocity * along
        assert occupied(side + across * (radius - cell)).all(), along
        assert occupied(side - across * (radius - cell)).all(), along
        assert not occupied(side + across * (radius + margin + 2 * cell)), along
    assert not occupied(ahead + heading * (radius + margin + 2 * cell))
    behind = centre - velocity * PARAMS.behind_s
    assert occupied(behind - heading * (radius - cell))
    assert not occupied(behind - heading * (radius + margin + 2 * cell))


def test_a_track_slower_than_moving_mps_is_drawn_standing(layer):
    centre = np.array([-5.0, 2.0])
    slow = track(centre, (0.0, 0.9 * PARAMS.moving_mps), width_m=0.4)
    layer.sync([slow])
    assert not layer.moving(slow)
    assert not layer.costmap.occupied_at(centre + (0.0, 0.2 + PARAMS.safety_m + 0.15))


def test_a_small_move_is_not_redrawn_and_a_large_one_is(layer):
    layer.sync([track((5.0, 3.0))])
    version = layer.costmap.version
    assert not layer.sync([track((5.02, 3.0))])
    assert layer.costmap.version == version
    assert not layer.sync([track((5.0, 3.0), width_m=0.52)])  # grown 1 cm in radius
    assert layer.costmap.version == version
    assert layer.sync([track((5.2, 3.0))])
    assert layer.costmap.version > version
    radius = 0.25 + PARAMS.safety_m
    assert layer.costmap.occupied_at(np.array([5.2 + radius, 3.0]))


def test_a_track_gone_from_the_list_is_removed_and_counted(layer):
    layer.sync([track((5.0, 3.0), track_id=7), track((-5.0, 3.0), track_id=8)])
    assert layer.costmap.occupied_at(np.array([[5.0, 3.0], [-5.0, 3.0]])).all()
    assert layer.sync([track((-5.0, 3.0), track_id=8)])
    assert layer.removed == 1
    assert not layer.costmap.occupied_at(np.array([5.0, 3.0]))
    assert layer.costmap.occupied_at(np.array([-5.0, 3.0]))
    assert set(layer.costmap.obstacles) == {PREFIX + "8"}
    assert set(layer.drawn) == {8}
    layer.sync([])
    assert layer.removed == 2 and layer.costmap.obstacles == {}


PATH_Y_M = -3.0
PATH = np.column_stack(  # the car drives along y = -3 from x = -10 to -6
    [np.arange(-10.0, -5.95, 0.1), np.full(41, PATH_Y_M), np.zeros(41)]
)


@pytest.mark.parametrize("speed_mps", [0.5, 1.0, 1.5])
def test_a_walker_crossing_the_path_is_waited_for_until_it_has_crossed(layer, speed_mps):
    """Crossing at x = -8 from 0.5 m to the right: clear when its disc is off the footprint.

    It walks 0.5 m to the path's centre line, then the footprint's half-width and its own
    drawn radius, at its speed; wait_s steps in 0.1 s.
    """
    walker = track((-8.0, PATH_Y_M - 0.5), (0.0, speed_mps), width_m=0.4)
    layer.sync([walker])
    analytic = (0.5 + HALF_M + layer.radius_m(walker)) / speed_mps
    wait = layer.wait_s(PATH, ROBOT)
    assert analytic <= wait <= analytic + 0.1 + 1e-9


def test_a_standing_track_on_the_path_is_never_waited_out(layer):
    layer.sync([track((-8.0, PATH_Y_M + 0.2))])
    assert layer.wait_s(PATH, ROBOT) == math.inf


def test_nothing_on_the_path_is_no_wait(layer):
    assert layer.wait_s(PATH, ROBOT) == 0.0
    layer.sync([track((-8.0, PATH_Y_M + 2.5)), track((-8.0, 1.0), (0.0, -0.5), track_id=2)])
    assert layer.blockers(PATH, ROBOT) == []
    assert layer.wait_s(PATH, ROBOT) == 0.0


def test_the_hand_computed_footprint_is_the_robots():
    assert ROBOT.footprint_m == pytest.approx((REAR_M, FRONT_M, HALF_M))


@pytest.mark.parametrize(
    ("pose", "point", "distance"),
    [
        ((0.0, 0.0, 0.0), (0.2, 0.05), 0.0),  # inside
        ((0.0, 0.0, 0.0), (0.2, 1.0), 1.0 - HALF_M),  # beside, left
        ((0.0, 0.0, 0.0), (0.0, -0.5), 0.5 - HALF_M),  # beside, right
        ((0.0, 0.0, 0.0), (1.0, 0.0), 1.0 - FRONT_M),  # ahead
        ((0.0, 0.0, 0.0), (-1.0, 0.0), 1.0 + REAR_M),  # behind
        ((0.0, 0.0, 0.0), (FRONT_M + 0.3, HALF_M + 0.4), 0.5),  # off the front-left corner
        ((0.0, 0.0, 0.0), (REAR_M - 0.6, -HALF_M - 0.8), 1.0),  # off the rear-right corner
        ((1.0, 2.0, math.pi / 2), (1.0, 3.0), 1.0 - FRONT_M),  # turned: ahead is +y
        ((1.0, 2.0, math.pi / 2), (2.0, 2.2), 1.0 - HALF_M),  # ... and its right is +x
        ((1.0, 2.0, math.pi / 2), (1.0 + HALF_M, 2.0 + FRONT_M), 0.0),  # its front-right corner
    ],
)
def test_footprint_distance_is_from_the_rectangle(pose, point, distance):
    got = footprint_distance_m(np.array([pose]), np.array([point]), ROBOT)
    assert got.shape == (1, 1)
    assert got[0, 0] == pytest.approx(distance, abs=1e-12)


def test_footprint_distance_is_every_pose_to_every_point():
    poses = np.array([[0.0, 0.0, 0.0], [5.0, 0.0, math.pi]])
    points = np.array([[1.0, 0.0], [4.0, 0.0], [5.0, 0.0]])
    got = footprint_distance_m(poses, points, ROBOT)
    expected = [
        [1.0 - FRONT_M, 4.0 - FRONT_M, 5.0 - FRONT_M],
        [4.0 - FRONT_M, 1.0 - FRONT_M, 0.0],  # turned round: (1, 0) is 4 m ahead
    ]
    np.testing.assert_allclose(got, expected, atol=1e-12)


def test_no_shape_is_drawn_over_the_car_and_a_walker_at_it_is_drawn_along_its_way(layer):
    """No shape over the car; a walker coming at it drawn along its way, up to the car.

    A player 0.6 m from the car is drawn up to just short of its footprint; a walker coming
    head-on is drawn 3 s along its way, up to just short of the car; one crossing well ahead is
    drawn 0.8 s along and is not coming at the car.
    """
    car = np.array([-9.0, -3.0, 0.0])

    near = track((-9.0 + FRONT_M + 0.6, -3.0))
    layer.sync([near], (car, ROBOT))
    assert footprint_free(layer.costmap, car[None], ROBOT)[0]
    assert layer.drawn[1].radius_m >= 0.5 * near.width_m
    head_on = track((-4.0, -3.0), velocity=(-1.2, 0.0), track_id=2)
    crossing = track((-6.0, -5.0), velocity=(0.0, 1.2), track_id=3)
    layer.sync([head_on, crossing], (car, ROBOT))
    assert layer.coming_at(head_on) and not layer.coming_at(crossing)
    assert footprint_free(layer.costmap, car[None], ROBOT)[0]
    head_sweep = np.hypot(*layer.drawn[2].sweep_m)
    assert 2.0 < head_sweep < 1.2 * (PARAMS.behind_s + PARAMS.toward_s)  # stops short of the car
    assert np.hypot(*layer.drawn[3].sweep_m) == pytest.approx(
        1.2 * (PARAMS.behind_s + PARAMS.predict_s), abs=1e-9
    )


@dataclass
class LowTrack(Track):
    """A track the tracker has seen whole and lower than a person (a bench)."""

    low: bool = True


def test_a_low_track_is_drawn_with_the_smaller_margin_of_a_thing(layer):
    centre = np.array([5.0, 3.0])
    bench = LowTrack(1, centre, np.zeros(2), 0.4)
    assert layer.radius_m(bench) == pytest.approx(0.2 + PARAMS.low_safety_m)
    assert layer.radius_m(track(centre, width_m=0.4)) == pytest.approx(0.2 + PARAMS.safety_m)
    assert PARAMS.low_safety_m < PARAMS.safety_m
    layer.sync([bench])
    reach = 0.2 + PARAMS.low_safety_m + layer.costmap.margin_m
    cell = layer.costmap.resolution_m
    assert layer.costmap.occupied_at(ring(centre, reach - 1.5 * cell)).all()
    assert not layer.costmap.occupied_at(ring(centre, reach + 1.5 * cell)).any()


def test_only_what_is_not_low_may_walk_off(layer):
    """A bench never clears the way; a player standing by it may."""
    assert not layer.may_clear()
    layer.sync([LowTrack(1, np.array([5.0, 3.0]), np.zeros(2), 0.4)])
    assert not layer.may_clear()
    layer.sync(
        [LowTrack(1, np.array([5.0, 3.0]), np.zeros(2), 0.4), track((-5.0, 3.0), track_id=2)]
    )
    assert layer.may_clear()
