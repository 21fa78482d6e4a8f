"""Scripted players: kinematic obstacles walking a polyline at constant speed."""

from __future__ import annotations

import math

import numpy as np

from ballbot.scenario import PlayerConfig


def player_pose(player: PlayerConfig, t_s: float) -> tuple[float, float, float]:
    """Where a player is at ``t_s``: (x_m, y_m, heading_rad) along its path.

    The player stands at the first waypoint until ``start_s``, walks the path at
    ``speed_mps``, and then stands at the end, or (``loop``) walks back to the start and
    round again.
    """
    points = np.asarray(player.path_m, dtype=float)
    if player.loop:
        points = np.vstack([points, points[:1]])
    legs = np.diff(points, axis=0)
    lengths = np.hypot(legs[:, 0], legs[:, 1])
    total = float(lengths.sum())
    travelled = max(0.0, t_s - player.start_s) * player.speed_mps
    if player.loop and total > 0.0:
        travelled = math.fmod(travelled, total)
    travelled = min(travelled, total)
    ends = np.cumsum(lengths)
    leg = min(int(np.searchsorted(ends, travelled, side="right")), len(legs) - 1)
    into = travelled - (ends[leg] - lengths[leg])
    fraction = into / lengths[leg] if lengths[leg] > 0 else 0.0
    x_m, y_m = points[leg] + fraction * legs[leg]
    return float(x_m), float(y_m), float(math.atan2(legs[leg][1], legs[leg][0]))
