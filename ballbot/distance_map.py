"""Distances to the nearest zero pixel and Gaussian blurs, the same bits on every machine.

OpenCV's float image paths are not the same across its versions and machines. Its chamfer
distance transforms (``cv2.DIST_L2`` with a 3x3 or 5x5 mask) sum fixed-point weights in
OpenCV 4.6 (Debian bookworm's, the robot's: distances are multiples of 2^-16) and float weights
in OpenCV 5 (a PC's wheel): they differ by ~1e-4 px on most pixels. Its float32 Gaussian blur
rounds in the order its SIMD kernel sums, which differs by an ulp between x86 and ARM.

So here: OpenCV 4.6's 3x3 chamfer distance itself, in whole 2^-16 px as it sums them (the
ball detector's blob split was tuned on the chamfer's humps); the exact Euclidean distance
(``cv2.DIST_MASK_PRECISE``, Felzenszwalb's algorithm, is exact up to float rounding in every
version), snapped to ``sqrt(n)`` of the nearest whole ``n``, which it is: the squared distance
between two pixel centres is a whole number. And a Gaussian blur whose taps are multiples of
2^-16 (summing to exactly 1), in float64, of an image of whole numbers (or of multiples of 2^-8
up to 2^10): every product and every partial sum is then exact, in any order, fused or not, so
any implementation gives the same bits.
"""

from __future__ import annotations

import functools

import cv2
import numpy as np

import ballbot.transcendental as tm

_TAP_BITS = 16  # Gaussian taps are multiples of 2^-16
# OpenCV's 3x3 weights for DIST_L2 (Borgefors 1986: 0.955 a step, 1.3693 a diagonal step) in
# its fixed point, cvRound(w * 2^16) of the float32 weights (imgproc/src/distransform.cpp).
CHAMFER_STEP, CHAMFER_DIAGONAL, _CHAMFER_BITS = 62587, 89738, 16


def chamfer_units(d_row: np.ndarray, d_col: np.ndarray) -> np.ndarray:
    """int32 3x3 chamfer lengths, in 2^-16 px, of the pixel offsets ``d_row``, ``d_col``.

    The shortest path of steps and diagonal steps: diagonals for the smaller offset, steps
    for the rest. Whole numbers, exact up to offsets of 23,000 px (int32: half the memory of
    int64, and these arrays are pixels times edge pixels).
    """
    a, b = np.abs(np.asarray(d_row, np.int32)), np.abs(np.asarray(d_col, np.int32))
    step, extra = np.int32(CHAMFER_STEP), np.int32(CHAMFER_DIAGONAL - CHAMFER_STEP)
    return step * np.maximum(a, b) + extra * np.minimum(a, b)


def chamfer_distance_to_zero_px(image: np.ndarray) -> np.ndarray:
    """(H, W) float64 ``cv2.distanceTransform(image, cv2.DIST_L2, 3)`` as OpenCV 4.6 gives it.

    ``image``: (H, W) uint8, 0 where the distance is 0, with at least one zero pixel. The
    distance of every other pixel is its chamfer length to the nearest zero pixel that touches
    a non-zero one (the first zero pixel on any shortest path), in whole 2^-16 px: exact.
    """
    inside = image != 0
    if inside.all():
        raise ValueError("chamfer_distance_to_zero_px needs a zero pixel")
    touching = ~inside & (cv2.dilate(inside.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0)
    rows, cols = (i.astype(np.int32) for i in np.nonzero(inside))
    edge_rows, edge_cols = (i.astype(np.int32) for i in np.nonzero(touching))
    units = chamfer_units(rows[:, None] - edge_rows[None, :], cols[:, None] - edge_cols[None, :])
    distance = np.zeros(image.shape, dtype=np.float64)
    if len(rows):
        distance[rows, cols] = units.min(axis=1) * 2.0**-_CHAMFER_BITS
    return distance


def distance_to_zero_px(image: np.ndarray, cap_px: float = 4096.0) -> np.ndarray:
    """(H, W) float64 Euclidean distance of every pixel to the nearest zero pixel of ``image``.

    ``image``: (H, W) uint8, 0 where the distance is 0. Distances above ``cap_px`` come back as
    ``cap_px`` (where no zero pixel exists at all, too): the snap to a whole squared distance
    is safe up to a few thousand pixels.
    """
    precise = cv2.distanceTransform(image, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    capped = np.minimum(precise.astype(np.float64), cap_px + 1.0)
    distance = np.sqrt(np.rint(capped * capped))
    return np.minimum(distance, cap_px)


@functools.lru_cache(maxsize=16)  # a detector blurs every frame at the same two or three sigmas
def gaussian_taps(sigma_px: float) -> np.ndarray:
    """(K,) float64 Gaussian taps of ``sigma_px``, multiples of 2^-16 summing to exactly 1.

    K as OpenCV chooses it for a float image (``round(8 sigma + 1)``, odd). Read-only: the
    array is shared by every call with the same sigma.
    """
    half = max(1, (round(8.0 * sigma_px + 1.0) | 1) // 2)
    x = np.arange(-half, half + 1, dtype=np.float64) / sigma_px
    weights = tm.exp(-0.5 * (x * x))
    scale = float(1 << _TAP_BITS)
    taps = np.rint(weights / weights.sum() * scale)
    taps[half] = scale - (taps.sum() - taps[half])
    taps /= scale
    taps.flags.writeable = False
    return taps


def exact_gaussian_blur(image: np.ndarray, sigma_px: float) -> np.ndarray:
    """(H, W) float32 Gaussian blur of ``image`` (whole numbers, or multiples of 2^-8, < 2^10).

    Reflected borders (OpenCV's default). Exact in float64 before the one rounding to
    float32, so the same bits on every machine.
    """
    taps = gaussian_taps(sigma_px)
    blurred = cv2.sepFilter2D(np.asarray(image, dtype=np.float64), cv2.CV_64F, taps, taps)
    return blurred.astype(np.float32)
