"""The ball boy takes the filter's unclaimed answers only where dead reckoning carries it."""

import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from ballbot.mission.continuity import Continuity, ContinuityParams, carried

poses = st.tuples(st.floats(-15, 15), st.floats(-10, 10), st.floats(-math.pi, math.pi)).map(
    np.array
)


@given(poses, poses, st.floats(-3, 3), st.floats(-2, 2), st.floats(-1.5, 1.5))
def test_carried_applies_the_odometrys_motion_in_the_anchors_frame(
    anchor, start, ahead, aside, turn
):
    # A motion of (ahead, aside, turn) in the odometry's frame moves the anchor the same way in
    # its own, whatever either frame's origin and heading.
    c, s = math.cos(start[2]), math.sin(start[2])
    end = start + np.array([c * ahead - s * aside, s * ahead + c * aside, turn])
    moved = carried(anchor, start, end)
    ca, sa = math.cos(anchor[2]), math.sin(anchor[2])
    np.testing.assert_allclose(
        moved[:2], anchor[:2] + [ca * ahead - sa * aside, sa * ahead + ca * aside], atol=1e-9
    )
    assert math.isclose(moved[2], anchor[2] + turn, abs_tol=1e-9)


def _drive(continuity, t_s, odometry, answer, *, claimed=False, quality=0.9):
    return continuity.judge(t_s, np.array(answer), claimed, quality, np.array(odometry))


def test_an_answer_that_follows_the_drive_is_taken_and_a_jump_is_not():
    c = Continuity()
    # The odometry's frame is its own: the car starts at its (0, 0, 0), the filter at the spot.
    assert _drive(c, 0.0, (0, 0, 0), (-1.2, -6.6, math.pi / 2))
    # 3 m ahead (north on the court), the answer 0.2 m off the dead-reckoned place: taken.
    assert _drive(c, 5.0, (3, 0, 0), (-1.0, -3.6, math.pi / 2))
    # The answer moves 8.6 m while the car stands: a jump, held, counted once.
    assert not _drive(c, 6.0, (3, 0, 0), (7.5, -1.0, 0.3))
    assert not _drive(c, 6.5, (3, 0, 0), (7.5, -1.0, 0.3))
    assert c.held and c.jumps == 1 and c.accepted == 0
    # It comes back to where the car is: taken again, the anchor on.
    assert _drive(c, 7.0, (3, 0, 0), (-1.1, -3.5, math.pi / 2))
    assert not c.held
    assert _drive(c, 9.0, (4, 0, 0), (-1.1, -2.5, math.pi / 2))


def test_a_claimed_fix_is_taken_wherever_it_is():
    c = Continuity()
    assert _drive(c, 0.0, (0, 0, 0), (0, 0, 0))
    assert not _drive(c, 1.0, (0, 0, 0), (9, 3, 1))
    assert _drive(c, 2.0, (0, 0, 0), (9, 3, 1), claimed=True)
    # ... and the anchor is there now.
    assert _drive(c, 3.0, (1, 0, 0), (9 + math.cos(1), 3 + math.sin(1), 1))


def test_a_jump_that_stays_put_and_agrees_is_taken_in_time_and_one_that_wanders_is_not():
    params = ContinuityParams(accept_s=10.0)
    c = Continuity(params)
    assert _drive(c, 0.0, (0, 0, 0), (0, 0, 0))
    # Elsewhere, agreed with, staying put while the car stands: taken after accept_s.
    taken = [_drive(c, t, (0, 0, 0), (8, 2, 0.5)) for t in np.arange(1.0, 11.5, 0.5)]
    assert not any(taken[:-2]) and taken[-1]
    assert c.accepted == 1

    c = Continuity(params)
    assert _drive(c, 0.0, (0, 0, 0), (0, 0, 0))
    # Elsewhere, but moving about by metres (one look-alike then another): never taken.
    places = [(8, 2, 0.5), (-7, 4, 2.0)]
    assert not any(
        _drive(c, t, (0, 0, 0), places[i % 2]) for i, t in enumerate(np.arange(1.0, 30.0, 2.0))
    )
    # Elsewhere and put, but the images disagree with it: never taken either.
    assert not any(
        _drive(c, t, (0, 0, 0), (8, 2, 0.5), quality=0.3) for t in np.arange(30.0, 60.0, 0.5)
    )


def test_without_dead_reckoning_every_answer_is_taken():
    c = Continuity()
    assert c.judge(0.0, np.array([0.0, 0.0, 0.0]), False, 0.9, None)
    assert c.judge(1.0, np.array([9.0, 3.0, 1.0]), False, 0.9, None)
    assert not c.judge(2.0, None, False, None, np.zeros(3))
