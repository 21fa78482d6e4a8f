"""The localization's confidence: the images' agreement with the answer, and earning a fix."""

from __future__ import annotations

import numpy as np
import pytest

from ballbot.localization.confidence import Confidence, ConfidenceParams
from ballbot.localization.observation import Consistency


def agreement(score: float, lines: int = 4) -> Consistency:
    """An image with ``lines`` detected lines of which a ``score`` share is explained."""
    explained = np.r_[np.ones(round(score * lines)), np.zeros(lines - round(score * lines))]
    return Consistency(
        explained=explained, reliable=np.ones(lines), seen=np.zeros(0), visible=np.zeros(0)
    )


def test_the_quality_falls_below_poor_within_a_second_of_disagreeing_images():
    confidence = Confidence(ConfidenceParams(), earned=True)
    t = 0.0
    for _ in range(30):  # 2 s of agreeing images at 15 Hz
        confidence.observe(t, agreement(1.0))
        t += 1 / 15
    assert confidence.good and not confidence.poor
    kidnapped = t
    while not confidence.poor:
        confidence.observe(t, agreement(0.0))
        t += 1 / 15
    assert t - kidnapped < 1.0


def test_an_image_with_nothing_to_judge_by_leaves_the_quality_alone():
    confidence = Confidence(ConfidenceParams(), earned=True)
    confidence.observe(0.0, agreement(1.0))
    empty = Consistency(
        explained=np.zeros(0), reliable=np.zeros(0), seen=np.zeros(0), visible=np.zeros(0)
    )
    confidence.observe(5.0, empty)
    assert confidence.quality == pytest.approx(1.0)


def test_a_lost_fix_is_earned_only_after_holding_steady_while_moving():
    params = ConfidenceParams(hold_s=3.0, hold_m=2.0)
    confidence = Confidence(params, earned=True)
    assert confidence.earn(0.0, True, (0.0, 0.0))  # a known start claims at once
    confidence.lose(new_answer=True)
    assert confidence.quality is None and confidence.recovering
    # Standing still, steady for ever: one view, however long, is not earned.
    assert not any(confidence.earn(t, True, (0.0, 0.0)) for t in np.arange(0.0, 10.0, 0.1))
    # ... then driving at 1 m/s it is earned once it has driven 2 m.
    claims = [(t, confidence.earn(10.0 + t, True, (t, 0.0))) for t in np.arange(0.0, 4.0, 0.1)]
    assert next(t for t, claimed in claims if claimed) == pytest.approx(2.0, abs=0.11)
    # Lost while driving: 3 s steady it takes, the 2 m come sooner.
    confidence.lose(new_answer=False)
    claims = [(t, confidence.earn(20.0 + t, True, (t, 0.0))) for t in np.arange(0.0, 4.0, 0.1)]
    assert next(t for t, claimed in claims if claimed) == pytest.approx(3.0, abs=0.11)
    # A wobble restarts the hold.
    confidence.lose(new_answer=False)
    confidence.earn(30.0, True, (0.0, 0.0))
    confidence.earn(31.0, False, (1.0, 0.0))
    assert not confidence.earn(33.5, True, (3.5, 0.0))
