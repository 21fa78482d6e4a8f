"""What the particles say: the modes of the distribution, the dominant one's pose and spread.

The court's symmetry makes the posterior multi-modal (a pose and its half-turn twin see the
same lines; early on, a sideline seen alone fits anywhere along it). Averaging would put the
robot between modes, on no line at all, so the particles are clustered instead: a weighted
histogram over (x, y, theta) in cells of ``cell_m`` x ``cell_m`` x ``cell_rad``, smoothed over
neighbouring cells, whose local maxima seed the modes; each particle joins the nearest seed; a
mode's pose is its particles' weighted mean (a circular one for theta) and its covariance their
weighted spread.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

import ballbot.products as pr
import ballbot.transcendental as tm
from ballbot.localization.court_model import wrap_angle


@dataclass(frozen=True, slots=True, kw_only=True)
class Mode:
    """One cluster of particles.

    Attributes:
        pose: (3,) weighted mean x_m, y_m, theta_rad.
        covariance: (3, 3) of (x, y, theta).
        weight: its share of the total weight.
    """

    pose: np.ndarray
    covariance: np.ndarray
    weight: float

    @property
    def position_std_m(self) -> float:
        """Square root of the larger eigenvalue of the position covariance."""
        return math.sqrt(max(pr.largest_eigenvalue_2x2(self.covariance[:2, :2]), 0.0))

    @property
    def heading_std_rad(self) -> float:
        """Standard deviation of theta."""
        return float(math.sqrt(max(self.covariance[2, 2], 0.0)))


@dataclass(frozen=True, slots=True, kw_only=True)
class ModeParams:
    """Clustering.

    Attributes:
        cell_m: histogram cell, position.
        cell_rad: histogram cell, heading.
        min_weight: modes lighter than this are not counted.
        join_cells: a particle joins a seed at most this many cells away (scaled distance).
    """

    cell_m: float = 0.75
    cell_rad: float = math.radians(30.0)
    min_weight: float = 0.05
    join_cells: float = 2.5


def find_modes(
    particles: np.ndarray, weights: np.ndarray, params: ModeParams = ModeParams()
) -> list[Mode]:
    """Modes of a weighted particle set, heaviest first (weights normalized)."""
    scale = np.array([params.cell_m, params.cell_m, params.cell_rad])
    lo = particles[:, :2].min(axis=0)
    cells = np.empty((len(particles), 3), dtype=np.int64)
    cells[:, :2] = np.floor((particles[:, :2] - lo) / params.cell_m).astype(np.int64)
    n_theta = max(1, int(round(2 * math.pi / params.cell_rad)))
    cells[:, 2] = (
        np.floor((wrap_angle(particles[:, 2]) + math.pi) / (2 * math.pi) * n_theta).astype(np.int64)
        % n_theta
    )
    shape = (int(cells[:, 0].max()) + 1, int(cells[:, 1].max()) + 1, n_theta)
    histogram = np.zeros(shape)
    np.add.at(histogram, (cells[:, 0], cells[:, 1], cells[:, 2]), weights)
    smooth = _box_sum(histogram)
    peaks = (smooth >= _neighbourhood_max(smooth) - 1e-15) & (smooth >= params.min_weight)
    seeds = np.argwhere(peaks)
    if len(seeds) == 0:
        seeds = np.array([np.unravel_index(int(np.argmax(smooth)), shape)])
    centres = np.empty((len(seeds), 3))
    centres[:, :2] = lo + (seeds[:, :2] + 0.5) * params.cell_m
    centres[:, 2] = (seeds[:, 2] + 0.5) / n_theta * 2 * math.pi - math.pi
    centres = _suppress_close(centres, smooth[tuple(seeds.T)], scale, params.join_cells)
    delta = particles[:, None, :] - centres[None, :, :]
    delta[..., 2] = wrap_angle(delta[..., 2])
    distance = pr.norm_rows(delta / scale)  # (N, S) in cells
    nearest = np.argmin(distance, axis=1)
    joined = distance[np.arange(len(particles)), nearest] <= params.join_cells
    modes = []
    for s in range(len(centres)):
        members = joined & (nearest == s)
        mode = mode_of(particles[members], weights[members])
        if mode is not None and mode.weight >= params.min_weight:
            modes.append(mode)
    return sorted(modes, key=lambda m: -m.weight)


def _suppress_close(
    centres: np.ndarray, strength: np.ndarray, scale: np.ndarray, cells: float
) -> np.ndarray:
    """Seeds, strongest first, without those within ``cells`` of a stronger one (plateaus)."""
    kept: list[np.ndarray] = []
    for index in np.argsort(-strength, kind="stable"):
        centre = centres[index]
        if all(_cell_distance(centre, other, scale) > cells for other in kept):
            kept.append(centre)
    return np.array(kept)


def _cell_distance(a: np.ndarray, b: np.ndarray, scale: np.ndarray) -> float:
    delta = a - b
    delta[2] = float(wrap_angle(delta[2]))
    return pr.norm_rows(delta / scale)


def mode_of(particles: np.ndarray, weights: np.ndarray) -> Mode | None:
    """The mode these particles make (weights: shares of the whole set); None if weightless."""
    total = float(weights.sum())
    if total <= 0.0:
        return None
    w = weights / total
    heading = tm.arctan2(
        pr.dot_rows(w, tm.sin(particles[:, 2])), pr.dot_rows(w, tm.cos(particles[:, 2]))
    )
    mean = np.array([pr.dot_rows(w, particles[:, 0]), pr.dot_rows(w, particles[:, 1]), heading])
    delta = particles - mean
    delta[:, 2] = wrap_angle(delta[:, 2])
    covariance = pr.matmul((delta * w[:, None]).T, delta)
    return Mode(pose=mean, covariance=covariance, weight=total)


def _separable(grid: np.ndarray, combine, fill: float) -> np.ndarray:
    """``combine`` over each cell's 3 x 3 x 3 neighbourhood, one axis at a time.

    Beyond the grid in x and y is ``fill``; theta wraps round. A box sum and a box max are
    both separable: three passes of three instead of 27 shifted copies.
    """
    out = combine(combine(np.roll(grid, 1, axis=2), grid), np.roll(grid, -1, axis=2))
    for axis in (0, 1):
        pad = [(0, 0)] * 3
        pad[axis] = (1, 1)
        padded = np.pad(out, pad, constant_values=fill)
        n = out.shape[axis]
        lo, mid, hi = (padded.take(np.arange(k, k + n), axis=axis) for k in (0, 1, 2))
        out = combine(combine(lo, mid), hi)
    return out


def _box_sum(grid: np.ndarray) -> np.ndarray:
    return _separable(grid, np.add, 0.0)


def _neighbourhood_max(grid: np.ndarray) -> np.ndarray:
    return _separable(grid, np.maximum, -np.inf)
