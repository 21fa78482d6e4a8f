import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from ballbot.geometry import ballbot_robot
from ballbot.hal.calibration import ideal_rig_calibration
from ballbot.hal.rig_frames import Side, T_court_from_camera
from ballbot.perception.camera import distort, project_points

RIG = ideal_rig_calibration(ballbot_robot())
K = RIG.left


def test_a_point_on_the_optical_axis_projects_to_the_principal_point():
    pose = np.array([1.0, 2.0, 0.5])
    t = T_court_from_camera(pose, RIG, 0.0, 0.0, Side.LEFT)
    ahead = t[:3, 3] + 5.0 * t[:3, 2]
    pixels, in_front = project_points(ahead[None], t, K)
    assert in_front[0]
    assert pixels[0] == pytest.approx((K.cx_px, K.cy_px))


def test_points_behind_the_camera_are_masked():
    t = T_court_from_camera(np.zeros(3), RIG, 0.0, 0.0, Side.LEFT)
    pixels, in_front = project_points(np.array([[-3.0, 0.0, 0.3]]), t, K)
    assert not in_front[0] and np.isnan(pixels[0]).all()


def test_camera_sits_at_the_mount_height_with_the_baseline_between_the_pair():
    pose = np.array([0.0, 0.0, 0.0])
    left = T_court_from_camera(pose, RIG, 0.0, 0.3, Side.LEFT)[:3, 3]
    right = T_court_from_camera(pose, RIG, 0.0, 0.3, Side.RIGHT)[:3, 3]
    assert left[2] == pytest.approx(0.30) and right[2] == pytest.approx(0.30)  # on the tilt axis
    assert np.linalg.norm(left - right) == pytest.approx(0.162)
    assert left[1] > right[1]


@given(st.floats(0.5, 20.0), st.floats(-1.0, 1.0))
def test_stereo_disparity_is_focal_times_baseline_over_depth(depth_m, lateral_m):
    pose = np.zeros(3)
    point = np.array([[0.10 + depth_m, lateral_m, 0.30]])
    u_left = project_points(point, T_court_from_camera(pose, RIG, 0.0, 0.0, Side.LEFT), K)[0]
    u_right = project_points(point, T_court_from_camera(pose, RIG, 0.0, 0.0, Side.RIGHT), K)[0]
    disparity = u_left[0, 0] - u_right[0, 0]
    assert disparity == pytest.approx(K.fx_px * 0.162 / depth_m, rel=1e-9)


def test_positive_pan_looks_left_and_positive_tilt_looks_down():
    pose = np.zeros(3)
    panned = T_court_from_camera(pose, RIG, math.radians(30), 0.0, Side.LEFT)[:3, 2]
    tilted = T_court_from_camera(pose, RIG, 0.0, math.radians(30), Side.LEFT)[:3, 2]
    assert panned[1] > 0 and tilted[2] < 0
    assert math.degrees(math.atan2(panned[1], panned[0])) == pytest.approx(30)


def test_zero_distortion_is_the_identity_and_barrel_pulls_points_in():
    points = np.array([[0.3, -0.2], [0.0, 0.0]])
    assert distort(points, np.zeros(5)) == pytest.approx(points)
    barrel = distort(points, np.array([-0.2, 0.0, 0.0, 0.0, 0.0]))
    assert np.linalg.norm(barrel[0]) < np.linalg.norm(points[0])
