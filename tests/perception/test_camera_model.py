"""The camera model's geometry: back-projection, horizon, segment clipping, calibration files."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from ballbot.config import ConfigError
from ballbot.geometry import ballbot_robot
from ballbot.hal.calibration import ideal_rig_calibration
from ballbot.hal.calibration_file import load_rig_calibration, save_rig_calibration
from ballbot.hal.rig_frames import Side, T_court_from_camera
from ballbot.perception.camera import (
    backproject_to_plane,
    horizon_row,
    horizon_row_for_pose,
    project_points,
    project_segments,
)
from ballbot.perception.self_mask import self_mask

RIG = ideal_rig_calibration(ballbot_robot())
K = RIG.left


@given(st.floats(0.5, 15.0), st.floats(-0.5, 0.5), st.floats(0.05, 0.4))
def test_back_projection_inverts_projection_on_the_ground(distance, bearing, tilt):
    t = T_court_from_camera(np.array([1.0, -2.0, 0.3]), RIG, 0.0, tilt, Side.LEFT)
    origin = t[:3, 3]
    point = origin + distance * np.array([math.cos(0.3 + bearing), math.sin(0.3 + bearing), 0])
    point[2] = 0.0
    pixel, in_front = project_points(point[None], t, K)
    if not in_front[0] or not (0 <= pixel[0, 0] < 320 and 0 <= pixel[0, 1] < 240):
        return
    back, hit = backproject_to_plane(pixel, t, K)
    assert hit[0]
    assert back[0] == pytest.approx(point, abs=1e-6)


def test_rays_above_the_horizon_miss_the_ground():
    tilt = math.radians(12)
    t = T_court_from_camera(np.zeros(3), RIG, 0.0, tilt, Side.LEFT)
    row = horizon_row(K, tilt)
    assert row == pytest.approx(horizon_row_for_pose(t, K))
    _, hit = backproject_to_plane(
        np.array([[160.0, row - 2], [160.0, row + 2]]), t, K, max_range_m=1e6
    )
    assert hit.tolist() == [False, True]


def test_segments_are_clipped_to_the_near_plane_and_the_image():
    t = T_court_from_camera(np.zeros(3), RIG, 0.0, math.radians(12), Side.LEFT)
    # A line on the ground from behind the robot to far ahead, and one wholly behind.
    segments = np.array(
        [[[-5.0, 0.0, 0.0], [20.0, 0.0, 0.0]], [[-5.0, 1.0, 0.0], [-1.0, 1.0, 0.0]]]
    )
    pixels, visible = project_segments(segments, t, K)
    assert visible.tolist() == [True, False]
    (u0, v0), (u1, v1) = pixels[0]
    for u, v in ((u0, v0), (u1, v1)):
        assert -1e-6 <= u <= 319 + 1e-6 and -1e-6 <= v <= 239 + 1e-6
    assert max(v0, v1) == pytest.approx(239.0)  # runs off the bottom edge
    # The far end, 20 m out, sits atan(0.3 / 20) below the horizon: about 4 px.
    assert min(v0, v1) == pytest.approx(horizon_row(K, math.radians(12)) + 3.9, abs=1.0)


def test_calibration_files_round_trip(tmp_path):
    path = tmp_path / "calib.yaml"
    save_rig_calibration(path, RIG)
    loaded = load_rig_calibration(path)
    assert loaded.left.camera_matrix == pytest.approx(RIG.left.camera_matrix)
    assert loaded.stereo_T_m == pytest.approx(RIG.stereo_T_m)
    assert loaded.T_tilt_from_left == pytest.approx(RIG.T_tilt_from_left)


def test_a_bad_calibration_file_names_the_key(tmp_path):
    path = tmp_path / "calib.yaml"
    save_rig_calibration(path, RIG)
    text = path.read_text().replace("camera_matrix_right", "camera_matrix_rite")
    path.write_text(text)
    with pytest.raises(ConfigError, match="camera_matrix_right"):
        load_rig_calibration(path)
    with pytest.raises(ConfigError, match="no such calibration file"):
        load_rig_calibration(tmp_path / "none.yaml")


GOOD_WIDTH = "image_width: 320"
# The left camera's focal length, as the matrix's first number: OpenCV 4.6 (bookworm's) writes
# it 2.6064507456824111e+02, OpenCV 5 260.64507456824111.
FOCAL = re.compile(r"data: \[ (260\.6\d*|2\.606\d*e\+02),")


@pytest.mark.parametrize(
    ("mangle", "expected"),
    [
        (lambda t: "hello: [1, 2\n", "not an OpenCV FileStorage"),
        (lambda t: "", "not an OpenCV FileStorage"),
        (lambda t: "\x00\x01\xff" * 50, "not an OpenCV FileStorage"),
        (lambda t: t.replace(GOOD_WIDTH, "image_width: 320.7"), "must be a whole number"),
        (lambda t: t.replace(GOOD_WIDTH, "image_width: .Nan"), "must be a whole number"),
        (lambda t: t.replace(GOOD_WIDTH, "image_width: 1000000000"), "1 to 16384 px a side"),
        (lambda t: t.replace(GOOD_WIDTH, 'image_width: "abc"'), "must be a number"),
        (
            lambda t: FOCAL.sub(r'data: [ "abc", \1,', t, count=1),
            "'camera_matrix_left' must be a matrix of 9 numbers",
        ),
        (
            lambda t: FOCAL.sub("data: [ .Nan,", t, count=1),
            "must be a finite array",
        ),
        (
            lambda t: t.replace("data: [ 1., 0., 0., 0., 1., 0., 0., 0., 1. ]",
                                "data: [ 1., 0., 0., 0., 1., 0., 0., 0., -1. ]"),
            "stereo_R must be a rotation matrix",
        ),
    ],
    ids=["garbage", "empty", "binary", "float width", "nan width", "huge width", "text width",
         "text in a matrix", "nan in a matrix", "a reflection"],
)  # fmt: skip
def test_a_malformed_calibration_is_one_line_naming_what_is_wrong(tmp_path, mangle, expected):
    path = tmp_path / "calib.yaml"
    save_rig_calibration(path, RIG)
    text = path.read_text()
    assert GOOD_WIDTH in text and FOCAL.search(text)
    path.write_text(mangle(text))
    with pytest.raises(ConfigError) as caught:
        load_rig_calibration(path)
    message = str(caught.value)
    assert expected in message and str(path) in message and "\n" not in message


def test_a_calibration_that_is_not_a_regular_file_is_refused(tmp_path):
    with pytest.raises(ConfigError, match="not a regular file"):
        load_rig_calibration(tmp_path)
    with pytest.raises(ConfigError, match="not a regular file"):
        load_rig_calibration("/dev/zero")


def test_the_self_mask_covers_the_bottom_centre_and_follows_the_pan():
    straight = self_mask(ballbot_robot(), RIG, 0.0, math.radians(12), Side.LEFT)
    assert straight[235, 160] and not straight[20, 160]
    assert 0.05 < straight.mean() < 0.3
    panned = self_mask(ballbot_robot(), RIG, math.radians(60), math.radians(12), Side.LEFT)
    assert panned.mean() < straight.mean()  # looking sideways, less of the pickup in view


LEFT_MATRIX = r"(camera_matrix_left: !!opencv-matrix\n(?:.*\n){3}   data: )\[[^\]]*\]"


@pytest.mark.parametrize(
    ("pattern", "new", "expected"),
    [
        (LEFT_MATRIX, r"\1[ 1e308, 0., 159.5, 0., 1e308, 119.5, 0., 0., 1. ]", "not a camera"),
        (r"\[ 0\., 0\., 0\., 0\., 0\. \]", "[ 1e10, 0., 0., 0., 0. ]", "distortion coefficients"),
    ],
    ids=["focal 1e308", "distortion 1e10"],
)
def test_a_calibration_no_camera_could_have_is_refused(tmp_path, pattern, new, expected):
    path = tmp_path / "calib.yaml"
    save_rig_calibration(path, RIG)
    text = path.read_text()
    mangled = re.sub(pattern, new, text, count=1)
    assert mangled != text
    path.write_text(mangled)
    with pytest.raises(ConfigError, match=expected):
        load_rig_calibration(path)
