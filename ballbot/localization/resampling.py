"""Resampling with an explicit Generator (filterpy's resamplers draw from numpy's global state).

Systematic (low-variance) resampling: one uniform offset, N evenly spaced pointers into the
cumulative weights; it keeps a particle set's diversity better than N independent draws and is
what the paper calls the low-variance sampler.
"""

from __future__ import annotations

import numpy as np

from ballbot.localization.court_model import half_turn, wrap_angle


def effective_sample_size(weights: np.ndarray) -> float:
    """1 / sum(w^2) of normalized weights: N for uniform weights, 1 for a single survivor."""
    return float(1.0 / np.sum(np.square(weights)))


def systematic_resample(
    weights: np.ndarray, rng: np.random.Generator, n: int | None = None
) -> np.ndarray:
    """Indices (n,) drawn in proportion to the normalized ``weights`` (N,)."""
    n = len(weights) if n is None else n
    positions = (rng.random() + np.arange(n)) / n
    cumulative = np.cumsum(weights)
    cumulative[-1] = 1.0  # no index past the end from round-off
    return np.searchsorted(cumulative, positions, side="right").clip(0, len(weights) - 1)


def roughened_resample(
    particles: np.ndarray,
    weights: np.ndarray,
    rng: np.random.Generator,
    roughen: tuple[float, float],
    symmetric: bool = False,
) -> np.ndarray:
    """Particles (N, 3) systematically resampled, each moved by Gaussian noise.

    ``roughen``: (position_m, heading_rad) standard deviations (against depletion);
    ``symmetric``: half are drawn, and the other half are their half-turn twins.
    """
    n = len(particles)
    if symmetric:
        half = particles[systematic_resample(weights, rng, n // 2)]
        survivors = np.vstack([half, half_turn(half)])
        if len(survivors) < n:
            survivors = np.vstack([survivors, survivors[: n - len(survivors)]])
    else:
        survivors = particles[systematic_resample(weights, rng)]
    position_m, heading_rad = roughen
    out = survivors + rng.standard_normal(survivors.shape) * np.array(
        [position_m, position_m, heading_rad]
    )
    out[:, 2] = wrap_angle(out[:, 2])
    return out
