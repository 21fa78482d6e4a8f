"""The referee's obstacle metrics: how near the car came to the players, and what it hit.

Pure functions of the truth log (``TruthLog.obstacles``), registered with the referee's other
metrics (``sim/referee.py``) and documented in docs/scenarios.md:

- ``min_player_distance_m``: the least horizontal gap, over the window's truth samples, between
  the robot's footprint (``Robot.footprint_m``, a rectangle about the rear-axle pose) and any
  player's body, a vertical cylinder about where the player stands as wide as their geoms reach
  (``sim.players.body_radius_m``); 0 where they overlap, infinite with no players;
- ``player_contacts``: contact episodes between the car and any player starting in the window;
- ``collisions``: contact episodes between the car and any obstacle (the net, its posts, the
  fence, the bench, a player; never the floor, a ball or a loose stone) starting in the window.

Episodes are found at every physics step (``sim/contacts.py``), not only at the samples.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ballbot.geometry import ballbot_robot
from ballbot.scenario import MetricConfig, MetricKind
from sim.contacts import ContactEpisode

if TYPE_CHECKING:
    from sim.referee import TruthLog
    from sim.world import Truth

FOOTPRINT_M = ballbot_robot().footprint_m


@dataclass(frozen=True, slots=True, kw_only=True)
class ObstacleLog:
    """The players and what the car touched over a run (``TruthLog.obstacles``).

    Attributes:
        player_xy_m: (N, P, 2) where each player stood at each truth sample, court frame.
        player_radius_m: (P,) each player's body cylinder radius (``body_radius_m``).
        contacts: every contact episode of the run (``ContactMonitor``), in time order.
    """

    player_xy_m: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 2)))
    player_radius_m: np.ndarray = field(default_factory=lambda: np.zeros(0))
    contacts: tuple[ContactEpisode, ...] = ()


def obstacle_log(
    truths: Sequence[Truth],
    player_radius_m: Sequence[float],
    contacts: Sequence[ContactEpisode],
) -> ObstacleLog:
    """The log of the players and contacts, from the truth samples and the contact monitor."""
    radius = np.asarray(player_radius_m, dtype=float).reshape(-1)
    xy = np.array([t.player_xy_m for t in truths], dtype=float)
    return ObstacleLog(
        player_xy_m=xy.reshape(len(truths), radius.size, 2),
        player_radius_m=radius,
        contacts=tuple(contacts),
    )


def footprint_gap_m(
    pose: np.ndarray,
    centres_m: np.ndarray,
    radius_m: np.ndarray,
    footprint_m: tuple[float, float, float] = FOOTPRINT_M,
) -> np.ndarray:
    """(N, P) horizontal gap from the footprint at each pose to each vertical cylinder.

    Args:
        pose: (N, 3) x_m, y_m, theta_rad of the rear-axle centre.
        centres_m: (N, P, 2) the cylinders' axes.
        radius_m: (P,) their radii.
        footprint_m: (x_rear, x_front, half_width) in the robot frame.

    Returns:
        The distance from the rectangle to the axis less the radius; 0 where they overlap.
    """
    rear, front, half = footprint_m
    offset = centres_m - pose[:, None, :2]
    c, s = np.cos(pose[:, 2])[:, None], np.sin(pose[:, 2])[:, None]
    along = c * offset[..., 0] + s * offset[..., 1]
    across = -s * offset[..., 0] + c * offset[..., 1]
    out_x = np.maximum(np.maximum(rear - along, along - front), 0.0)
    out_y = np.maximum(np.abs(across) - half, 0.0)
    return np.maximum(np.hypot(out_x, out_y) - radius_m, 0.0)


def _min_player_distance(log: TruthLog, w: np.ndarray, metric: MetricConfig) -> float:
    """The least footprint-to-player gap over the window's samples; inf with no players."""
    players = log.obstacles.player_radius_m
    if not w.any():
        return math.nan
    if not players.size:
        return math.inf
    gaps = footprint_gap_m(log.pose[w], log.obstacles.player_xy_m[w], players)
    return float(np.min(gaps))


def _episodes(log: TruthLog, w: np.ndarray, metric: MetricConfig, *, players: bool) -> float:
    """Contact episodes (only the players' if ``players``) starting in the metric's window."""
    if not w.any():
        return math.nan
    return float(
        sum(
            metric.from_s - 1e-9 <= e.start_s <= metric.to_s + 1e-9
            for e in log.obstacles.contacts
            if e.player or not players
        )
    )


def _player_contacts(log: TruthLog, w: np.ndarray, metric: MetricConfig) -> float:
    return _episodes(log, w, metric, players=True)


def _collisions(log: TruthLog, w: np.ndarray, metric: MetricConfig) -> float:
    return _episodes(log, w, metric, players=False)


# Kinds computed here, by the window's samples and the metric's own window (its times).
OBSTACLE_METRICS: dict[MetricKind, Callable[[TruthLog, np.ndarray, MetricConfig], float]] = {
    MetricKind.MIN_PLAYER_DISTANCE: _min_player_distance,
    MetricKind.PLAYER_CONTACTS: _player_contacts,
    MetricKind.COLLISIONS: _collisions,
}
