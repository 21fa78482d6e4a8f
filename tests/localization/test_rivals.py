"""The window test: the answer against other places, over the last seconds' views."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest

from ballbot.localization.motion import arc_step
from ballbot.localization.rivals import RivalParams, Rivals, between, compose


@dataclass
class FakeView:
    """What a view shows: bright spots where the robot is, and where a look-alike is."""

    places: tuple[np.ndarray, ...]


def score(poses: np.ndarray, view: FakeView) -> np.ndarray:
    """1 anywhere, up to 1 + 9 at each place the view fits (a Gaussian of 0.2 m, 0.1 rad)."""
    out = np.ones(len(poses))
    for place in view.places:
        d2 = np.sum((poses[:, :2] - place[:2]) ** 2, axis=1) / 0.04
        t2 = ((poses[:, 2] - place[2] + math.pi) % (2 * math.pi) - math.pi) ** 2 / 0.01
        out += 9.0 * np.exp(-0.5 * (d2 + t2))
    return out


def drive(rivals: Rivals, truth: np.ndarray, offset: np.ndarray | None, steps: int, t_s: float):
    """Drive a gentle arc; each view fits the truth (and ``offset`` composed with it)."""
    for _ in range(steps):
        truth = arc_step(truth, 0.1, 0.02)
        rivals.move(0.1, 0.02)
        t_s += 0.1
        places = (truth,) if offset is None else (truth, compose(offset, truth))
        rivals.add(t_s, FakeView(places))
    return truth, t_s


OFFSET = np.array([5.0, 1.0, 0.5])  # a rigid motion of the court onto itself, here


def test_compose_and_between_are_inverse():
    rng = np.random.default_rng(1)
    a = rng.uniform(-5, 5, 3)
    b = rng.uniform(-5, 5, (10, 3))
    b[:, 2] = rng.uniform(-math.pi, math.pi, 10)  # wrapped, as compose returns them
    np.testing.assert_allclose(compose(a, between(a, b)), b, atol=1e-12)


def test_a_place_that_fits_every_view_as_well_blocks_the_claim():
    rivals = Rivals(RivalParams())
    truth, _ = drive(rivals, np.zeros(3), OFFSET, 30, 0.0)
    twin = compose(OFFSET, truth)
    candidates = np.vstack([twin + (0.05, -0.05, 0.02), truth + (3.0, 3.0, 0.0)])
    verdict = rivals.judge(truth, candidates, np.arange(2), score, twin_is_answer=False)
    assert not verdict.clear
    assert abs(verdict.lead[0]) < 1.0  # a tie, refined onto the look-alike
    assert verdict.lead[1] > 3.0


def test_a_place_the_earlier_views_refute_does_not():
    rivals = Rivals(RivalParams())
    truth, t_s = drive(rivals, np.zeros(3), None, 25, 0.0)
    truth, _ = drive(rivals, truth, OFFSET, 5, t_s)  # the look-alike only in the last views
    twin = compose(OFFSET, truth)
    verdict = rivals.judge(truth, twin[None], np.arange(1), score, twin_is_answer=False)
    assert verdict.clear
    assert verdict.lead[0] > 10.0


def test_a_place_that_fits_better_since_a_kidnap_is_found_by_its_suffix():
    rivals = Rivals(RivalParams())
    truth, t_s = drive(rivals, np.zeros(3), None, 20, 0.0)
    answer = truth.copy()  # the filter still believes this, carried on by odometry
    carried = truth + (2.0, -1.0, 0.3)
    for _ in range(10):  # the robot was carried: the views now fit elsewhere
        carried = arc_step(carried, 0.1, 0.02)
        answer = arc_step(answer, 0.1, 0.02)
        rivals.move(0.1, 0.02)
        t_s += 0.1
        rivals.add(t_s, FakeView((carried,)))
    verdict = rivals.judge(answer, carried[None], np.arange(1), score, twin_is_answer=False)
    assert verdict.overtaken[0] > RivalParams().change_margin
    forgotten = Rivals(RivalParams())
    assert forgotten.judge(answer, carried[None], np.arange(1), score, twin_is_answer=False).clear


def test_the_half_turn_twin_is_no_rival_when_it_is_the_same_answer():
    rivals = Rivals(RivalParams())
    truth, _ = drive(rivals, np.zeros(3), None, 10, 0.0)
    twin = np.array([-truth[0], -truth[1], truth[2] + math.pi])
    verdict = rivals.judge(truth, twin[None], np.arange(1), score, twin_is_answer=True)
    assert len(verdict.rivals) == 0 and verdict.clear


@pytest.mark.parametrize(
    "bad",
    [
        {"window_s": 0.0},
        {"count": 0},
        {"max_views": 0},
        {"margin": 0.0},
        {"change_margin": -1.0},
        {"screen_views": 0},
        {"screen": 0},
        {"change_s": 0.0},
        {"spacing_s": -0.1},
    ],
)
def test_a_bad_tuning_is_refused(bad):
    with pytest.raises(ValueError, match="RivalParams"):
        RivalParams(**bad)
