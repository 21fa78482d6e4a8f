import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from ballbot.geometry import ballbot_robot, itf_doubles_court, regulation_ball


def test_court_lines_lie_inside_the_itf_court_measured_to_their_outer_edges():
    court = itf_doubles_court()
    corners = np.vstack([line.corners_m() for line in court.lines])
    assert corners[:, 0].min() == pytest.approx(-11.885)
    assert corners[:, 0].max() == pytest.approx(11.885)
    assert corners[:, 1].min() == pytest.approx(-5.485)
    assert corners[:, 1].max() == pytest.approx(5.485)


def test_service_lines_are_6_40_m_from_the_net_to_their_far_edge():
    court = itf_doubles_court()
    far_edge = court.line("service_far").corners_m()[:, 0].max()
    assert far_edge == pytest.approx(6.40)
    assert court.line("singles_left").corners_m()[:, 1].max() == pytest.approx(8.23 / 2)


def test_centre_marks_are_10_cm_long_inside_the_baseline():
    court = itf_doubles_court(baseline_width_m=0.10)
    mark = court.line("centre_mark_far").corners_m()
    assert mark[:, 0].max() == pytest.approx(11.885 - 0.10)
    assert mark[:, 0].max() - mark[:, 0].min() == pytest.approx(0.10)


def test_net_posts_stand_0_914_m_outside_the_doubles_sidelines():
    assert itf_doubles_court().post_y_m == pytest.approx(5.485 + 0.914)


@pytest.mark.parametrize("kwargs", [{"line_width_m": 0.06}, {"baseline_width_m": 0.11}])
def test_non_itf_line_widths_are_rejected(kwargs):
    with pytest.raises(ValueError, match="ITF"):
        itf_doubles_court(**kwargs)


def test_full_lock_gives_the_papers_minimum_turning_radius():
    robot = ballbot_robot()
    assert robot.wheelbase_m / math.tan(robot.max_steering_rad) == pytest.approx(0.70)


@given(st.floats(min_value=-0.35, max_value=0.35).filter(lambda d: abs(d) > 1e-3))
def test_ackermann_front_wheels_share_the_turning_centre(steering_rad):
    robot = ballbot_robot()
    left, right = robot.ackermann_wheel_angles_rad(steering_rad)
    radius = robot.wheelbase_m / math.tan(steering_rad)  # signed, centre on the rear axle line
    # Each wheel's axis passes through (0, radius): tan(angle) = L / (radius -+ W/2).
    half = robot.track_m / 2
    assert math.tan(left) == pytest.approx(robot.wheelbase_m / (radius - half), rel=1e-9)
    assert math.tan(right) == pytest.approx(robot.wheelbase_m / (radius + half), rel=1e-9)
    inner, outer = (left, right) if steering_rad > 0 else (right, left)
    assert abs(inner) > abs(steering_rad) > abs(outer)


def test_ps_eye_focal_length_gives_75_degrees_diagonal():
    robot = ballbot_robot()
    half_diag = math.hypot(robot.image_width_px, robot.image_height_px) / 2
    assert math.degrees(2 * math.atan(half_diag / robot.focal_length_px)) == pytest.approx(75.0)


def test_regulation_ball_is_within_itf_ranges():
    ball = regulation_ball()
    assert 0.0654 <= ball.diameter_m <= 0.0686
    assert 0.0560 <= ball.mass_kg <= 0.0594
    assert 2 / 5 < ball.inertia_factor < 2 / 3
