"""The ball boy takes the filter's unclaimed answers only where dead reckoning carries it."""

import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from ballbot.localization.confidence import ConfidenceParams
from ballbot.mission.continuity import Continuity, carried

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
    off = (moved[2] - anchor[2] - turn + math.pi) % (2 * math.pi) - math.pi
    assert abs(off) < 1e-9


def _drive(continuity, odometry, answer, *, claimed=False):
    return continuity.judge(np.array(answer), claimed, np.array(odometry))


def test_an_answer_that_follows_the_drive_is_taken_and_a_jump_is_not():
    c = Continuity()
    # The odometry's frame is its own: the car starts at its (0, 0, 0), the filter at the spot.
    assert _drive(c, (0, 0, 0), (-1.2, -6.6, math.pi / 2))
    # 3 m ahead (north on the court), the answer 0.2 m off the dead-reckoned place: taken.
    assert _drive(c, (3, 0, 0), (-1.0, -3.6, math.pi / 2))
    # The answer moves 8.6 m while the car stands: a jump, held as long as it stays there,
    # counted once.
    assert not any(_drive(c, (3, 0, 0), (7.5, -1.0, 0.3)) for _ in range(500))
    assert c.held and c.jumps == 1
    # It comes back to where the car is: taken again, the anchor on.
    assert _drive(c, (3, 0, 0), (-1.1, -3.5, math.pi / 2))
    assert not c.held
    assert _drive(c, (4, 0, 0), (-1.1, -2.5, math.pi / 2))
    # Turned 40 degrees off where the car heads, in place: a jump too.
    assert not _drive(c, (4, 0, 0), (-1.1, -2.5, math.pi / 2 + math.radians(40.0)))
    assert c.jumps == 2


def test_a_claimed_fix_is_taken_wherever_it_is():
    c = Continuity()
    assert _drive(c, (0, 0, 0), (0, 0, 0))
    assert not _drive(c, (0, 0, 0), (9, 3, 1))
    assert _drive(c, (0, 0, 0), (9, 3, 1), claimed=True)
    # ... and the anchor is there now.
    assert _drive(c, (1, 0, 0), (9 + math.cos(1), 3 + math.sin(1), 1))


def test_small_steps_are_followed_however_far_they_add_up_to():
    """The anchor moves on with each answer taken: the filter's own corrections are kept."""
    c = Continuity(ConfidenceParams(same_distance_m=1.0))
    assert all(_drive(c, (0, 0, 0), (0.5 * k, 0.0, 0.0)) for k in range(20))


def test_without_dead_reckoning_every_answer_is_taken():
    c = Continuity()
    assert c.judge(np.array([0.0, 0.0, 0.0]), False, None)
    assert c.judge(np.array([9.0, 3.0, 1.0]), False, None)
    assert not c.judge(None, False, np.zeros(3))
