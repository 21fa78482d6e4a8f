"""A ball found in an image (what the ball detector returns), and duplicates among them."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True, slots=True, kw_only=True)
class BallDetection:
    """A ball found in an image.

    Attributes:
        centre_px: (u, v) of the blob's ellipse centre.
        radius_px: mean semi-axis of the ellipse (or the blob's equivalent radius).
        score: confidence in [0, 1] (colour, shape and size agreement).
        box_xywh: the blob's bounding box.
        area_px: blob pixels.
        rho: major/minor axis ratio.
        delta: 1 - area/ellipse area.
    """

    centre_px: tuple[float, float]
    radius_px: float
    score: float
    box_xywh: tuple[int, int, int, int]
    area_px: int
    rho: float
    delta: float

    def to_json(self) -> dict[str, Any]:
        """Box, score, centre and radius, rounded for a report."""
        return {
            "box_xywh": list(self.box_xywh),
            "score": round(self.score, 4),
            "centre_px": [round(c, 2) for c in self.centre_px],
            "radius_px": round(self.radius_px, 2),
        }


def suppress_duplicates(found: list[BallDetection]) -> list[BallDetection]:
    """Keep the best of detections whose centres lie within each other's radius.

    A detection that holds two others apart from each other (each centre inside its box, the
    two not duplicates of each other) is touching balls taken as one, and gives way to them.
    """
    kept: list[BallDetection] = []
    for detection in sorted(_unmerged(found), key=lambda d: -d.score):
        if all(_apart(detection, k) for k in kept):
            kept.append(detection)
    return kept


def _apart(a: BallDetection, b: BallDetection) -> bool:
    return math.dist(a.centre_px, b.centre_px) > max(b.radius_px, 1.5)


def _unmerged(found: list[BallDetection]) -> list[BallDetection]:
    """``found`` less the detections that hold two distinct smaller ones."""

    def inside(d: BallDetection, big: BallDetection) -> bool:
        x, y, w, h = big.box_xywh
        u, v = d.centre_px
        return d.radius_px < big.radius_px and x <= u <= x + w and y <= v <= y + h

    out = []
    for big in found:
        held = [d for d in found if d is not big and inside(d, big)]
        pairs = ((a, b) for i, a in enumerate(held) for b in held[i + 1 :])
        if not any(_apart(a, b) and _apart(b, a) for a, b in pairs):
            out.append(big)
    return out
