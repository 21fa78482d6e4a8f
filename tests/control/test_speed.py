"""The speed profile: never above a limit, acceleration bounded both ways, stops where it must."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ballbot.control.speed import SpeedLimits, speed_caps, speed_profile

LIMITS = SpeedLimits()


@st.composite
def segments(draw):
    n = draw(st.integers(3, 200))
    steps = np.array(draw(st.lists(st.floats(0.005, 0.1), min_size=n - 1, max_size=n - 1)))
    s = np.concatenate([[0.0], np.cumsum(steps)])
    curvature = np.array(draw(st.lists(st.floats(-1.5, 1.5), min_size=n, max_size=n)))
    clearance = np.array(draw(st.lists(st.floats(0.0, 2.0), min_size=n, max_size=n)))
    start = draw(st.floats(0.0, 2.0))
    contact = draw(st.none() | st.floats(0.0, float(s[-1])))
    return s, curvature, clearance, start, contact


@settings(max_examples=200, deadline=None)
@given(segments(), st.booleans())
def test_the_profile_never_exceeds_its_limits(case, reverse):
    s, curvature, clearance, start, contact = case
    v = speed_profile(
        s,
        curvature,
        reverse,
        LIMITS,
        start_mps=start,
        clearance_m=clearance,
        contact_s_m=contact,
    )
    caps = speed_caps(s, curvature, reverse, LIMITS, clearance_m=clearance, contact_s_m=contact)
    assert np.all(v >= 0.0) and np.all(v <= caps + 1e-9)
    assert v[-1] == 0.0  # stops at the segment's end (a cusp or the goal)
    assert v[0] <= max(start, 0.0) + 1e-9
    dv2_ds = np.diff(v**2) / np.diff(s)
    assert np.all(dv2_ds <= 2 * LIMITS.accel_mps2 + 1e-6)
    assert np.all(dv2_ds >= -2 * LIMITS.decel_mps2 - 1e-6)
    assert np.all(v <= (LIMITS.reverse_mps if reverse else LIMITS.cruise_mps) + 1e-9)


def test_curves_are_taken_at_the_lateral_acceleration_limit():
    s = np.linspace(0.0, 20.0, 1001)
    curvature = np.where((s > 8.0) & (s < 12.0), 1.0 / 0.8, 0.0)  # a 0.8 m radius arc
    v = speed_profile(s, curvature, False, SpeedLimits(cruise_mps=2.0), start_mps=2.0)
    on_arc = (s > 8.0) & (s < 12.0)
    assert np.max(v[on_arc]) == pytest.approx(math.sqrt(LIMITS.lateral_accel_mps2 * 0.8))
    assert np.max(v[s < 6.0]) == pytest.approx(2.0)  # and back to cruise on the straight


def test_it_slows_before_the_pickup_meets_a_ball_and_near_obstacles():
    s = np.linspace(0.0, 6.0, 301)
    v = speed_profile(s, np.zeros_like(s), False, LIMITS, start_mps=1.0, contact_s_m=5.0)
    assert np.all(v[s >= 5.0 - LIMITS.contact_window_m] <= LIMITS.contact_mps + 1e-12)
    clearance = np.where(np.abs(s - 3.0) < 0.2, 0.0, 5.0)  # brushing past something at 3 m
    near = speed_profile(s, np.zeros_like(s), False, LIMITS, start_mps=1.0, clearance_m=clearance)
    assert near[150] == pytest.approx(LIMITS.near_obstacle_mps)


def test_limits_are_checked():
    with pytest.raises(ValueError, match="cruise_mps"):
        SpeedLimits(cruise_mps=0.0)
    with pytest.raises(ValueError, match="contact_window_m"):
        SpeedLimits(contact_window_m=-1.0)
