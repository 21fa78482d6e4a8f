"""Where a ball could be: pixels yellower than the court around them (the detector's first stage).

What makes a ball a ball in every light is its contrast against the court, not an absolute hue:
a far ball in a hazy phone photo is pale, its hue and saturation close to the court's, but its
red-minus-blue still stands well above that of the court around it. So a pixel is a candidate
when its R - B exceeds the local background's (a median over a window several balls wide, so a
ball does not raise its own background) by a margin, or when it passes the absolute optic-yellow
test of paper §VI-A (which keeps a ball in the middle of a cluster of balls, whose background is
yellow too).

An image with salt-and-pepper noise (a damaged or augmented photo, hot pixels) is median-filtered
first, as the line detector does (court_lines.py): a white speck inside a ball breaks its blob,
a black one its outline. A clean image is left alone: the filter would erase a 2 px far ball.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import cv2
import numpy as np

RadiusRange = Callable[[float], tuple[float, float]]
IMPULSE_DN = 40  # a pixel this far from its 3x3 median is an impulse (salt or pepper)


BALL_HUE_RANGE = (19, 54)  # OpenCV hue (0-180) of a ball's felt, shade to sun: both stages' gate


@dataclass(frozen=True, slots=True, kw_only=True)
class CandidateParams:
    """Tuning of the candidate stage.

    Attributes:
        red_minus_blue: absolute test: a candidate pixel's R - B (0-255) ...
        min_red: ... and its R.
        hue_range: OpenCV hue (0-180) a candidate may have (both tests).
        relative_red_minus_blue: relative test: R - B above the local background's by this ...
        pale_hue_max: ... and a hue up to this (a pale far ball's, 49-58 in a hazy photo,
            where the court is 65-80), not only up to ``hue_range``'s top.
        relative_min_red: and R at least this (a dark fringe in the shade is no ball).
        background_window_frac: the background median's window, as a fraction of the image
            width (0.1: 32 px at 320 wide, 64 px at 640; a near ball is at most ~0.12 wide).
        impulse_fraction: more impulses than this fraction of the pixels and the image is
            median-filtered first (the twin's renders: < 0.15%).
    """

    red_minus_blue: int = 20
    min_red: int = 60
    hue_range: tuple[int, int] = BALL_HUE_RANGE
    relative_red_minus_blue: int = 14
    pale_hue_max: int = 58
    relative_min_red: int = 50
    background_window_frac: float = 0.1
    impulse_fraction: float = 0.0025


def despeckled(image_bgr: np.ndarray, impulse_fraction: float) -> np.ndarray:
    """The image with its impulses replaced by their 3x3 median, when it carries salt noise.

    Only the impulses are replaced: filtering every pixel would halve a 5 px ball's contrast.
    An image with fewer impulses than ``impulse_fraction`` of its pixels is returned as is.
    """
    gray = cv2.cvtColor(image_bgr, cv2.COLOR_BGR2GRAY)
    impulses = cv2.absdiff(gray, cv2.medianBlur(gray, 3)) > IMPULSE_DN
    if np.count_nonzero(impulses) <= impulse_fraction * gray.size:
        return image_bgr
    # Neighbouring impulses (salt on salt) survive one pass; their median comes from a 5x5.
    cleaned = image_bgr.copy()
    cleaned[impulses] = cv2.medianBlur(image_bgr, 5)[impulses]
    return cleaned


def red_minus_blue(image_bgr: np.ndarray) -> np.ndarray:
    """(H, W) int16 R - B."""
    return image_bgr[:, :, 2].astype(np.int16) - image_bgr[:, :, 0].astype(np.int16)


def local_background(channel: np.ndarray, window_px: int) -> np.ndarray:
    """(H, W) float32 median of ``channel`` (int16, -255..255) over a ``window_px`` window.

    Computed at a quarter of the resolution (a 9-pixel median there) and interpolated back:
    the background varies slowly, and a full-resolution median this wide would cost more than
    the rest of the detector.
    """
    height, width = channel.shape
    step = max(1, window_px // 9)
    small_size = (max(1, width // step), max(1, height // step))
    shifted = np.clip((channel.astype(np.int32) + 256) // 2, 0, 255).astype(np.uint8)
    small = cv2.resize(shifted, small_size, interpolation=cv2.INTER_AREA)
    if min(small.shape) >= 9:
        small = cv2.medianBlur(small, 9)
    back = cv2.resize(small, (width, height), interpolation=cv2.INTER_LINEAR)
    return back.astype(np.float32) * 2.0 - 256.0


def contrast_map(image_bgr: np.ndarray, params: CandidateParams) -> np.ndarray:
    """(H, W) float32: each pixel's R - B minus its local background's (0 where no ground)."""
    rb = red_minus_blue(image_bgr)
    window = max(9, round(params.background_window_frac * image_bgr.shape[1]))
    return rb.astype(np.float32) - local_background(rb, window)


def candidate_masks(
    image_bgr: np.ndarray,
    contrast: np.ndarray,
    params: CandidateParams,
    first_row: int,
    ignore: np.ndarray | None,
) -> tuple[np.ndarray, np.ndarray]:
    """(H, W) bool pixels whose colour could be a ball's: (either test, the absolute test).

    Args:
        image_bgr: (H, W, 3) uint8 image (despeckled).
        contrast: (H, W) its ``contrast_map``.
        params: tuning.
        first_row: rows above are not searched (the horizon).
        ignore: (H, W) bool pixels to leave out.
    """
    mask = np.zeros(image_bgr.shape[:2], bool)
    absolute = mask.copy()
    region = image_bgr[first_row:]
    if region.size == 0:  # the camera looks above the horizon: no ground, no ball
        return mask, absolute
    red = region[:, :, 2]
    rb = red_minus_blue(region)
    hue = cv2.cvtColor(region, cv2.COLOR_BGR2HSV)[:, :, 0]
    lo, hi = params.hue_range
    absolute[first_row:] = (
        (rb >= params.red_minus_blue) & (red >= params.min_red) & (hue >= lo) & (hue <= hi)
    )
    relative = (contrast[first_row:] >= params.relative_red_minus_blue) & (
        red >= params.relative_min_red
    )
    mask[first_row:] = absolute[first_row:] | (
        relative & (hue >= lo) & (hue <= params.pale_hue_max)
    )
    if ignore is not None:
        mask &= ~ignore
        absolute &= ~ignore
    return mask, absolute


def candidate_regions(
    mask: np.ndarray, absolute: np.ndarray, radius_range: RadiusRange, most: int
) -> list[tuple[tuple[int, int, int, int], tuple[float, float]]]:
    """The ``most`` most ball-sized connected candidate regions: (box x, y, w, h, radius range).

    A region far too big for a ball at its row is dropped; where the relative test grew it so
    (a sunset's orange glow of court joining a far ball to its neighbours), the region's pixels
    that pass the absolute test are examined instead, as regions of their own.

    Args:
        mask: (H, W) bool candidate pixels (either test).
        absolute: (H, W) bool those that pass the absolute test.
        radius_range: (smallest, largest) plausible image radius of a ball centred at a row.
        most: how many regions to return at most.
    """
    plausible, too_big = _sized(mask, radius_range)
    if too_big.any():
        plausible += _sized(absolute & too_big, radius_range)[0]
    # Examine the most ball-sized first, and not too many: a sunset turns much orange.
    plausible.sort(key=lambda item: item[0])
    return [(box, size) for _, box, size in plausible[:most]]


def _sized(mask: np.ndarray, radius_range: RadiusRange) -> tuple[list, np.ndarray]:
    """Regions of ``mask`` a ball could fill, and those far too big for one.

    Returns:
        (misfit, box, radius range) of each plausible region; (H, W) bool the pixels of the
        regions far too big for a ball.
    """
    count, labels, stats, _ = cv2.connectedComponentsWithStats(mask.astype(np.uint8), 8)
    plausible, big = [], np.zeros(count, bool)
    for i, (x, y, w, h, area) in enumerate(stats[1:], start=1):
        low, high = radius_range(y + h / 2)
        if max(w, h) > 2.5 * high + 2:
            big[i] = True
            continue
        misfit = abs(math.sqrt(area / math.pi) - (low + high) / 2) / max(high, 1e-6)
        plausible.append((misfit, (int(x), int(y), int(w), int(h)), (low, high)))
    return plausible, big[labels]
