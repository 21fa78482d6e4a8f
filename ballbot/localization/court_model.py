"""The court as the localization sees it: every painted line's centreline, and the net.

Taken from ``ballbot.geometry`` (the one definition the twin's court texture is rasterized
from), so the model and the world cannot disagree. The court is symmetric under a half turn
about its centre: a pose and its twin (``half_turn``) see exactly the same lines.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

import ballbot.products as pr
from ballbot.geometry import Court, itf_doubles_court


@dataclass(frozen=True, slots=True)
class CourtModel:
    """Line centrelines.

    Attributes:
        names: one per line (ballbot.geometry's names).
        segments_m: (L, 2, 2) end points (x_m, y_m), court frame.
        widths_m: (L,) each line's painted width.
        half_extent_m: (x, y) half size of the fenced area (court and run-off).
        net_half_width_m: the net spans x = 0 from y = -this to +this (the posts' centres).
    """

    names: tuple[str, ...]
    segments_m: np.ndarray
    widths_m: np.ndarray
    half_extent_m: tuple[float, float]
    net_half_width_m: float

    @property
    def directions(self) -> np.ndarray:
        """(L, 2) unit vectors along each line."""
        d = self.segments_m[:, 1] - self.segments_m[:, 0]
        return d / pr.norm_rows(d, keepdims=True)


def court_model(court: Court | None = None) -> CourtModel:
    """The model of ``court`` (the ITF doubles court by default)."""
    court = court or itf_doubles_court()
    segments = np.array([[line.start_m, line.end_m] for line in court.lines], dtype=float)
    segments.setflags(write=False)
    widths = np.array([line.width_m for line in court.lines], dtype=float)
    widths.setflags(write=False)
    return CourtModel(
        names=tuple(line.name for line in court.lines),
        segments_m=segments,
        widths_m=widths,
        half_extent_m=court.area_half_extent_m,
        net_half_width_m=court.post_y_m,
    )


def half_turn(poses: np.ndarray) -> np.ndarray:
    """The poses (N, 3) turned half round the court's centre: indistinguishable by the lines."""
    poses = np.asarray(poses, dtype=float)
    out = np.empty_like(poses)
    out[..., 0], out[..., 1] = -poses[..., 0], -poses[..., 1]
    out[..., 2] = wrap_angle(poses[..., 2] + math.pi)
    return out


def wrap_angle(angle: np.ndarray | float) -> np.ndarray | float:
    """Angle(s) into [-pi, pi)."""
    return (np.asarray(angle) + math.pi) % (2.0 * math.pi) - math.pi
