"""The straight way out of an obstacle's margin, for a car the planner cannot start from."""

from __future__ import annotations

import numpy as np
import pytest

from ballbot.control.clearance import footprint_free
from ballbot.geometry import ballbot_robot
from ballbot.mission.escape import escape, static_margin_only
from ballbot.planning.costmap import Circle, CostMap
from ballbot.planning.planner import Planner
from ballbot.planning.tables import MemoryTables

ROBOT = ballbot_robot()
REAR_M, FRONT_M, _ = ROBOT.footprint_m
POSE = np.array([-6.0, -2.0, 0.0])
TABLES = MemoryTables()


def graph_with(*obstacles: Circle, seen: tuple[Circle, ...] = ()):
    """A planner's graph with ``obstacles`` in the static map, ``seen`` drawn on it."""
    costmap = CostMap(fixed=obstacles)
    for k, shape in enumerate(seen):
        costmap.add(f"seen/{k}", shape)
    return Planner(costmap, tables=TABLES).graph


def ahead(gap_m: float, radius_m: float = 0.3) -> Circle:
    """A disc ``gap_m`` beyond the car's nose, on its axis."""
    return Circle((POSE[0] + FRONT_M + radius_m + gap_m, POSE[1]), radius_m)


def behind(gap_m: float, radius_m: float = 0.3) -> Circle:
    """A disc ``gap_m`` behind the car's tail, on its axis."""
    return Circle((POSE[0] + REAR_M - radius_m - gap_m, POSE[1]), radius_m)


@pytest.mark.parametrize("gap_m", [0.0, 0.03])
def test_a_nose_in_the_margin_backs_out_to_a_start_the_planner_takes(gap_m):
    graph = graph_with(ahead(gap_m))
    assert not graph.state_free(graph.state_of(POSE))
    way = escape(graph, POSE, ROBOT)
    assert way is not None and way.ref.reverse[:-1].all()
    assert 0.0 < way.free_from_m < way.ref.length_m <= 0.5
    end = way.ref.poses[-1]
    assert end[0] < POSE[0] and end[1] == pytest.approx(POSE[1]) and end[2] == POSE[2]
    assert graph.state_free(graph.state_of(end)) and footprint_free(graph.costmap, end[None], ROBOT)
    # the stretch being left is clear to the follower, the rest as the map says
    poses = way.ref.poses
    free = footprint_free(graph.costmap, poses, ROBOT)
    assert way.clear(free, poses).all() and not free[0]
    off = poses[-1:] - np.array([[0.5, 0.0, 0.0]])  # not on the way out: the map's answer
    assert way.clear(np.array([False]), off).tolist() == [False]


def test_a_tail_in_the_margin_drives_out_forwards():
    way = escape(graph_with(behind(0.0)), POSE, ROBOT)
    assert way is not None and not way.ref.reverse[:-1].any()
    assert way.ref.poses[-1, 0] > POSE[0]


def test_the_shorter_way_out_wins():
    """A post beside the tail: forwards the tail soon passes it, backwards the whole car must."""
    half = ROBOT.footprint_m[2]
    graph = graph_with(Circle((POSE[0] + REAR_M + 0.05, POSE[1] + half + 0.1), 0.1))
    way = escape(graph, POSE, ROBOT)
    assert way is not None and not way.ref.reverse[:-1].any()
    assert way.ref.length_m < 0.4


def test_inside_something_there_is_no_way_out():
    assert escape(graph_with(Circle((POSE[0], POSE[1]), 1.5)), POSE, ROBOT) is None


def test_with_both_ways_blocked_within_reach_there_is_no_way_out():
    assert escape(graph_with(ahead(0.0), behind(0.0)), POSE, ROBOT, reach_m=0.1) is None


def test_out_of_the_margin_of_something_seen_it_does_not_drive():
    """A player or a half-seen bench: what lies round it is not known; the start fails as before."""
    graph = graph_with(seen=(ahead(0.0),))
    assert not graph.state_free(graph.state_of(POSE))
    assert escape(graph, POSE, ROBOT) is None
    both = graph_with(ahead(0.0), seen=(behind(0.0),))  # the net ahead, and someone behind
    assert escape(both, POSE, ROBOT) is None


def test_a_car_clear_of_everything_has_no_margin_to_leave():
    assert not static_margin_only(graph_with(), POSE, ROBOT)
