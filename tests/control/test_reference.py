"""The reference path: exact at both ends, split at cusps, projected with progress kept."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ballbot.control.reference import reference_path
from ballbot.geometry import ballbot_robot
from tests.control.kinematic import joined, straight_path

WHEELBASE_M = ballbot_robot().wheelbase_m


def test_the_end_is_bent_onto_the_goal_with_its_heading_kept():
    path = straight_path((0.0, 0.0), 0.0, 3.0)
    goal = np.array([3.04, 0.08, 0.0])  # a lattice state's worth off
    ref = reference_path(path, WHEELBASE_M, goal_pose=goal, blend_m=1.0)
    assert ref.poses[-1, :2] == pytest.approx(goal[:2], abs=1e-9)
    assert ref.poses[-1, 2] == pytest.approx(0.0, abs=1e-3)  # smoothstep: flat at the end
    assert ref.poses[0] == pytest.approx([0.0, 0.0, 0.0])  # the start untouched
    assert np.max(np.abs(ref.curvature)) < 0.6  # a gentle bend, well inside full lock (1.4)


def test_the_start_is_bent_onto_where_the_car_is():
    path = straight_path((0.0, 0.0), 0.0, 3.0)
    ref = reference_path(path, WHEELBASE_M, start_pose=np.array([0.0, 0.06, 0.0]))
    assert ref.poses[0, :2] == pytest.approx([0.0, 0.06])
    assert ref.poses[-1, :2] == pytest.approx([3.0, 0.0])


def test_a_run_in_is_a_straight_forward_approach_even_after_a_reverse_move():
    back = straight_path((0.0, 0.0), 0.0, 1.0, reverse=True)
    ref = reference_path(back, WHEELBASE_M, run_in_m=0.35)
    segments = ref.segments
    assert [s.reverse for s in segments] == [True, False]
    last = segments[-1]
    assert ref.s_m[last.end] - ref.s_m[last.start] == pytest.approx(0.35)
    assert ref.poses[-1, :2] == pytest.approx([-0.65, 0.0])


def test_segments_split_at_cusps_and_share_the_cusp_pose():
    path = joined(
        straight_path((0.0, 0.0), 0.0, 1.0),
        straight_path((1.0, 0.0), 0.0, 0.6, reverse=True),
        straight_path((0.4, 0.0), 0.0, 2.0),
    )
    ref = reference_path(path, WHEELBASE_M)
    segments = ref.segments
    assert [s.reverse for s in segments] == [False, True, False]
    assert segments[0].end == segments[1].start and segments[1].end == segments[2].start
    assert ref.poses[segments[0].end, 0] == pytest.approx(1.0)


def test_projection_keeps_to_the_stretch_it_is_on_when_the_path_loops_back():
    """Out along y = 0 and back along y = 0.3: a point between is where the car has got to.

    Not on the nearer pass, the way back.
    """
    out = straight_path((0.0, 0.0), 0.0, 4.0)
    turn_poses = [
        (4.0 + 0.15 * math.sin(a), 0.15 - 0.15 * math.cos(a), a)
        for a in np.linspace(0.0, math.pi, 25)
    ]
    from ballbot.planning.results import Path

    turn = np.array(turn_poses)
    steps = np.hypot(*np.diff(turn[:, :2], axis=0).T)
    arc = Path(
        poses=turn,
        reverse=np.zeros(len(turn) - 1, bool),
        curvature=np.full(len(turn) - 1, 1 / 0.15),
        arc_length_m=np.concatenate([[0.0], np.cumsum(steps)]),
        cost=0.0,
        primitives=(),
    )
    back = straight_path((4.0, 0.3), math.pi, 4.0)
    ref = reference_path(joined(out, arc, back), WHEELBASE_M)
    segment = ref.segments[0]
    point = np.array([2.0, 0.16])  # nearer the way back (0.14 m) than the way out (0.16 m)
    early = ref.project(point, segment, around=95, rear=True)  # the car is 1.9 m along
    assert early.s_m == pytest.approx(2.0, abs=0.05)
    assert early.lateral_m == pytest.approx(0.16, abs=1e-6)


def test_the_end_is_turned_onto_a_heading_the_lattice_does_not_have():
    """A goal at 100 deg, the plan's end at 90 (a lattice heading): the bend turns it."""
    path = straight_path((0.0, 0.0), math.pi / 2, 4.0)
    goal = np.array([0.05, 4.0, math.radians(100.0)])
    ref = reference_path(path, WHEELBASE_M, goal_pose=goal)
    assert ref.poses[-1] == pytest.approx(goal, abs=1e-9)
    travel = math.atan2(*(ref.poses[-1, :2] - ref.poses[-2, :2])[::-1])
    assert math.degrees(travel) == pytest.approx(100.0, abs=0.6)  # the path goes that way too
    assert np.max(np.abs(ref.curvature)) < 0.8  # the bend's span keeps it gentle
