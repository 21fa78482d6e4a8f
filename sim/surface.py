"""The court surface's grain: the mottling and sand texture of an acrylic hard court.

A real court is not one flat colour: the sand in its acrylic coats makes a fine grain and the
coats' layering a mottle over tens of centimetres (see the real photos in
``shared/data/real_court_photos``). Stereo matching lives on that texture; on a flat colour
semi-global matching finds nothing on the ground but its lines. The grain is a brightness factor
per texel: fine noise per 1 cm texel plus blurred noise for the mottle, the same for every
scenario (it is the court, not the weather). Colour thresholds and the line detector see the
colours unchanged on average.
"""

from __future__ import annotations

import functools

import cv2
import numpy as np

FINE = 0.035  # the per-texel grain's standard deviation, relative
MOTTLE = 0.05  # the mottle's
MOTTLE_TEXELS = 6.0  # its Gaussian blur (texels: 6 cm)
SEED = 20120157  # the report's number: one court, one grain


ROWS_PER_BLOCK = 64  # texture rows scaled at a time: the float32 work stays in the cache


@functools.lru_cache(maxsize=2)
def grain(shape: tuple[int, int], seed: int = SEED) -> np.ndarray:
    """(H, W) float32 brightness factors around 1 (read-only: one court's, cached by shape)."""
    rng = np.random.default_rng(seed)
    fine = rng.standard_normal(shape, dtype=np.float32)
    fine *= FINE
    mottle = cv2.GaussianBlur(rng.standard_normal(shape, dtype=np.float32), (0, 0), MOTTLE_TEXELS)
    mottle *= MOTTLE / max(float(mottle.std()), 1e-6)
    # In place, the same float32 sums as ``1.0 + fine + mottle``, left to right.
    fine += 1.0
    fine += mottle
    fine.setflags(write=False)
    return fine


def grained(texture: np.ndarray, seed: int = SEED) -> np.ndarray:
    """The RGB uint8 texture with the court's grain."""
    factor = grain(texture.shape[:2], seed)
    out = np.empty_like(texture)
    scaled = np.empty((ROWS_PER_BLOCK, *texture.shape[1:]), dtype=np.float32)
    # Block by block, the values of ``clip(texture.astype(float32) * factor, 0, 255)``: the
    # whole texture in float32 is 80 MB of fresh memory for nothing.
    for start in range(0, texture.shape[0], ROWS_PER_BLOCK):
        rows = slice(start, start + ROWS_PER_BLOCK)
        block = scaled[: texture[rows].shape[0]]
        np.multiply(texture[rows], factor[rows, :, None], out=block)
        np.clip(block, 0.0, 255.0, out=block)
        out[rows] = block
    return out
