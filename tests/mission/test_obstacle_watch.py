"""The pause-or-detour policy over the live layer, and the watch's handling of bad frames."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from ballbot.control.reference import reference_path
from ballbot.geometry import ballbot_robot
from ballbot.hal.calibration import ideal_rig_calibration
from ballbot.hal.messages import StereoFrame
from ballbot.mission.obstacle_watch import (
    Action,
    Avoidance,
    ObstacleWatch,
    seen_low,
    view_top_m,
)
from ballbot.planning.costmap import CostMap
from ballbot.planning.results import FailureKind, PlanFailure, PlanResult, SearchStats
from tests.control.kinematic import straight_path

ROBOT = ballbot_robot()


@dataclass
class Track:
    """What the layer reads of a track."""

    track_id: int
    centre_m: np.ndarray
    velocity_mps: np.ndarray
    width_m: float = 0.4

    @property
    def speed_mps(self) -> float:
        return float(np.hypot(*self.velocity_mps))


def setting():
    costmap = CostMap()
    watch = ObstacleWatch(costmap, ROBOT)
    ref = reference_path(straight_path((-9.0, -3.0), 0.0, 7.0), ROBOT.wheelbase_m)
    return watch, Avoidance(watch), ref


def searched(length_m: float | None):
    """A search's result: a path this long (None: no path)."""
    stats = SearchStats(expansions=1, generated=1, edge_checks=0, swath_checks=0, time_s=0.0)
    if length_m is None:
        return lambda: PlanResult(None, PlanFailure(FailureKind.NO_PATH, "no path"), stats)
    path = straight_path((-9.0, -3.0), 0.0, length_m)
    return lambda: PlanResult(path, None, stats)


def test_a_walker_about_to_clear_the_path_is_waited_for_rather_than_driven_round():
    watch, avoid, ref = setting()
    # crossing 1 m ahead of the car at 1.2 m/s, its disc just over the path
    watch.layer.sync([Track(1, np.array([-7.4, -3.3]), np.array([0.0, 1.2]))])
    choice, _ = avoid.when_blocked(ref, 0.5, searched(9.5), waited_s=0.0, cruise_mps=1.0)
    assert choice is Action.GO and avoid.waits == 1


def test_a_standing_player_is_driven_round():
    watch, avoid, ref = setting()
    watch.layer.sync([Track(1, np.array([-7.4, -3.0]), np.zeros(2))])
    choice, result = avoid.when_blocked(ref, 0.5, searched(8.0), waited_s=0.0, cruise_mps=1.0)
    assert choice is Action.DETOUR and result.path is not None


def test_a_detour_cheaper_than_the_wait_wins_and_no_wait_outlasts_its_limit():
    watch, avoid, ref = setting()
    # a slow walker (0.6 m/s) with most of its way across still to go
    watch.layer.sync([Track(1, np.array([-7.4, -3.6]), np.array([0.0, 0.6]))])
    wait = watch.layer.wait_s(avoid.ahead(ref, 0.5, 2.0), ROBOT)
    assert 0.0 < wait < 6.0
    short = 6.5 - 0.5 + 0.5 * wait  # the detour costs half the wait at 1 m/s
    choice, _ = avoid.when_blocked(ref, 0.5, searched(short), waited_s=0.0, cruise_mps=1.0)
    assert choice is Action.DETOUR
    choice, _ = avoid.when_blocked(ref, 0.5, searched(60.0), waited_s=3.9, cruise_mps=1.0)
    assert choice is Action.DETOUR  # waited long enough already


def test_with_no_way_round_it_waits():
    watch, avoid, ref = setting()
    watch.layer.sync([Track(1, np.array([-7.4, -3.0]), np.zeros(2))])
    choice, _ = avoid.when_blocked(ref, 0.5, searched(None), waited_s=0.0, cruise_mps=1.0)
    assert choice is Action.GO


def test_a_standing_obstacle_far_ahead_is_planned_round_and_its_leaving_frees_a_shorter_way():
    watch, avoid, ref = setting()
    assert avoid.on_change(ref, 0.0, 0.0) is Action.GO  # nothing in the map
    watch.layer.sync([Track(1, np.array([-4.0, -3.0]), np.zeros(2))])  # 5 m ahead
    assert avoid.on_change(ref, 0.0, 0.1) is Action.DETOUR
    avoid.planned()  # the detour is driven
    assert avoid.on_change(ref, 0.0, 0.2) is Action.DETOUR  # (the old ref still crosses it)
    watch.layer.sync([])
    assert avoid.on_change(ref, 0.0, 0.3) is Action.SHORTER
    assert avoid.on_change(ref, 0.0, 0.4) is Action.GO  # looked already


def test_a_walker_on_the_path_far_ahead_is_left_to_walk_on():
    watch, avoid, ref = setting()
    watch.layer.sync([Track(1, np.array([-4.0, -3.0]), np.array([0.0, 1.2]))])
    assert avoid.on_change(ref, 0.0, 0.0) is Action.GO


@pytest.mark.parametrize("size", [(120, 160), (240, 321)])
def test_a_frame_of_the_wrong_size_is_dropped_and_counted(size):
    watch, _, _ = setting()
    image = np.zeros((*size, 3), np.uint8)
    frame = StereoFrame(t_s=1.0, left=image, right=image, pan_rad=0.0, tilt_rad=0.2)
    rig = ideal_rig_calibration(ROBOT)
    assert watch.on_frame(frame, rig, np.array([-9.0, -3.0, 0.0])) is False
    assert watch.bad_frames == 1 and watch.frames == 0


def test_a_calibration_handed_out_anew_each_frame_does_not_rebuild_the_detector():
    watch, _, _ = setting()
    image = np.full((240, 320, 3), 120, np.uint8)
    frame = StereoFrame(t_s=1.0, left=image, right=image, pan_rad=0.0, tilt_rad=0.2)
    pose = np.array([-9.0, -3.0, 0.0])
    watch.on_frame(frame, ideal_rig_calibration(ROBOT), pose)
    first = watch._detector
    watch.on_frame(frame, ideal_rig_calibration(ROBOT), pose)  # equal, not the same object
    assert watch._detector is first and watch.frames == 2


def test_the_views_top_at_a_range_is_where_the_top_rows_ray_meets_it():
    rig = ideal_rig_calibration(ballbot_robot())
    level = np.eye(4)  # a level camera 0.3 m up facing +x: x right = -y, y down = -z
    level[:3, :3] = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
    level[2, 3] = 0.3
    slope = rig.left.cy_px / rig.left.fy_px
    assert view_top_m(level, rig, 4.0) == pytest.approx(0.3 + 4.0 * slope)


@pytest.mark.parametrize(
    ("top_m", "view_m", "low"),
    [(0.9, 1.4, True), (0.9, 1.0, None), (1.25, 1.25, False), (1.7, 3.0, False)],
)
def test_a_blob_is_low_only_where_the_view_reaches_well_above_its_top(top_m, view_m, low):
    assert seen_low(top_m, view_m) is low
